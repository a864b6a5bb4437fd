"""The baselines: classic Phong (linear normal, normalised per pixel) and
Gouraud (per-vertex intensity, interpolated linearly), in the model, the
float method, the RTL and the run."""

from __future__ import annotations

import dataclasses
import json
import shutil

import numpy as np
import pytest
from arcshade.model.algorithm import FloatArith
from arcshade.model.config import ConfigError, PipelineConfig
from arcshade.model.cycles import cycle_model, output_latency, pipeline_cycles
from arcshade.model.effects import INTENSITY_OUTPUT, shade_words, vertex_intensities
from arcshade.model.fixed import Rounding
from arcshade.model.geometry import Frame
from arcshade.model.normalise import (
    NEWTON_STAGES,
    NORMALISE_STAGES_FIXED,
    normalise_words,
    rsqrt_plan,
    rsqrt_table,
)
from arcshade.model.pipeline import interpolate
from arcshade.model.reference import angle_deg, classic_phong
from arcshade.model.row_graph import row_latency
from arcshade.model.scene_file import default_scene
from arcshade.model.scenes import ScreenTriangles
from arcshade.model.setup_graph import setup_latency
from arcshade.sim.cli import main
from hypothesis import given
from hypothesis import strategies as st

from .conftest import frame_of
from .hard_cases import stream
from .test_pipeline import _effects, check

PHONG = PipelineConfig().replace(method={"mode": "per-scanline", "interpolation": "phong"})
GOURAUD = PipelineConfig().replace(method={"mode": "per-scanline", "interpolation": "gouraud"},
                                   effects=INTENSITY_OUTPUT)


def _frame(scene, cfg=PHONG):
    sb = cfg.formats.subpixel_bits
    return Frame.build(scene.quantised_verts(sb), scene.normals, scene.width, scene.height, sb)


# -- the model ---------------------------------------------------------------

def test_linear_stepping_is_barycentric_interpolation():
    """Edges stepped linearly by rows and spans by pixels give, in float64,
    the barycentric interpolation at every pixel centre, the short-arc rules
    included. Bound: float64 rounding along at most 4096 steps of words
    below 2, about 4096 * 2 * 2**-52 = 2e-12 relative; 1e-9 deg is far above
    it and far below any quantisation error."""
    scene = stream(1040, 28, True, seed=4, count=8)
    frame = _frame(scene)
    res = interpolate(frame, PHONG.method, FloatArith(PHONG.method))
    want = classic_phong(frame, res.row, res.x)
    assert res.values.shape[0] > 1000 and frame.steps.max() >= 1024
    assert angle_deg(res.values, want).max() < 1e-9


def test_the_plan_meets_its_target():
    """One Newton step after a 1024-entry table at the default widths (the
    sizes docs/baselines.md quotes); two steps where one would need more
    than 4096 entries; every plan's length error within a quarter LSB."""
    p = rsqrt_plan(15, 23)
    assert (p.table_bits, p.newton_steps) == (10, 1)
    assert rsqrt_plan(20, 28).newton_steps == 2
    for nf in range(4, 29):
        p = rsqrt_plan(nf, min(nf + 8, 28))
        assert p.length_error <= 2.0 ** -(nf + 2)
        assert p.stages == NORMALISE_STAGES_FIXED + NEWTON_STAGES * p.newton_steps
    table = rsqrt_table(10, 23)
    assert table[511] == round(2.0**23 / np.sqrt(511.5 / 512))  # the bin just below s = 1
    assert table[0] == 2 << 23  # held at 1/sqrt(1/4)


@given(st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3),
       st.sampled_from([(10, 14), (15, 23), (18, 28), (24, 28)]))
