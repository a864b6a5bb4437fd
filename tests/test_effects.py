"""Effects (:mod:`arcshade.model.effects`): what each example scene calls
for, read back from the elaborated design; the shading unit's words against
float64 shading within a derived bound; the Verilator harness bit and cycle
exact with shading, for the scene's effects and for ``--effects all``."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from arcshade.model.config import PipelineConfig
from arcshade.model.effects import (
    MAX_POWER,
    WEIGHT_FRAC,
    Effects,
    LaneMode,
    Term,
    all_effects,
    scene_effects,
    shade_float,
    shade_words,
)
from arcshade.model.fixed import Rounding
from arcshade.model.scene_file import load_scene, screen_triangles
from arcshade.sim.cli import main
from hypothesis import given
from hypothesis import strategies as st

SCENES = Path(__file__).resolve().parents[1] / "scenes"

#: what each example scene calls for: lanes, shading units
EXPECTED = {
    "normals": (LaneMode.NORMAL, ["N.x", "N.y", "N.z"], []),
    "sphere": (LaneMode.DOTS, ["N.L0"], ["ambient", "diffuse"]),
    "dense": (LaneMode.DOTS, ["N.L0"], ["ambient", "diffuse"]),
    "icosahedron": (LaneMode.DOTS, ["N.L0"], ["ambient", "diffuse"]),
    "vase": (LaneMode.DOTS, ["N.L0", "N.H0"], ["ambient", "diffuse", "specular"]),
    # four vectors: three normal lanes and the dot products per pixel are fewer
    "two-lights": (LaneMode.NORMAL, ["N.x", "N.y", "N.z"], ["ambient", "diffuse", "specular"]),
}


def _scene(name):
    sc = load_scene(SCENES / f"{name}.toml")
    return sc, screen_triangles(sc)[0]


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_each_example_scene_calls_for_its_lanes_and_units(name):
    _, scene = _scene(name)
    fx = scene_effects(scene)
    lanes, names, units = EXPECTED[name]
    assert (fx.lanes, fx.lane_names, fx.units) == (lanes, names, units)
    full = all_effects(scene)
    assert full.lanes is LaneMode.NORMAL and full.lane_count == 3
    if scene.lights.size:
        assert full.units == ["ambient", "diffuse", "specular"]


@pytest.mark.parametrize("lights, lanes", [(1, LaneMode.DOTS), (2, LaneMode.DOTS),
                                            (3, LaneMode.NORMAL), (4, LaneMode.NORMAL)])
def test_dot_lanes_only_where_they_are_fewer_than_three(lights, lanes):
    """Diffuse light from ``lights`` sources reads that many vectors: one
    or two dot-product lanes, and from three on the normal's three
    components (as many lanes or fewer, and the dot products per pixel)."""
    from arcshade.model.scene_file import Material
    from arcshade.model.scenes import ScreenTriangles

    dirs = np.array([[0, 0, 1], [0.6, 0, 0.8], [0, 0.6, 0.8], [-0.6, 0, 0.8]])[:lights]
    scene = ScreenTriangles(8, 8, np.zeros((1, 3, 2)), np.tile([0.0, 0.0, 1.0], (1, 3, 1)),
                            lights=dirs, intensities=np.ones(lights), material=Material())
    fx = scene_effects(scene)
    assert fx.lanes is lanes
    assert fx.lane_count == (lights if lanes is LaneMode.DOTS else 3)


# --------------------------------------------------------------------------
# the elaborated design


def _verilog(cfg):
    """The Verilog of the pipeline's per-pixel end, which holds its lanes
    and shading (:func:`~arcshade.hdl.pipeline.pixel_units`, as the
    pipeline elaborates it): a second or two, where the whole pipeline's
    takes about a minute."""
    from amaranth.back import verilog
    from arcshade.hdl.pipeline import PixelUnits
    from arcshade.sim.verilog import TOP

    return verilog.convert(PixelUnits(cfg), name=TOP, emit_src=False)


def _module(text, name):
    start = text.index(f"module \\arcshade_pipeline.{name} ")
    return text[start:text.index("endmodule", start)]


def _lanes_in(text, cfg):
    """The span unit's state register ``n``: one state word per lane."""
    spans = _module(text, "spans")
    width = int(re.search(r"reg \[(\d+):0\] n\b", spans).group(1)) + 1
    state = cfg.formats.state.width
    assert width % state == 0
    return width // state


@pytest.mark.rtl
@pytest.mark.parametrize("name, lanes, shading", [
    ("normals", 3, False), ("sphere", 1, True), ("vase", 2, True)])
