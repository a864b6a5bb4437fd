"""The generated Verilog in real simulators: cocotb + Icarus and the Verilator
harness, on hard-case and random streams, every pixel equal to the golden
model as integers and every pixel in the cycle the cycle model predicts; and
the comparison shown to fail when an expected value is wrong."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
from arcshade.model.cycles import pipeline_cycles
from arcshade.model.geometry import Frame
from arcshade.model.golden import golden
from arcshade.model.scenes import ScreenTriangles
from arcshade.sim.cli import main
from arcshade.sim.cosim import run_rtl
from arcshade.sim.run import effects_for
from arcshade.sim.stimulus import expected_pixels, triangle_records

from .hard_cases import CONFIGS, stream, toml_of

pytestmark = pytest.mark.rtl

needs_icarus = pytest.mark.skipif(shutil.which("iverilog") is None,
                                  reason="iverilog not installed")
needs_verilator = pytest.mark.skipif(shutil.which("verilator") is None,
                                     reason="verilator not installed")

WIDTH, HEIGHT = 64, 28


def prepared(name, seed=1, count=6, cases=None, shaded=False):
    """The stimulus, the golden model's answer and the cycle model's for a
    stream of hard cases (all, or those listed in ``cases``) and ``count``
    random triangles; ``shaded``: with the effects ``arcshade run`` gives
    the stream (its default light)."""
    cfg = CONFIGS[name][0]
    scene = stream(WIDTH, HEIGHT, False, seed=seed, count=count)
    if cases is not None:
        scene = ScreenTriangles(WIDTH, HEIGHT, scene.verts[cases], scene.normals[cases])
    if shaded:
        cfg = cfg.replace(effects=effects_for(scene, cfg))
    sb = cfg.formats.subpixel_bits
    verts = scene.quantised_verts(sb)
    frame = Frame.build(verts, scene.normals, WIDTH, HEIGHT, sb)
    gold = golden(frame, cfg)
    return cfg, scene, verts, frame, gold, pipeline_cycles(frame, cfg)


# Icarus evaluates this design at about one cycle per second in the default
# configuration and ten in the narrow one (docs/simulators.md), so its streams
# are short: a few hard cases, about 100 cycles
FOUR_HARD_CASES = [1, 3, 4, 5]  # tiny angles, one- and two-pixel spans, one row


@needs_icarus
@pytest.mark.parametrize("name, cases, ready", [
    ("default", FOUR_HARD_CASES, 1.0),
    # the whole small hard-case catalogue (arcshade.model.hard_cases)
    ("narrow", list(range(11)), 0.6),
])
def test_cocotb_icarus_bench_checks_every_pixel(name, cases, ready, tmp_path):
    """The cocotb bench itself compares the pixels and, with the output
    always ready, their cycles (failing the cocotb test on a difference);
    under random backpressure the same pixels come out, in order."""
    from arcshade.sim import icarus

    cfg, scene, verts, frame, gold, cyc = prepared(name, cases=cases)
    want = expected_pixels(frame, gold)
    budget = int(4 * cyc.total / ready) + 200
    resp = icarus.run(cfg, WIDTH, HEIGHT, triangle_records(verts, scene.normals, cfg),
                      expect=len(want), max_cycles=budget, ready=ready, seed=3,
                      expected=want, expected_cycles=cyc.pixel_cycle, keep=tmp_path)
    assert len(resp.cycles) == len(want) > 30
    if ready >= 1:
        np.testing.assert_array_equal(resp.cycles, cyc.pixel_cycle)
    else:
        assert resp.cycles[-1] > cyc.pixel_cycle[-1]


@needs_icarus
def test_cocotb_bench_fails_on_a_corrupted_expectation(tmp_path):
    from arcshade.sim import icarus

    cfg, scene, verts, frame, gold, cyc = prepared("narrow", cases=FOUR_HARD_CASES)
    want = expected_pixels(frame, gold).copy()
    want[17, 4] += 1
    with pytest.raises(AssertionError, match="1 pixels differ"):
        icarus.run(cfg, WIDTH, HEIGHT, triangle_records(verts, scene.normals, cfg),
                   expect=len(want), max_cycles=2 * cyc.total + 200, expected=want,
                   keep=tmp_path)


@needs_verilator
@pytest.mark.parametrize("name", ["default", "narrow"])
def test_verilator_is_bit_and_cycle_exact(name):
    """Normals out (narrow) and, in the default configuration, the shaded
    pipeline that the CLI tests below build too: one Verilator build for
    the four default runs of this file (the build cache keys the RTL)."""
    cfg, scene, verts, frame, gold, cyc = prepared(name, seed=5, count=40,
                                                   shaded=name == "default")
    res = run_rtl("verilator", frame, verts, scene.normals, cfg, gold, cyc)
    assert res.bit_exact, res.mismatches
    assert res.cycle_exact and res.cycles_rtl == cyc.total
    back = run_rtl("verilator", frame, verts, scene.normals, cfg, gold, cyc, ready=0.3, seed=7)
    assert back.bit_exact and back.cycles_rtl > cyc.total


@needs_verilator
def test_verilator_comparison_can_fail():
    cfg, scene, verts, frame, gold, cyc = prepared("narrow", seed=5, count=40)
    res = run_rtl("verilator", frame, verts, scene.normals, cfg, gold, cyc, corrupt=123)
    assert not res.bit_exact
    assert res.mismatches["count"] == 1 and res.mismatches["first"][0]["index"] == 123


@pytest.mark.parametrize("sim", [
    pytest.param("icarus", marks=needs_icarus),
    pytest.param("verilator", marks=needs_verilator),
])
def test_cli_reports_the_rtl_comparison(sim, tmp_path):
    """``arcshade run --sim S --triangles FILE`` on hard cases plus random
    triangles: bit exact, with RTL-measured cycles in the report."""
    # Icarus: six hard cases (three-pixel spans, wholly off screen too);
    # Verilator: all of them and random triangles
    name, cases = ("narrow", FOUR_HARD_CASES + [8, 9]) if sim == "icarus" else ("default", None)
    cfg, scene, verts, frame, gold, cyc = prepared(name, seed=8, count=5, cases=cases)
    # the stream as given (subdivision has its own test below)
    (tmp_path / "cfg.toml").write_text(toml_of(cfg.replace(method={"subdivide_depth": 0})))
    tri = tmp_path / "tris.json"
    tri.write_text(json.dumps({"width": WIDTH, "height": HEIGHT, "triangles": [
        {"v": scene.verts[t].tolist(), "n": scene.normals[t].tolist()}
        for t in range(len(scene.verts))]}))
    out = tmp_path / "out"
    assert main(["run", "--sim", sim, "--triangles", str(tri), "--config",
                 str(tmp_path / "cfg.toml"), "--out", str(out), "-q"]) == 0
    rep = json.loads((out / "report.json").read_text())
    assert rep["sim"] == {"name": sim, "cycle_exact": True}
    assert rep["bit_exact"] is True and rep["mismatches"]["count"] == 0
    # the run shades the stream's default light: its cycles are those of
    # the shaded pipeline (the span starts projected onto the light's lane,
    # on the row unit's schedule for that, and the shading unit's stages)
    assert rep["effects"]["shade_latency"] > 0
    shaded = prepared(name, seed=8, count=5, cases=cases, shaded=True)[-1]
    assert rep["cycles"]["total"] == shaded.total
    with np.load(out / "pixels.npz") as px:
        assert len(px["x"]) == len(expected_pixels(frame, gold))


@needs_verilator
def test_a_subdivided_scene_stays_bit_exact_in_verilator(tmp_path):
    """A low-poly scene file: the front end splits every triangle; the RTL
    gets the parts and matches the golden model on every pixel and cycle.
    (Lit as a triangle stream is by default, so that the build is the CLI
    test's: ``subdivide_depth`` shapes the stream, not the RTL.)"""
    f = tmp_path / "s.toml"
    f.write_text(f'[mesh]\nbuiltin = "icosahedron"\n[camera]\nwidth = {WIDTH}\n'
                 f'height = {HEIGHT}\nextent = 2.6\n[[lights]]\ndirection = [0.0, 0.0, 1.0]\n')
    out = tmp_path / "out"
    assert main(["run", str(f), "--sim", "verilator", "--out", str(out), "-q"]) == 0
    rep = json.loads((out / "report.json").read_text())
    assert rep["subdivision"]["flagged"] == rep["front_end"]["kept"] > 0
    assert rep["triangles"] == 4 * rep["front_end"]["kept"]
    assert rep["bit_exact"] is True and rep["sim"]["cycle_exact"] is True
    assert rep["cycles"]["total"] == rep["cycles"]["model"]
