"""The ``arcshade`` command: the main job's outputs and its handling of bad
input (one line, exit status 2, no traceback, nothing written)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from arcshade.model.config import PipelineConfig
from arcshade.sim.cli import main

from .accuracy import MARGIN, load
from .hard_cases import toml_of

PNG = b"\x89PNG\r\n\x1a\n"


def run_cli(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "arcshade.sim.cli", *args],
        capture_output=True, text=True, cwd=cwd, timeout=300,
    )


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "out"
    p = run_cli("run", "--out", str(out))
    assert p.returncode == 0, p.stderr
    return out, p


def test_default_run_writes_every_output(default_run):
    out, p = default_run
    assert "triangles" in p.stdout and "quantisation" in p.stdout
    rep = json.loads((out / "report.json").read_text())
    for key in ("pixels", "triangles", "config", "sim"):
        assert key in rep
    assert rep["cycles"]["total"] > rep["pixels"] > 40_000
    for part in ("approximation", "quantisation", "total", "vs_phong"):
        for stat in ("max_deg", "mean_deg", "p99_deg"):
            assert rep["error"][part][stat] >= 0
    # the errors are the default configuration's on the default scene, as
    # tests/accuracy.json records them (test_accuracy.py holds the record)
    want = load()["default"]["default scene"]
    for part in ("quantisation", "approximation"):
        for stat in ("max", "mean"):
            assert rep["error"][part][f"{stat}_deg"] == pytest.approx(want[part][stat], rel=MARGIN)
    for name in ("shaded.png", "reference.png", "error.png", "compare.png"):
        assert (out / name).read_bytes()[:8] == PNG
    # the shading's error in 8-bit LSBs: the lane N.L is off by at most the
    # total error's chord, so 255 w (N.L) (w = 0.9, the material's diffuse
    # coefficient) by less than 255 rad(total max) < 0.1 here; two values
    # that close, each rounded to an integer, differ by at most one
    assert 255.0 * np.radians(rep["error"]["total"]["max_deg"]) < 1.0
    assert rep["error"]["intensity_lsb"]["max"] <= 1.0
    with np.load(out / "pixels.npz") as z:
        n = rep["pixels"]
        for k in ("x", "y", "tri", "raw", "normal", "algorithm", "reference"):
            assert z[k].shape[0] == n
        assert z["raw"].shape == (n, 3) and z["raw"].dtype.kind == "i"
        np.testing.assert_array_equal(z["normal"], z["raw"] * 2.0**-15)


def test_pngs_open_as_images(default_run):
    from PIL import Image

    out, _ = default_run
    with Image.open(out / "shaded.png") as im:
        assert im.size == (256, 256)
    with Image.open(out / "error.png") as im:
        assert im.size[0] > 300  # the heat map has axes and a colour bar


def test_rerun_is_deterministic(default_run, tmp_path):
    out, _ = default_run
    assert main(["run", "--out", str(tmp_path), "-q"]) == 0
    a = json.loads((out / "report.json").read_text())
    b = json.loads((tmp_path / "report.json").read_text())
    a.pop("timing_s")
    b.pop("timing_s")
    assert a == b
    with np.load(out / "pixels.npz") as za, np.load(tmp_path / "pixels.npz") as zb:
        for k in za.files:
            np.testing.assert_array_equal(za[k], zb[k])


def test_triangles_file(tmp_path):
    f = tmp_path / "tris.json"
    f.write_text(json.dumps({"width": 32, "height": 24, "triangles": [
        {"v": [[1.2, 2.5], [30.5, 4.25], [12, 22.75]],
         "n": [[0, 0, 1], [0.3, 0, 1], [0, 0.3, 1]]},
    ]}))
    out = tmp_path / "o"
    assert main(["run", "--triangles", str(f), "--out", str(out), "-q"]) == 0
    rep = json.loads((out / "report.json").read_text())
    assert rep["triangles"] == 1 and rep["scene"]["width"] == 32
    assert 250 < rep["pixels"] < 350  # area about 298 pixels


GOOD_TRI = {"v": [[1, 1], [9, 2], [3, 8]], "n": [[0, 0, 1], [0, 0, 1], [0, 0, 1]]}
BAD_TRIANGLES = [
    ("{not json", "line 1 column 2"),
    ("[]", "top level"),
    (json.dumps({"width": 8, "triangles": []}), "height: missing"),
    (json.dumps({"width": 0, "height": 8, "triangles": []}), "width: expected an integer"),
    (json.dumps({"width": 8, "height": 8, "triangles": {}}), "triangles: expected a list"),
    (json.dumps({"width": 8, "height": 8, "triangles": [GOOD_TRI, {"v": [[1, 1]], "n": []}]}),
     "triangles[1].v: expected a list of 3"),
    (json.dumps({"width": 8, "height": 8, "triangles": [
        {**GOOD_TRI, "n": [[0, 0, 1], [0, 0, 0], [0, 0, 1]]}]}),
     "triangles[0].n[1]: normal has zero"),
    (json.dumps({"width": 8, "height": 8, "triangles": [
        {**GOOD_TRI, "n": [[0, 0, 1], [0, 0, 1], [0, "x", 1]]}]}),
     "triangles[0].n[2][1]: expected a number"),
    ('{"width": 8, "height": 8, "triangles": [{"v": [[1, 1], [9, 2], [3, 8]], '
     '"n": [[0, 0, NaN], [0, 0, 1], [0, 0, 1]]}]}', "triangles[0].n[0][2]: nan is not finite"),
    (json.dumps({"width": 8, "height": 8, "triangles": [
        {**GOOD_TRI, "v": [[1, 1], [9, 1e9], [3, 8]]}]}), "triangles[0].v[1]: coordinate outside"),
    (json.dumps({"width": 8, "height": 8, "triangles": [{**GOOD_TRI, "c": 1}]}),
     "triangles[0].c: unknown key"),
]


def assert_refused(tmp_path, option, name, text, message):
    """The run refuses the file: one line naming it and the problem, exit
    status 2, no traceback, no output folder and no staging folder."""
    f = tmp_path / name
    f.write_text(text)
    out = tmp_path / "out"
    p = run_cli("run", option, str(f), "--out", str(out))
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in p.stderr
    assert str(f) in lines[0] and message in lines[0], lines[0]
    assert not out.exists()
    assert list(tmp_path.iterdir()) == [f]


@pytest.mark.parametrize("text,message", BAD_TRIANGLES)
def test_bad_triangles_file(tmp_path, text, message):
    assert_refused(tmp_path, "--triangles", "bad.json", text, message)


BAD_CONFIGS = [
    ("[formats\n", "not valid TOML"),
    ("[formats]\nnormal_frac = 'x'\n", "formats.normal_frac: expected an integer"),
    ("[formats]\nnormal_frac = 2\n", "formats.normal_frac = 2 is outside"),
    ("[formats]\nnormal_frac = 24\nguard_bits = 10\n", "state_frac"),
    ("[method]\nmode = 'per-pixel'\n", 'method.mode: "per-pixel" is not one of'),
    ("[method]\nsetup = 'exact'\n", "float64 reference"),
    ("[pipeline]\n", "unknown section [pipeline]"),
    ("[timing]\nrow_fifo = 0\n", "timing.row_fifo = 0"),
    # the RTL's own registers: the setup's schedule, the span start's queue,
    # the span unit's output stage
    ("[timing]\nsetup_cycles = 1\n", "timing.setup_cycles = 1: the setup's schedule needs"),
    ("[timing]\nrow_latency = 1\n", "timing.row_latency = 1: the row unit's schedule needs"),
    ("[timing]\npixel_latency = 0\n", "timing.pixel_latency = 0 is outside [1, 1000]"),
    ("[formats]\nguard = 3\n", "formats.guard: unknown key"),
    # the [effects] table a run derives from its scene (Effects.to_dict)
    ("[effects]\nshade = 'false'\n", "effects.shade: expected true or false, got 'false'"),
    ("[effects]\nlanes = 'bogus'\n", "effects.lanes: expected one of normal, dots"),
    ("[effects]\nshade = true\nlanes = 'dots'\n[[effects.terms]]\nkind = 'diffuse'\n"
     "light = 0\nvector = [nan, 0, 1]\nweight = 1.0\npower = 1\n",
     "effects.terms[0].vector: expected a unit vector of 3 finite numbers, got [nan, 0, 1]"),
    ("[effects]\nshade = true\nlanes = 'dots'\n[[effects.terms]]\nkind = 'diffuse'\n"
     "light = 0\nvector = [0, 1]\nweight = 1.0\npower = 1\n", "effects.terms[0].vector"),
    ("[effects]\nshade = true\nlanes = 'dots'\n[[effects.terms]]\nkind = 'foo'\n"
     "light = 0\nvector = [0, 0, 1]\nweight = 1.0\npower = 1\n",
     "effects.terms[0].kind: expected one of diffuse, specular, intensity, got 'foo'"),
    ("[effects]\nshade = true\nlanes = 'dots'\n[[effects.terms]]\nkind = 'diffuse'\n"
     "light = 99\nvector = [0, 0, 1]\nweight = -5\npower = 1\n",
     "effects.terms[0].light: expected an integer in [0, 15], got 99"),
]


def test_an_effects_table_reads_back_what_a_run_writes():
    """The effects every example scene derives (its lights' unit vectors
    and halfway vectors, whole powers) pass the checks of ``[effects]``
    and read back equal."""
    from arcshade.model.effects import Effects, all_effects, scene_effects
    from arcshade.model.scene_file import load_scene, screen_triangles
    from arcshade.sim.examples import example_names, scene_path

    for name in example_names():
        scene, _ = screen_triangles(load_scene(scene_path(name)))
        for fx in (scene_effects(scene), all_effects(scene)):
            assert Effects.from_dict(fx.to_dict()) == fx, name


@pytest.mark.parametrize("text,message", BAD_CONFIGS)
def test_bad_config_file(tmp_path, text, message):
    assert_refused(tmp_path, "--config", "bad.toml", text, message)


def test_binary_file_is_one_line(tmp_path):
    f = tmp_path / "bad.json"
    f.write_bytes(b"\xff\xfe\x00")
    p = run_cli("run", "--triangles", str(f), "--out", str(tmp_path / "o"))
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1 and "Traceback" not in p.stderr
    assert str(f) in lines[0] and "not UTF-8" in lines[0]
    assert list(tmp_path.iterdir()) == [f]  # no output folder, no staging folder


def test_missing_file_is_one_line(tmp_path):
    p = run_cli("run", "--triangles", str(tmp_path / "nope.json"), "--out", str(tmp_path / "o"))
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1 and "Traceback" not in p.stderr
    assert f"{tmp_path / 'nope.json'}: cannot read" in lines[0]
    assert list(tmp_path.iterdir()) == []


def _spread_triangle(deg):
    """A triangle whose first two vertex normals are ``deg`` apart."""
    a = np.radians(deg)
    return {"width": 16, "height": 16, "triangles": [
        {"v": [[1, 1], [14, 2], [3, 13]],
         "n": [[0, 0, 1], [float(np.sin(a)), 0, float(np.cos(a))], [0, 0, 1]]}]}


@pytest.mark.parametrize("deg", [89.5, 90.5, 178.5, 179.5])
def test_the_normal_spread_limit_on_both_sides(deg, tmp_path, capsys):
    """Vertex normals up to 179 degrees apart run (beyond the pipeline's 90
    the front end splits the triangle, and the report counts it); nearer
    opposite, one line naming the triangle, its corners and the angle, and
    no output folder."""
    f = tmp_path / "t.json"
    f.write_text(json.dumps(_spread_triangle(deg)))
    out = tmp_path / "o"
    code = main(["run", "--triangles", str(f), "--out", str(out), "-q"])
    err = capsys.readouterr().err.strip().splitlines()
    if deg < 179:
        assert code == 0 and err == []
        rep = json.loads((out / "report.json").read_text())
        assert rep["subdivision"]["out_of_range"] == (deg > 90)
        assert rep["saturated_outputs"] == 0
    else:
        assert code == 2 and not out.exists()
        assert err == [f"arcshade: error: {f}: triangles[0].n[0] and n[1]: vertex normals "
                       f"{deg:.1f} deg apart, within 1 deg of opposite: no great circle joins "
                       "them (give the corner its own normal, or split the face)"], err


def test_an_output_folder_that_cannot_be_written_is_refused_before_the_run(tmp_path, capsys):
    """Before any work: one line naming the folder as given (not a staging
    folder), exit 2, nothing left behind."""
    (tmp_path / "a_file").write_text("")
    for out, problem in ((tmp_path / "a_file", "exists and is not a folder"),
                         (tmp_path / "a_file" / "out", "cannot write the output folder there"),
                         (Path("/proc/arcshade-out"), "cannot write the output folder there")):
        assert main(["run", "--out", str(out), "-q"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert err == [f"arcshade: error: {out}: {problem}" + err[0].split(problem, 1)[1]]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]


def test_no_command_means_run_and_size_is_the_default_scene_s(tmp_path, capsys):
    """``arcshade --size 16`` runs the default scene at 16 x 16; ``--size``
    beside a scene, which gives its own size, is refused rather than
    dropped."""
    out = tmp_path / "o"
    assert main(["--size", "16", "--out", str(out), "-q"]) == 0
    assert json.loads((out / "report.json").read_text())["scene"]["width"] == 16
    assert main(["icosahedron", "--size", "32", "--out", str(tmp_path / "bad")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--size: sizes the built-in default scene only" in err[0]
    assert not (tmp_path / "bad").exists()


def test_failed_run_keeps_the_previous_good_result(default_run, tmp_path):
    """A refused run into a folder of an earlier run leaves every one of its
    files as it was, and adds none."""
    out, _ = default_run

    def files():
        return {p.name: p.read_bytes() for p in sorted(out.iterdir())}

    before = files()
    assert {"report.json", "pixels.npz", "shaded.png", "reference.png", "error.png",
            "compare.png"} <= set(before)
    f = tmp_path / "bad.json"
    f.write_text("{")
    assert main(["run", "--triangles", str(f), "--out", str(out)]) == 2
    assert files() == before
    assert list(out.parent.iterdir()) == [out]  # no staging folder beside it


def test_config_command_prints_the_defaults(capsys):
    assert main(["config"]) == 0
    text = capsys.readouterr().out
    assert PipelineConfig.from_dict(tomllib.loads(text)) == PipelineConfig()


@pytest.mark.rtl
def test_run_with_the_rtl_in_pysim(tmp_path):
    """`--sim pysim`: the report says whether the RTL matched, with the
    RTL's cycle count beside the model's."""
    f = tmp_path / "tris.json"
    f.write_text(json.dumps({"width": 16, "height": 12, "triangles": [
        {"v": [[1.2, 1.5], [12.5, 3.25], [4, 10.75]],
         "n": [[0, 0, 1], [0.3, 0, 1], [0, 0.3, 1]]},
        {"v": [[-2, 6], [15, 7], [9, 11.5]], "n": [[0.1, 0, 1], [0, 0.2, 1], [0, 0, 1]]},
    ]}))
    out = tmp_path / "o"
    assert main(["run", "--triangles", str(f), "--sim", "pysim", "--out", str(out), "-q"]) == 0
    rep = json.loads((out / "report.json").read_text())
    assert rep["sim"]["name"] == "pysim" and rep["sim"]["cycle_exact"] is True
    assert rep["bit_exact"] is True and rep["mismatches"]["count"] == 0
    assert rep["cycles"]["total"] == rep["cycles"]["model"]


def _report_without_run_fields(path):
    """report.json without what differs by design between runs (timings) and
    between simulators (which one ran, and its comparison with the model)."""
    rep = json.loads(path.read_text())
    for k in ("timing_s", "sim", "bit_exact", "mismatches"):
        rep.pop(k, None)
    return rep


@pytest.fixture(scope="module")
def identity_inputs(tmp_path_factory):
    """Small hard cases on the screen test_simulators uses, in its
    configuration (so that the two share one Verilator build), and the
    golden model's outputs for them."""
    from arcshade.model.hard_cases import catalogue, catalogue_scene

    d = tmp_path_factory.mktemp("identity")
    scene = catalogue_scene(64, 28, cases=[catalogue()[i] for i in (0, 3, 4, 8)])
    f = d / "tris.json"
    f.write_text(json.dumps({"width": scene.width, "height": scene.height, "triangles": [
        {"v": v.tolist(), "n": n.tolist()}
        for v, n in zip(scene.verts, scene.normals, strict=True)]}))
    cfg = d / "cfg.toml"
    cfg.write_text(toml_of(PipelineConfig().replace(method={"subdivide_depth": 0})))
    first = d / "golden"
    assert main(["run", "--triangles", str(f), "--config", str(cfg), "--out", str(first),
                 "-q"]) == 0
    return f, cfg, first


