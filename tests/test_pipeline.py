"""The whole RTL pipeline in the Amaranth simulator: every pixel equal to the
golden model as integers, every pixel in the cycle the cycle model predicts,
on random and hard-case streams, for several configurations."""

from __future__ import annotations

import numpy as np
import pytest
from arcshade.model.config import PipelineConfig
from arcshade.model.cycles import cycle_model
from arcshade.model.geometry import Frame
from arcshade.model.golden import golden
from arcshade.model.scenes import ScreenTriangles
from arcshade.sim.cosim import compare, run_pysim

from .conftest import random_cone_normals


def unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def rotated(axis_deg, angle_rad):
    """A unit normal ``angle_rad`` away from +z, towards azimuth ``axis_deg``."""
    a = np.radians(axis_deg)
    return np.array([np.sin(angle_rad) * np.cos(a), np.sin(angle_rad) * np.sin(a),
                     np.cos(angle_rad)])


def hard_cases(width, long_span: bool):
    """Screen-space triangles (pixels) and normals: the hard cases."""
    z = np.array([0.0, 0.0, 1.0])
    tris, norms = [], []

    def add(v, n):
        tris.append(v)
        norms.append(n)

    add([[2.3, 1.2], [9.7, 2.1], [4.1, 7.9]], [z, z, z])  # identical normals
    add([[11.2, 1.4], [19.1, 3.3], [13.0, 8.6]],
        [rotated(0, 0), rotated(0, 1e-4), rotated(90, 1e-4)])  # tiny angles
    t = np.arccos(0.77)  # at the subdivision threshold
    add([[21.5, 0.6], [29.8, 6.2], [22.3, 9.4]], [rotated(0, 0), rotated(0, t), rotated(60, t)])
    add([[31.5, 0.25], [32.4, 0.3], [31.9, 5.8]], [rotated(0, 0.1), z, rotated(90, 0.2)])  # 1 px
    add([[34.1, 1.1], [36.2, 1.0], [35.0, 6.1]], [z, rotated(45, 0.3), rotated(135, 0.3)])  # 2 px
    add([[38.2, 2.6], [47.9, 2.9], [40.0, 3.4]], [z, rotated(0, 0.2), rotated(90, 0.2)])  # 1 row
    add([[-4.3, 3.1], [6.2, 9.8], [-1.0, 12.7]], [z, rotated(20, 0.3), rotated(200, 0.3)])  # left
    add([[12.0, -3.5], [20.5, 4.2], [14.2, 6.8]], [z, rotated(70, 0.3), rotated(250, 0.3)])  # top
    if long_span:
        # one row through the middle vertex, over 1000 pixels long
        add([[2.0, 10.6], [width - 1.5, 11.5], [2.0, 12.4]],
            [rotated(0, 0.25), rotated(180, 0.25), rotated(90, 0.2)])
    return np.array(tris), np.array(norms)


def stream(width, height, long_span, seed, count):
    v, n = hard_cases(width, long_span)
    rng = np.random.default_rng(seed)
    centre = rng.uniform([2, 14], [60, height - 2], size=(count, 1, 2))
    rv = centre + rng.uniform(-6, 6, size=(count, 3, 2))
    rn = random_cone_normals(rng, count, 20.0)
    return ScreenTriangles(width, height, np.concatenate([v, rv]), np.concatenate([n, rn]))


def check(cfg, scene, tmp_path, ready=1.0):
    sb = cfg.formats.subpixel_bits
    verts = scene.quantised_verts(sb)
    frame = Frame.build(verts, scene.normals, scene.width, scene.height, sb)
    gold = golden(frame, cfg)
    cyc = cycle_model(frame, cfg.timing)
    res = run_pysim(frame, verts, scene.normals, cfg, gold, cyc, ready=ready, seed=3)
    if not res.bit_exact or (ready >= 1 and not res.cycle_exact):
        vcd = tmp_path / "pipeline.vcd"
        run_pysim(frame, verts, scene.normals, cfg, gold, cyc, ready=ready, seed=3, vcd=vcd)
        pytest.fail(f"bit exact {res.bit_exact}, cycle exact {res.cycle_exact} "
                    f"({res.cycles_rtl} vs {res.cycles_model}); {res.mismatches}; "
                    f"waveform in {vcd}")
    assert gold.raw.shape[0] > 100
    return frame, res


CONFIGS = {
    "default": (PipelineConfig(), True),
    "direct": (PipelineConfig().replace(method={"form": "direct"}), True),
    "narrow": (PipelineConfig().replace(
        formats={"normal_frac": 9, "guard_bits": 3, "diff_guard_bits": 2, "coef_bits": 12,
                 "offset_frac": 6, "rounding": "truncate"},
        method={"lookahead": 1}, timing={"row_interval": 1, "setup_interval": 3}), False),
    "wide": (PipelineConfig().replace(
        formats={"normal_frac": 18, "guard_bits": 10, "coef_bits": 24, "rounding": "convergent"},
        method={"lookahead": 4}, timing={"row_fifo": 2, "setup_queue": 1}), False),
    "per-scanline-corrected": (PipelineConfig().replace(
        method={"mode": "per-scanline", "setup": "corrected"}), False),
}


@pytest.mark.parametrize("name", list(CONFIGS))
def test_pipeline_bit_and_cycle_exact(name, tmp_path):
    cfg, long_span = CONFIGS[name]
    width = 1040 if long_span else 64
    frame, res = check(cfg, stream(width, 28, long_span, seed=len(name), count=6), tmp_path)
    if long_span:
        assert frame.steps.max() >= 1024


def test_pipeline_under_backpressure(tmp_path):
    """o.ready at random: the same pixels, in order (cycle counts differ)."""
    check(PipelineConfig(), stream(64, 28, False, seed=9, count=4), tmp_path, ready=0.5)


def test_a_corrupted_expectation_is_caught():
    want = np.arange(12).reshape(2, 6)
    got = want.copy()
    got[1, 4] += 1
    assert compare(want, got)["count"] == 1
    assert compare(want, got[:1])["count"] == 1


def test_setup_flags_the_triangles_the_model_flags():
    """The subdivision criterion (cos psi below the threshold) of the setup
    logic equals the golden model's, triangle by triangle, including a
    triangle exactly at the threshold."""
    from amaranth.hdl import Signal
    from arcshade.hdl.records import pack
    from arcshade.hdl.triangle_setup import triangle_layout, triangle_setup
    from arcshade.sim.stimulus import triangle_records

    from .rtl_util import comb, evaluate

    cfg = PipelineConfig()
    scene = stream(64, 28, False, seed=2, count=8)
    rng = np.random.default_rng(2)
    wide = random_cone_normals(rng, 8, 30.0)  # some beyond the 0.77 threshold
    scene = ScreenTriangles(scene.width, scene.height, scene.verts,
                            np.concatenate([scene.normals[:8], wide]))
    verts = scene.quantised_verts(4)
    frame = Frame.build(verts, scene.normals, scene.width, scene.height, 4)
    want = golden(frame, cfg).interp.subdivide
    layout = triangle_layout(cfg)
    rec = Signal(layout)

    def build(m):
        return comb(m, triangle_setup(m, cfg, rec, scene.height)["subdivide"], 1)

    words = [pack(layout, r) for r in triangle_records(verts, scene.normals, cfg)]
    got = evaluate(build, {"rec": rec}, [{"rec": w} for w in words])
    assert got == want.astype(int).tolist()
    assert 0 < want.sum() < want.size