def test_the_elaborated_design_holds_only_the_scene_effects(name, lanes, shading):
    """Read from the generated Verilog: the span unit's state register has
    one word per lane, and a scene without lights has no shading module."""
    sc, scene = _scene(name)
    cfg = (sc.config or PipelineConfig()).replace(effects=scene_effects(scene))
    if name == "normals":
        assert cfg == PipelineConfig()
    text = _verilog(cfg)
    modules = re.findall(r"^module \\?(\S+)", text, re.M)
    assert ("arcshade_pipeline.shading" in modules) is shading
    assert _lanes_in(text, cfg) == lanes
    if name == "vase":  # and --effects all: three lanes and the shading unit
        full = cfg.replace(effects=all_effects(scene))
        text = _verilog(full)
        assert _lanes_in(text, full) == 3
        assert "arcshade_pipeline.shading" in re.findall(r"^module \\?(\S+)", text, re.M)


# --------------------------------------------------------------------------
# the shading unit's arithmetic


def _unit(v):
    v = np.asarray(v, dtype=np.float64)
    return tuple((v / np.linalg.norm(v)).tolist())


def test_known_intensities():
    """A normal along the light: 255 (ambient + weight); across it: ambient
    alone; at 60 degrees: half the diffuse weight; ``0.5**3`` for a cube."""
    f = 15
    one = 1 << f
    z = _unit([0, 0, 1])
    fx = Effects(True, "dots", 0.1, (Term("diffuse", 0, z, 0.6, 1),
                                     Term("specular", 0, z, 0.25, 3)))
    lanes = np.array([[one], [0], [-one], [one // 2]])
    got = shade_words(lanes, fx, f, Rounding.HALF_UP)
    # 255 * 0.95 = 242.25, 255 * 0.1 = 25.5 (a tie: up), 255 * 0.43125 = 109.97
    want = [242, 26, 26, 110]
    np.testing.assert_array_equal(got, want)


def _factor_error(nf: int, mode: str, rounding: Rounding) -> float:
    """Largest error of a term's factor ``x = clip(N.V, 0, 1)``: a dot lane
    rounded once, ``u/2``; from normal lanes, ``sum |dN_i| |V_i| + |N_i|
    |dV_i|`` with both rounded to ``u/2`` per component (``|.|_1 <= sqrt 3``
    each) plus the dot's own rounding: ``sqrt3 u (1 + u) + r u``."""
    u = 2.0 ** -nf
    r = 1.0 if rounding is Rounding.TRUNCATE else 0.5
    return 0.5 * u if mode == "dots" else np.sqrt(3.0) * u * (1 + u) + r * u


def _term_error(nf: int, mode: str, rounding: Rounding, power: int) -> float:
    """A term's error before its weight: ``x**s`` moves by ``s`` times the
    factor's (slope at most ``s`` on ``[0, 1]``); each of the at most
    ``2 bits(s)`` rounded products adds ``r u``, reaching the result with a
    gain at most ``s``. Capped at 1 (the term's whole range)."""
    u = 2.0 ** -nf
    r = 1.0 if rounding is Rounding.TRUNCATE else 0.5
    s = power
    return min(s * _factor_error(nf, mode, rounding) + 2 * s.bit_length() * r * u * s, 1.0)


def _shading_bound(nf: int, fx: Effects, rounding: Rounding) -> float:
    """In intensity LSBs: ``255 w`` times each term's error; the weight
    ``255 w`` rounded to ``WEIGHT_FRAC`` bits, half its LSB per term, the
    ambient word's likewise; and ``floor(x + 1/2)`` of two values ``e``
    apart differ by at most ``e + 1``."""
    bound = 1.0 + 0.5 * 2.0 ** -WEIGHT_FRAC
    for t in fx.terms:
        err = _term_error(nf, fx.lanes.value, rounding, t.power)
        bound += 255.0 * min(t.weight, 256.0) * err + 0.5 * 2.0 ** -WEIGHT_FRAC
    return bound


#: the bound the property is held to at most, in intensity LSBs: beyond a
#: couple of LSBs an error of the shading unit could hide under it
SHADING_BOUND_LSB = 2.0


@st.composite
def shading_cases(draw):
    """Word lengths, lanes, rounding and up to three terms whose weights
    keep the derived bound under :data:`SHADING_BOUND_LSB`: each term gets
    an equal share of the bound's ``0.9`` LSB above its floor."""
    nf = draw(st.integers(8, 24))
    count = draw(st.integers(1, 3))
    mode = draw(st.sampled_from(["normal", "dots"]))
    rounding = draw(st.sampled_from(list(Rounding)))
    terms = []
    for i in range(count):
        v = _unit([draw(st.floats(-1, 1)), draw(st.floats(-1, 1)), draw(st.floats(0.1, 1))])
        kind = draw(st.sampled_from(["diffuse", "specular"]))
        power = 1 if kind == "diffuse" else draw(st.integers(1, MAX_POWER))
        share = 0.9 / count / (255.0 * _term_error(nf, mode, rounding, power))
        terms.append(Term(kind, i, v, draw(st.floats(0, min(2.0, share))), power))
    fx = Effects(True, mode, draw(st.floats(0, 0.5)), tuple(terms))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    n = rng.normal(size=(64, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return nf, fx, n, rounding


@given(shading_cases())
def test_the_shading_unit_is_within_its_bound(case):
    """``shade_words`` on rounded lanes against ``shade_float`` on the exact
    normals, within :func:`_shading_bound` (under two LSBs in every case)."""
    nf, fx, n, rounding = case
    fmt = PipelineConfig().formats.normal.__class__(True, 1, nf)
    if fx.lanes is LaneMode.DOTS:
        lanes = fmt.quantise(n @ fx.lane_vectors.T)
    else:
        lanes = fmt.quantise(n)
    got = shade_words(lanes, fx, nf, rounding)
    want = shade_float(n, fx)
    bound = _shading_bound(nf, fx, rounding)
    assert bound < SHADING_BOUND_LSB
    assert np.all(np.abs(got - want) <= bound), (np.abs(got - want).max(), bound)


# --------------------------------------------------------------------------
# the RTL with shading, in Verilator


@pytest.mark.rtl
@pytest.mark.skipif(shutil.which("verilator") is None, reason="verilator not installed")
def test_shaded_scene_bit_and_cycle_exact_in_verilator(tmp_path):
    """The vase (two lanes, shininess 24: five squaring stages) at 64 x 80:
    lanes and intensities equal to the golden model's on every pixel, in
    the cycle the cycle model gives. (``--effects all`` on all five example
    scenes at full size: ``bench/effects.py``; normal lanes with per-pixel
    dot products in the Amaranth simulator: ``tests/test_pipeline.py``.)"""
    text = (SCENES / "vase.toml").read_text()
    text = text.replace("width = 256", "width = 64").replace("height = 320", "height = 80")
    f = tmp_path / "vase.toml"
    f.write_text(text)
    out = tmp_path / "out"
    assert main(["run", str(f), "--sim", "verilator", "--out", str(out), "-q"]) == 0
    rep = json.loads((out / "report.json").read_text())
    assert rep["bit_exact"] is True and rep["sim"]["cycle_exact"] is True
    assert rep["cycles"]["total"] == rep["cycles"]["model"]
    assert rep["effects"]["lanes"] == 2
    assert rep["effects"]["units"] == ["ambient", "diffuse", "specular"]
    with np.load(out / "pixels.npz") as z:
        assert z["intensity"].dtype == np.uint8 and z["intensity"].max() > 200
        assert z["lanes"].shape[1] == rep["effects"]["lanes"]


@pytest.mark.parametrize("name, effects", [("sphere", "scene"), ("sphere", "all"),
                                           ("normals", "scene")])
def test_the_report_says_what_was_simulated_and_skipped(name, effects, tmp_path):
    out = tmp_path / "out"
    assert main(["run", str(SCENES / f"{name}.toml"), "--effects", effects, "--out", str(out),
                 "-q"]) == 0
    fx = json.loads((out / "report.json").read_text())["effects"]
    assert fx["mode"] == effects
    if name == "normals":
        assert fx["units"] == [] and "ambient shading" in fx["skipped"]
        assert fx["vs_all"]["cycles_saved"] == 0
    elif effects == "scene":
        assert fx["simulated"][0] == "lanes: N.L0" and "specular shading" in fx["skipped"]
        # the full set's shading unit has the default shininess 16: five
        # squaring stages against the diffuse-only unit's one
        assert fx["vs_all"]["cycles_saved"] == 4 and fx["vs_all"]["lanes"] == 3
    else:
        assert fx["lanes"] == 3 and fx["skipped"] == [] and "subdivision" in fx["simulated"]


def test_verilog_and_synth_take_a_scene(tmp_path, capsys):
    """``--scene`` elaborates the scene's effects; a broken scene file stops
    both commands with one line and no output."""
    bad = tmp_path / "bad.toml"
    bad.write_text('[mesh]\nbuiltin = "sphere"\n[material]\nshininess = 0.5\n')
    for argv in (["verilog", "--scene", str(bad), "-o", str(tmp_path / "v" / "p.v")],
                 ["synth", "--scene", str(bad), "--out", str(tmp_path / "s")]):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "material.shininess" in err[0]
    assert not (tmp_path / "v").exists() and not (tmp_path / "s").exists()