@pytest.mark.parametrize("sim", [
    "golden",
    pytest.param("pysim", marks=pytest.mark.rtl),
    pytest.param("verilator", marks=[pytest.mark.rtl, pytest.mark.skipif(
        shutil.which("verilator") is None, reason="verilator not installed")]),
])
def test_outputs_are_byte_identical_across_runs_and_simulators(sim, identity_inputs, tmp_path):
    """The same inputs give byte-identical pixels.npz and images, and
    report.json equal apart from timing and simulator fields, from the
    golden model twice and from the Amaranth simulator and Verilator
    (Icarus, at one cycle a second in this configuration, is checked bit
    exact in test_simulators)."""
    f, cfg, first = identity_inputs
    out = tmp_path / sim
    assert main(["run", "--triangles", str(f), "--config", str(cfg), "--sim", sim,
                 "--out", str(out), "-q"]) == 0
    assert (out / "pixels.npz").read_bytes() == (first / "pixels.npz").read_bytes()
    assert _report_without_run_fields(out / "report.json") == _report_without_run_fields(
        first / "report.json")
    for png in ("shaded.png", "reference.png"):
        assert (out / png).read_bytes() == (first / png).read_bytes()
    if sim != "golden":
        assert json.loads((out / "report.json").read_text())["bit_exact"] is True


