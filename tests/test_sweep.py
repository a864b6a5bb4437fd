"""``arcshade sweep`` and ``arcshade advise``: a reduced sweep end to end,
its cache (an interrupted or repeated sweep measures nothing twice), the
same rows in one process, in two and on a Dask cluster the test starts, the
Pareto front, and the advisor's answer checked against its own measurements."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from arcshade.model.config import PipelineConfig
from arcshade.sim import sweep
from arcshade.sim.cli import main

#: a short grid: the base and one point per knob direction
SMALL = {"normal_frac": [10], "mode": ["per-scanline"]}


@pytest.fixture
def small_grid(monkeypatch):
    monkeypatch.setitem(sweep.GRIDS, "small", SMALL)
    return "small"


def test_reduced_sweep_writes_its_tables_and_plots(tmp_path):
    """The grid the README names: every point measured, the base point equal
    to ``arcshade run`` on the same scene, one plot per scene."""
    out = tmp_path / "sweep"
    assert main(["sweep", "--scenes", "sphere,icosahedron", "--grid", "reduced", "--jobs", "2",
                 "--out", str(out), "-q"]) == 0
    rows = json.loads((out / "sweep.json").read_text())["rows"]
    per_scene = len(sweep.points(["sphere"], "reduced", PipelineConfig()))
    assert per_scene == 8  # the base, and the grid's values other than the base's
    assert len(rows) == 2 * per_scene
    with open(out / "sweep.csv", newline="") as f:
        table = list(csv.DictReader(f))
    assert len(table) == len(rows) and {r["pareto"] for r in table} <= {"0", "1"}
    report = (out / "report.md").read_text()
    for scene in ("sphere", "icosahedron"):
        assert (out / f"pareto_{scene}.png").read_bytes()[:4] == b"\x89PNG"
        assert f"## {scene}" in report
    assert "per-triangle does not beat per-scanline" in report  # measured: see docs/sweep.md
    run = tmp_path / "run"
    scene = Path(__file__).resolve().parents[1] / "scenes" / "sphere.toml"
    assert main(["run", str(scene), "--out", str(run), "-q"]) == 0
    rep = json.loads((run / "report.json").read_text())
    base = next(r for r in rows if r["scene"] == "sphere" and r["point"] == "base")
    assert base["error_max_deg"] == rep["error"]["total"]["max_deg"]
    assert base["cycles"] == rep["cycles"]["total"]
    # fewer normal bits: a larger error; the cycle count does not depend on widths
    narrow = next(r for r in rows if r["scene"] == "sphere" and r["point"] == "normal_frac=10")
    assert narrow["error_max_deg"] > 2 * base["error_max_deg"]
    assert narrow["cycles"] == base["cycles"]
    # the baselines: Phong has the normal error, Gouraud only the image's, and
    # shades worse than the method (at the vertices); both are in the report
    phong = next(r for r in rows if r["scene"] == "sphere" and r["point"] == "interpolation=phong")
    gouraud = next(r for r in rows
                   if r["scene"] == "sphere" and r["point"] == "interpolation=gouraud")
    assert phong["error_max_deg"] > 0 and phong["mode"] == "per-scanline"
    assert gouraud["error_max_deg"] is None
    assert gouraud["image_error_max_lsb"] > base["image_error_max_lsb"]
    assert report.count("**baselines**") == 2


def test_a_repeated_sweep_measures_nothing(small_grid, tmp_path, monkeypatch):
    assert main(["sweep", "--scenes", "sphere", "--grid", small_grid, "--out",
                 str(tmp_path / "a"), "-q"]) == 0

    def refuse(point):
        raise AssertionError(f"{point.label} measured again")

    monkeypatch.setattr(sweep, "_measure", refuse)
    assert main(["sweep", "--scenes", "sphere", "--grid", small_grid, "--out",
                 str(tmp_path / "b"), "-q"]) == 0
    first, again = (tmp_path / "a" / "sweep.json"), (tmp_path / "b" / "sweep.json")
    assert first.read_text() == again.read_text()


def test_processes_and_a_dask_cluster_give_the_same_rows(small_grid, tmp_path, monkeypatch):
    distributed = pytest.importorskip("distributed")
    # a fresh cache, so that every runner measures the points itself
    monkeypatch.setenv("ARCSHADE_CACHE", str(tmp_path / "cache-1"))
    pts = sweep.points(["sphere"], small_grid, PipelineConfig())
    one = sweep.run_sweep(pts, jobs=1)
    monkeypatch.setenv("ARCSHADE_CACHE", str(tmp_path / "cache-2"))
    two = sweep.run_sweep(pts, jobs=2)
    monkeypatch.setenv("ARCSHADE_CACHE", str(tmp_path / "cache-3"))
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        cluster.scale(2)
        on_dask = sweep.run_sweep(pts, dask=cluster.scheduler_address)
    assert one == two == on_dask
    for name in ("cache-1", "cache-2", "cache-3"):
        assert len(list((tmp_path / name / "sweep").glob("*/point.json"))) == len(pts)


def test_pareto_front():
    cost = [1, 2, 3, 2, 4]
    error = [5, 3, 1, 4, 1]
    # (2, 4) is beaten by (2, 3); (4, 1) by (3, 1)
    np.testing.assert_array_equal(sweep.pareto(cost, error), [True, True, True, False, False])
    # a third objective can rescue a point: (4, 1) is the smallest in area
    area = [3, 3, 3, 3, 1]
    np.testing.assert_array_equal(sweep.pareto(cost, error, area),
                                  [True, True, True, False, True])


def test_the_advisor_meets_the_target_and_one_bit_less_does_not(tmp_path):
    out = tmp_path / "adv"
    assert main(["advise", "sphere", "--max-deg", "0.05", "--out", str(out), "-q"]) == 0
    rec = json.loads((out / "advise.json").read_text())
    a = rec["advised"]
    assert a["error_max_deg"] <= 0.05
    assert rec["uniform"]["error_max_deg"] <= 0.05
    top = {k: max(r) for k, r in sweep.ADVISE_RANGES.items()}
    # each width was searched with the others at their largest: one less fails
    chosen = {}
    for knob in ("normal_frac", "guard_bits", "coef_bits"):
        less = {**top, **chosen, knob: a[knob] - 1}
        if a[knob] - 1 >= min(sweep.ADVISE_RANGES[knob]):
            row = sweep._at(sweep._scene_path("sphere"), PipelineConfig(), None, **less)
            assert row["error_max_deg"] > 0.05, knob
        chosen[knob] = a[knob]


@pytest.mark.parametrize("argv, message", [
    (["advise", "sphere"], "give --max-lsb or --max-deg"),
    (["advise", "sphere", "--max-lsb", "-1"], "--max-lsb: -1.0 must be above 0"),
    (["sweep", "--scenes", "nowhere"], "--scenes: nowhere: no such scene file"),
    (["sweep", "--grid", "huge"], "--grid: 'huge' is not one of"),
    (["sweep", "--jobs", "0"], "--jobs: 0 is outside"),
])
def test_bad_sweep_and_advise_arguments(argv, message, tmp_path, capsys):
    assert main([*argv, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]
    assert not (tmp_path / "o").exists()


def test_cells_add_the_whole_pipelines_word_level_count(small_grid, tmp_path, monkeypatch):
    """``--cells``: each row gains the whole pipeline's cell and multiplier
    counts and the MULT18X18D it needs, of its own configuration
    (``word_cells`` and ``multiplier_demand`` themselves are exercised by
    bench/ and test_synth.py; here their plumbing), and the report's table
    shows them."""
    from arcshade.sim import synth

    seen = []

    def fake(cfg, width, height, block="pipeline", say=None):
        seen.append((cfg.method.mode.value, block))
        return {"cells": 1000 + len(seen), "mul": 7, "by_type": {}}

    # a cache of its own: the fake counts must neither come from nor land in
    # a real one (a cached point would skip the counting altogether)
    monkeypatch.setenv("ARCSHADE_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(synth, "word_cells", fake)
    monkeypatch.setattr(synth, "multiplier_demand",
                        lambda cfg, width, height, block="pipeline", say=None: 200 + len(seen))
    out = tmp_path / "sweep"
    assert main(["sweep", "--scenes", "sphere", "--grid", small_grid, "--cells", "--out",
                 str(out), "-q"]) == 0
    rows = json.loads((out / "sweep.json").read_text())["rows"]
    assert sorted(seen) == [("per-scanline", "pipeline"), ("per-triangle", "pipeline"),
                            ("per-triangle", "pipeline")]
    assert all(r["pipeline_mul"] == 7 and r["pipeline_cells"] > 1000 for r in rows)
    # each row's MULT18X18D count is its own configuration's (taken after its cells)
    assert all(r["pipeline_mult18x18d"] == r["pipeline_cells"] - 800 for r in rows)
    report = (out / "report.md").read_text()
    assert "pipeline_cells" in report and "pipeline_mult18x18d" in report


def test_a_baseline_ranks_only_with_its_extra_units_counted():
    """With ``--synth spans`` Phong's normaliser is outside the synthesised
    block, so its point is shown but never the cheapest or on a front."""
    def row(point, interp, deg, lut4, block):
        return {"scene": "s", "point": point, "knob": "interpolation" if interp != "arc"
                else "base", "value": None, "interpolation": interp, "mode": "per-scanline",
                "normal_frac": 15, "guard_bits": 8, "coef_bits": 18,
                "error_max_deg": deg, "error_p99_deg": deg, "quantisation_max_deg": deg,
                "error_max_lsb": deg, "image_error_max_lsb": 1.0, "image_error_mean_lsb": 0.1,
                "cycles": 100, "lut4": lut4, "ff": 1, "mult18x18d": 1, "bram": 0,
                "fmax_mhz": 50.0, "frame_us": 2.0, "synth_block": block}

    for block, ranked in (("spans", False), ("pixels", True)):
        rows = [row("base", "arc", 0.02, 600, block),
                row("interpolation=phong", "phong", 0.01, 300, block)]
        flags = sweep._pareto_flags(rows)
        assert bool(flags[1]) is ranked
        cheapest = "interpolation=phong" if ranked else "base"
        assert f"**Cheapest within 0.5 LSB**: {cheapest}" in sweep.report_markdown(rows)


def test_the_clock_grid_varies_the_loop_phases_around_the_base(tmp_path, monkeypatch):
    """``--grid clock``: the base (lookahead 2) and lookahead 1, 4 and 8, each
    a valid configuration with only the lookahead changed."""
    pts = sweep.points(["sphere"], "clock", PipelineConfig())
    assert [p.label for p in pts] == ["base", "lookahead=1", "lookahead=4", "lookahead=8"]
    base = pts[0].config()
    for p in pts[1:]:
        cfg = p.config()
        assert cfg.method.lookahead == p.value
        assert cfg.replace(method={"lookahead": base.method.lookahead}) == base
    # each row says its lookahead, and the report sets the points in its order
    monkeypatch.setenv("ARCSHADE_CACHE", str(tmp_path))
    rows = [sweep.evaluate(p) for p in (pts[0], pts[3])]
    assert [r["lookahead"] for r in rows] == [2, 8]
    assert "- **lookahead**: base: " in sweep.report_markdown(rows)


def _slow_but_the_first(point):
    import time

    if point.knob != "base":
        time.sleep(120)
    return {"knob": point.knob}


def test_an_interrupted_sweep_stops_its_workers(monkeypatch):
    """Interrupted while points run in processes, the sweep stops at once:
    the points still running are stopped, not waited for (they would take
    120 s each; 60 s is far more than stopping two processes takes)."""
    import multiprocessing
    import time

    pts = sweep.points(["sphere"], "reduced", PipelineConfig())[:4]
    monkeypatch.setattr(sweep, "evaluate", _slow_but_the_first)

    def interrupt(done, total, row):
        raise KeyboardInterrupt

    t0 = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        sweep.run_sweep(pts, jobs=2, progress=interrupt)
    assert time.monotonic() - t0 < 60
    assert multiprocessing.active_children() == []


def test_the_setup_grid_prices_the_setups_pace_on_the_dense_scene(tmp_path, monkeypatch):
    """``--grid setup`` on ``dense`` (one to four pixels a triangle): with a
    base that lets triangles overlap in setup (a triangle every 2 cycles,
    128 in flight for a latency of about 190, a row a cycle), a slower
    interval or fewer triangles in flight cost cycles, and the frame goes
    from bound by the pixels to bound by the setup."""
    monkeypatch.setenv("ARCSHADE_CACHE", str(tmp_path / "cache"))
    base = tmp_path / "fast.toml"
    base.write_text("[timing]\nsetup_interval = 2\nsetup_queue = 128\nrow_interval = 1\n")
    out = tmp_path / "sweep"
    assert main(["sweep", "--scenes", "dense", "--grid", "setup", "--config", str(base),
                 "--out", str(out), "-q"]) == 0
    rows = {r["point"]: r for r in json.loads((out / "sweep.json").read_text())["rows"]}
    assert rows["base"]["bound_by"] == "pixels" and rows["base"]["cycles_per_pixel"] < 2
    by_interval = [rows[p]["cycles"] for p in ("base", "setup_interval=4", "setup_interval=8")]
    by_queue = [rows[p]["cycles"] for p in ("base", "setup_queue=48", "setup_queue=16")]
    assert by_interval == sorted(by_interval) and by_queue == sorted(by_queue)
    assert rows["setup_interval=8"]["bound_by"] == rows["setup_queue=16"]["bound_by"] == "setup"
    assert "setup_queue" in (out / "report.md").read_text()