def test_normalise_words_within_the_derived_bound(v, widths):
    """Any vector of squared length in [1/3, 1] (the range linear
    interpolation between normals at most 90 deg apart reaches) comes out
    within ``length_error + (3 + 3 steps) 2**-Fs`` of the unit vector, per
    component: the plan's error, the rounding of ``s`` (half an LSB over
    ``s >= 1/3``: at most 0.75 LSB of relative length), three roundings per
    Newton step (each below one LSB of the length once divided by ``y >=
    0.9``) and the final product's."""
    nf, fs = widths
    n = np.asarray(v, dtype=np.float64)
    norm = np.linalg.norm(n)
    if norm < 1e-3:
        return
    n = n / norm * np.sqrt(1.0 / 3.0 + (2.0 / 3.0) * abs(v[0]))
    words = np.round(n * 2.0**fs).astype(np.int64)[None, :]
    out = normalise_words(words, nf, fs, Rounding.HALF_UP)[0] / 2.0**fs
    exact = words[0] / np.linalg.norm(words[0])
    plan = rsqrt_plan(nf, fs)
    bound = plan.length_error + (3 + 3 * plan.newton_steps) * 2.0**-fs
    assert np.abs(out - exact).max() <= bound


def test_gouraud_vertex_intensities_come_through_unchanged():
    """At a vertex's own pixel the interpolation is the vertex's intensity:
    a triangle whose three vertex intensities are equal is flat, every pixel
    at that intensity's 8-bit value."""
    normals = np.tile(np.array([0.0, 0.0, 1.0]), (1, 3, 1))
    verts = np.array([[[2.0, 2.0], [30.0, 4.0], [10.0, 25.0]]])
    fx = _effects("one-lane")
    scene = ScreenTriangles(64, 28, verts, vertex_intensities(normals, fx))
    frame = _frame(scene, GOURAUD)
    from arcshade.model.golden import golden

    gold = golden(frame, GOURAUD)
    assert gold.raw.shape[1] == 1
    i = fx.ambient + fx.terms[0].weight * fx.terms[0].vector[2]
    assert set(gold.intensity.tolist()) == {int(np.floor(255 * i + 0.5))}
    want = shade_words(gold.raw, INTENSITY_OUTPUT, 15, Rounding.HALF_UP)
    assert np.array_equal(gold.intensity, want)


def test_baselines_step_each_span_by_its_own_length():
    with pytest.raises(ConfigError, match="needs method.mode = 'per-scanline'"):
        PipelineConfig().replace(method={"interpolation": "phong"})
    with pytest.raises(ConfigError, match="needs effects.lanes = 'normal'"):
        PHONG.replace(effects=_effects("one-lane"))


# -- the RTL -----------------------------------------------------------------

@pytest.mark.rtl
def test_phong_rtl_is_bit_exact_under_backpressure(tmp_path):
    """The normalisation unit's table, Newton step and products, then the
    shading unit's per-pixel dot products, pixel for pixel under random
    backpressure."""
    cfg = PHONG.replace(effects=_effects("normal-lanes"))
    check(cfg, stream(64, 28, False, seed=5, count=4), tmp_path, ready=0.5)


@pytest.mark.rtl
def test_gouraud_rtl_is_bit_and_cycle_exact(tmp_path):
    """One lane, the vertex intensities, stepped linearly and scaled to 8
    bits; in the cycle the cycle model predicts."""
    scene = stream(64, 28, False, seed=5, count=4)
    scene = ScreenTriangles(scene.width, scene.height, scene.verts,
                            vertex_intensities(scene.normals, _effects("two-lanes")))
    frame, res = check(GOURAUD, scene, tmp_path)
    assert res.cycles_model == pipeline_cycles(frame, GOURAUD).total


# -- the run -----------------------------------------------------------------

def _config(tmp_path, interpolation):
    f = tmp_path / f"{interpolation}.toml"
    f.write_text(f'[method]\nmode = "per-scanline"\ninterpolation = "{interpolation}"\n')
    return f