def test_example_scenes_by_name_from_any_folder(tmp_path, monkeypatch, capsys):
    """``arcshade run vase`` outside a checkout: the examples are installed
    with the package (package data ``arcshade/scenes``); an unknown name is
    one line listing them."""
    from arcshade.sim.examples import example_names

    monkeypatch.chdir(tmp_path)
    assert {"sphere", "vase", "icosahedron", "normals", "two-lights"} <= set(example_names())
    assert main(["run", "icosahedron", "--out", str(tmp_path / "out"), "-q"]) == 0
    rep = json.loads((tmp_path / "out" / "report.json").read_text())
    assert rep["scene"]["name"] == "icosahedron"
    assert main(["run", "teapot", "--out", str(tmp_path / "bad")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "examples: dense, icosahedron, normals" in err[0]
    assert not (tmp_path / "bad").exists()
    # a mistyped path is not taken for the example of its last part's name
    missing = tmp_path / "nowhere" / "vase"
    assert main(["run", str(missing), "--out", str(tmp_path / "bad")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"{missing}: no such scene file" in err[0]
    assert not (tmp_path / "bad").exists()


@pytest.mark.parametrize("signum", [2, 15])
def test_an_interrupt_is_one_line_and_the_signal_s_exit_status(signum, tmp_path):
    """Ctrl-C (SIGINT) or SIGTERM mid-command: one line, no traceback, exit
    status 128 plus the signal, and the output folder not made (the run's
    files are staged, and the staging folder goes on the way out)."""
    import signal

    name = signal.Signals(signum).name
    out = tmp_path / "out"
    # (SIGINT's handler set as a terminal's session finds it: a test runner's
    # worker may have inherited SIGINT ignored)
    script = ("import os, signal, sys, arcshade.sim.run as r; "
              "signal.signal(signal.SIGINT, signal.default_int_handler); "
              f"r.write_json = lambda *a: os.kill(os.getpid(), {signum}); "
              "from arcshade.sim.cli import main; "
              f"sys.exit(main(['run', '--size', '16', '--out', {str(out)!r}]))")
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 128 + signum, r.stderr
    assert r.stderr.endswith(f"\narcshade: run: interrupted ({name})\n")  # after progress
    assert "Traceback" not in r.stderr
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_a_triangle_that_covers_no_pixel_centre_takes_no_setup_slot(tmp_path):
    """A sliver between pixel centres (and one wholly off screen) is dropped
    before the pipeline: the run's cycles and pixels are those of the
    stream without them, and the report counts them."""
    good = {"v": [[1.2, 1.5], [12.5, 3.25], [4, 10.75]],
            "n": [[0, 0, 1], [0.3, 0, 1], [0, 0.3, 1]]}
    sliver = {"v": [[2.1, 5.1], [9.9, 5.2], [5.0, 5.3]], "n": [[0, 0, 1]] * 3}
    off = {"v": [[20, 2], [30, 3], [25, 9]], "n": [[0, 0, 1]] * 3}
    reports = []
    for name, tris in (("with", [sliver, good, off]), ("without", [good])):
        f = tmp_path / f"{name}.json"
        f.write_text(json.dumps({"width": 16, "height": 12, "triangles": tris}))
        out = tmp_path / name
        assert main(["run", "--triangles", str(f), "--out", str(out), "-q"]) == 0
        reports.append(json.loads((out / "report.json").read_text()))
    with_, without = reports
    assert with_["front_end"] == {"no_pixels": 2} and without["front_end"] == {"no_pixels": 0}
    assert with_["triangles"] == without["triangles"] == 1
    assert with_["cycles"] == without["cycles"] and with_["pixels"] == without["pixels"]