def test_runs_of_the_baselines_report_their_errors(tmp_path):
    """Phong: the normal error and the image's, a normalisation stage count
    in the cycles; Gouraud: the image's error alone, larger than the
    method's on the lit sphere (it shades at the vertices)."""
    reports = {}
    for kind in ("arc", "phong", "gouraud"):
        out = tmp_path / kind
        args = ["run", "--size", "96", "--out", str(out), "-q"]
        if kind != "arc":
            args += ["--config", str(_config(tmp_path, kind))]
        assert main(args) == 0
        reports[kind] = json.loads((out / "report.json").read_text())
    arc, phong, gouraud = reports["arc"], reports["phong"], reports["gouraud"]
    assert phong["effects"]["lanes"] == 3 and gouraud["effects"]["lane_names"] == ["I"]
    assert "total" in phong["error"] and "total" not in gouraud["error"]
    # the same method, quantised: the float64 baseline is classic Phong to
    # 1e-9 deg (test_linear_stepping_is_barycentric_interpolation), so its
    # error against classic Phong is its quantisation error (which the
    # accuracy record holds, tests/accuracy.json "phong")
    assert phong["error"]["vs_phong"]["max_deg"] == pytest.approx(
        phong["error"]["quantisation"]["max_deg"], abs=1e-9)
    assert gouraud["error"]["intensity_lsb"]["max"] > arc["error"]["intensity_lsb"]["max"]
    # the normalisation unit's stages are in every pixel's cycle (the two
    # methods' setups have schedules of their own, so their totals differ
    # by more than those stages)
    plan = rsqrt_plan(15, 23)
    cfg = PipelineConfig.load(_config(tmp_path, "phong"))
    frame = frame_of(default_scene(96))
    timing = dataclasses.replace(cfg.timing, setup_cycles=setup_latency(cfg, 96, 96),
                                 row_latency=row_latency(cfg, 96, 96))
    without = cycle_model(frame, timing, output_latency(cfg) - plan.stages)
    assert pipeline_cycles(frame, cfg).total - without.total == plan.stages


def test_gouraud_refuses_an_unlit_scene(tmp_path, capsys):
    out = tmp_path / "out"
    scene = tmp_path / "s.toml"
    scene.write_text('[mesh]\nbuiltin = "sphere"\n[camera]\nwidth = 32\nheight = 32\n')
    assert main(["run", str(scene), "--config", str(_config(tmp_path, "gouraud")),
                 "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no lit shading terms" in err[0]
    assert not out.exists()


@pytest.mark.rtl
@pytest.mark.skipif(shutil.which("verilator") is None, reason="verilator not installed")
@pytest.mark.parametrize("kind", ["phong", "gouraud"])
def test_the_baselines_verilog_is_bit_and_cycle_exact_in_verilator(kind, tmp_path):
    """The generated Verilog (the normalisation unit's table as a memory
    with its initial contents) on a lit scene: every pixel and cycle."""
    scene = tmp_path / "s.toml"
    scene.write_text('[mesh]\nbuiltin = "sphere"\n[camera]\nwidth = 40\nheight = 40\n'
                     '[[lights]]\ndirection = [0.3, 0.4, 0.85]\n'
                     '[material]\ndiffuse = 0.8\nspecular = 0.3\nshininess = 8\n')
    out = tmp_path / "out"
    assert main(["run", str(scene), "--config", str(_config(tmp_path, kind)),
                 "--sim", "verilator", "--out", str(out), "-q"]) == 0
    rep = json.loads((out / "report.json").read_text())
    assert rep["bit_exact"] is True and rep["sim"]["cycle_exact"] is True
    assert rep["pixels"] > 1000


@pytest.mark.rtl
def test_a_straight_line_in_the_direct_form_with_four_phases(tmp_path):
    """``2c = 2`` exactly: the direct form's loop product is a shift, the
    four interleaved phases step ``4 D`` (cycle exact)."""
    cfg = PHONG.replace(method={"form": "direct", "lookahead": 4})
    check(cfg, stream(64, 28, False, seed=6, count=4), tmp_path)


def test_a_gouraud_configuration_is_refused_where_it_cannot_apply(tmp_path, capsys):
    """Its own shading table (the scene's lights shade the vertices), and a
    Gouraud *base* for a sweep or the advisor (they measure the normal):
    one line each, exit 2."""
    with pytest.raises(ConfigError, match="leave \\[effects\\] out"):
        GOURAUD.replace(effects=_effects("two-lanes"))
    cfg = _config(tmp_path, "gouraud")
    for args in (["sweep", "--config", str(cfg), "--out", str(tmp_path / "s")],
                 ["advise", "sphere", "--max-lsb", "1", "--config", str(cfg),
                  "--out", str(tmp_path / "a")]):
        assert main(args) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "no normals to measure" in err[0]
    assert not (tmp_path / "s").exists() and not (tmp_path / "a").exists()
