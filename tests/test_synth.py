"""``arcshade synth``: yosys and nextpnr-ecp5 on a small block, the figures
read from their JSON reports, the multiplier reference from the same run,
and results cached by configuration."""

from __future__ import annotations

import json
import os
import re
import shutil
import sys

import pytest
from arcshade.model.config import PipelineConfig
from arcshade.model.errors import InputError
from arcshade.sim import synth
from arcshade.sim.cli import main

from .hard_cases import CONFIGS, toml_of

pytestmark = [pytest.mark.rtl, pytest.mark.skipif(
    (shutil.which("yosys") is None and synth._yowasp_exe("yosys") is None)
    or (shutil.which("nextpnr-ecp5") is None and synth._yowasp_exe("nextpnr-ecp5") is None),
    reason="yosys / nextpnr-ecp5 (native or yowasp) not installed")]


def _no_flow(*a, **k):
    raise AssertionError("the flow ran")


def one_line_refusal(capsys, pattern: str):
    """The refusal on stderr (one line, no traceback) and its match of ``pattern``."""
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    m = re.search(pattern, err)
    assert m, err
    return err, m


@pytest.fixture(scope="module")
def narrow_spans(tmp_path_factory):
    d = tmp_path_factory.mktemp("synth")
    (d / "narrow.toml").write_text(toml_of(CONFIGS["narrow"][0]))
    assert main(["synth", "--config", str(d / "narrow.toml"), "--block", "spans",
                 "--out", str(d / "out"), "-q"]) == 0
    return d, json.loads((d / "out" / "synth.json").read_text())


def test_synth_reports_area_and_timing_of_the_block(narrow_spans):
    _, rec = narrow_spans
    assert rec["device"] == {"family": "ECP5", "part": "LFE5U-85F", "package": "CABGA381",
                             "speed": 6}
    assert rec["block"] == "spans"
    # three lanes, one multiply each: 12-bit coefficient x 14-bit state fit one DSP
    assert rec["mult18x18d"] == 3
    # counted before the flow, by synth_ecp5's own multiplier split
    assert rec["mult18x18d_demand"] == rec["mult18x18d"]
    assert rec["lut4"] > 100 and rec["ff"] > 100 and rec["bram"] == 0
    # the bare registered 18x18 multiplier: well below the DSP's 250 MHz constraint
    assert 60 < rec["dsp_limit_mhz"] < 250
    assert 0 < rec["fmax_mhz"] < 250
    assert rec["fmax_over_dsp_limit"] == pytest.approx(rec["fmax_mhz"] / rec["dsp_limit_mhz"],
                                                       abs=1e-3)
    assert rec["mpixel_per_s"] == rec["fmax_mhz"]  # one pixel per clock
    cp = rec["critical_path"]
    assert cp["delay_ns"] == pytest.approx(1000 / rec["fmax_mhz"], rel=0.05)
    assert cp["logic_levels"] >= 1 and cp["from"] and cp["to"]


def test_the_record_names_the_tools_their_versions_and_the_seed(narrow_spans):
    _, rec = narrow_spans
    assert set(rec["tools"]) == {"yosys", "nextpnr-ecp5"}
    assert rec["tools"]["yosys"]["version"].startswith("Yosys ")
    assert "nextpnr" in rec["tools"]["nextpnr-ecp5"]["version"]
    assert all(t["source"] in ("native", "yowasp") for t in rec["tools"].values())
    assert rec["nextpnr_seed"] == synth.NEXTPNR_SEED == 1


def _fake_tool(folder, name, version):
    exe = folder / name
    exe.write_text(f"#!/bin/sh\necho '{version}'\necho \"$@\" > {folder}/{name}.args\n")
    exe.chmod(0o755)
    return exe


def test_native_tools_on_the_path_come_first(tmp_path, monkeypatch):
    """A native yosys and nextpnr-ecp5 on the PATH are taken before the
    yowasp builds, a native nextpnr with ``--threads``; ``--tools yowasp``
    passes them over."""
    _fake_tool(tmp_path, "yosys", "Yosys 9.99 (native)")
    _fake_tool(tmp_path, "nextpnr-ecp5", '"nextpnr-ecp5" (Version nextpnr-9.9)')
    monkeypatch.setenv("PATH", f"{tmp_path}:{os.environ['PATH']}")
    synth.find_tool.cache_clear()
    try:
        y = synth.find_tool("yosys")
        assert (y.source, y.version, y.argv) == ("native", "Yosys 9.99 (native)",
                                                 (str(tmp_path / "yosys"),))
        assert synth._tool("nextpnr-ecp5", threads=4) == [str(tmp_path / "nextpnr-ecp5"),
                                                          "--threads", "4"]
        assert synth.find_tool("yosys", "yowasp").source == "yowasp"
    finally:
        synth.find_tool.cache_clear()


def test_yowasp_tools_are_found_without_an_activated_environment(monkeypatch):
    """With the interpreter's scripts folder off the PATH (a virtual
    environment not activated), the yowasp builds are still found, beside
    the running interpreter; ``--tools native`` then says what is missing."""
    monkeypatch.setenv("PATH", "/nonexistent")
    synth.find_tool.cache_clear()
    try:
        t = synth.find_tool("yosys")
        assert t.source == "yowasp" and t.version.startswith("Yosys ")
        with pytest.raises(synth.SynthError, match="yosys is not on the PATH"):
            synth.find_tool("yosys", "native")
    finally:
        synth.find_tool.cache_clear()


def test_synth_results_are_cached(narrow_spans, monkeypatch):
    d, rec = narrow_spans

    def no_tools(*a, **k):
        raise AssertionError("the flow ran again")

    monkeypatch.setattr(synth, "run_flow", no_tools)
    cfg = PipelineConfig.load(d / "narrow.toml")
    again = synth.synthesise(cfg, 256, 256, block="spans")
    assert again["fmax_mhz"] == rec["fmax_mhz"] and again["lut4"] == rec["lut4"]


def test_router2_is_a_flow_of_its_own(narrow_spans):
    """nextpnr's router2 routes the netlist that yosys mapped for router1
    (the same cells), and is cached apart from it."""
    d, rec = narrow_spans
    cfg = PipelineConfig.load(d / "narrow.toml")
    again = synth.synthesise(cfg, 256, 256, block="spans", router="router2")
    assert (rec["router"], again["router"]) == ("router1", "router2")
    assert all(again[k] == rec[k] for k in ("lut4", "carry", "ff", "mult18x18d"))
    assert 0 < again["fmax_mhz"] < 250 and 60 < again["dsp_limit_mhz"] < 250
    with pytest.raises(InputError, match="--router: 'router3'"):
        synth.synthesise(cfg, 256, 256, block="spans", router="router3")


@pytest.mark.parametrize("args, message", [
    (["--speed", "5"], "--speed: 5"),
    (["--block", "shader"], "--block: 'shader'"),
    (["--width", "0"], "--width: 0"),
])
def test_bad_synth_arguments_are_refused(args, message, tmp_path, capsys):
    assert main(["synth", *args, "--out", str(tmp_path / "o"), "-q"]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_a_pipeline_the_device_cannot_hold_is_refused_before_the_flow(tmp_path, capsys,
                                                                       monkeypatch):
    """A pipeline whose blocks need more multipliers than the LFE5U-85F has
    is refused in one line, naming each block's share, before the flow,
    and without outputs. (The blocks' counts, yosys's own mapping, are
    stubbed: ``test_the_setups_multipliers_are_its_schedules_units`` checks
    a block's count, and a whole wide pipeline takes yosys many minutes.)"""
    monkeypatch.setattr(synth, "run_flow", _no_flow)
    shares = {"setup": 120, "rows": 60, "pixels": 12}
    counted = []

    def block_count(cfg, width, height, block, design_flow, what, say):
        counted.append(block)
        return {"num_cells_by_type": {"$__MUL18X18": shares[block]}}

    monkeypatch.setattr(synth, "_block_stat", block_count)
    (tmp_path / "wide.toml").write_text(toml_of(CONFIGS["wide"][0]))
    assert main(["synth", "--config", str(tmp_path / "wide.toml"), "--width", "64",
                 "--height", "32", "--out", str(tmp_path / "o"), "-q"]) == 2
    _, m = one_line_refusal(
        capsys, r"the pipeline maps to (\d+) MULT18X18D before yosys's resource sharing "
                r"\(triangle setup (\d+), row unit (\d+), pixel units (\d+)\); the LFE5U-85F "
                r"has 156, so it cannot be placed unless yosys's share pass merges (\d+) of them")
    total, *parts, over = map(int, m.groups())
    assert parts == [120, 60, 12] and total == 192 and over == 192 - synth.DEVICE_MULTIPLIERS
    assert sorted(set(counted)) == sorted(shares)  # each block counted, not the flow
    assert not (tmp_path / "o").exists()


def test_the_default_pipeline_s_multipliers_fit_the_device():
    """At the default intervals the setup's and the row unit's schedules
    share their multipliers: the whole pipeline maps to no more MULT18X18D
    than the LFE5U-85F has, so ``arcshade synth`` with no arguments goes on
    to the flow."""
    default = PipelineConfig()
    assert default.timing.setup_interval == 12
    assert synth.multiplier_demand(default, 64, 32) <= synth.DEVICE_MULTIPLIERS


def test_word_level_count_of_a_block_with_registers_of_constants():
    """``word_cells`` on the Phong baseline's row unit, whose pipeline stages
    hold products that its lanes tie to zero: registers of constants, which
    yosys's ``opt_dff`` used to leave with conflicting init values on their
    aliases ("Conflicting init values for signal"). It counts them, and the
    row unit's multipliers."""
    phong = PipelineConfig().replace(method={"interpolation": "phong", "mode": "per-scanline"})
    rows = synth.word_cells(phong, 64, 32, "rows")
    assert rows["cells"] > 100 and rows["mul"] > 0
    assert rows["cells"] == sum(rows["by_type"].values())


def test_the_setups_multipliers_are_its_schedules_units():
    """yosys maps the setup to the MULT18X18D its schedule binds (each
    multiplier class's units times their tiles), and half the interval
    needs more of them."""
    from arcshade.model.setup_graph import setup_schedule

    narrow = CONFIGS["narrow"][0]
    tiles = setup_schedule(narrow, 64, 32).multiplier_tiles
    assert synth.multiplier_demand(narrow, 64, 32, "setup") == tiles
    faster = narrow.replace(timing={"setup_interval": 1})
    assert setup_schedule(faster, 64, 32).multiplier_tiles > tiles


def forbid_nextpnr_on_the_design(monkeypatch) -> None:
    """Tools run as they do, but nextpnr on the design (not the multiplier
    probe) fails the test."""
    real_run = synth._run

    def run(cmd, cwd, log, what, say=None):
        if what == "nextpnr-ecp5" and "design.json" in cmd:
            raise AssertionError("nextpnr ran on the design")
        return real_run(cmd, cwd, log, what, say)

    monkeypatch.setattr(synth, "_run", run)


def test_a_mapped_design_over_the_device_logic_is_refused_without_nextpnr(tmp_path, capsys,
                                                                           monkeypatch):
    """With the device's logic cells set below what the narrow span unit maps
    to, ``synth`` refuses after yosys (classic ABC here: ``--mapper abc``) in
    one line, naming the counts, without running nextpnr on the design and
    without outputs; a second run gives the refusal from the cache."""
    monkeypatch.setenv("ARCSHADE_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(synth, "DEVICE_LOGIC_CELLS", 500)
    forbid_nextpnr_on_the_design(monkeypatch)
    (tmp_path / "narrow.toml").write_text(toml_of(CONFIGS["narrow"][0]))
    args = ["synth", "--config", str(tmp_path / "narrow.toml"), "--block", "spans",
            "--mapper", "abc", "--out", str(tmp_path / "o"), "-q"]
    assert main(args) == 2
    err, m = one_line_refusal(
        capsys, r"the span unit maps to (\d+) LUT4 and (\d+) CCU2C, at least (\d+) logic "
                r"cells where the LFE5U-85F has 500 \((\d+) %\), so it cannot be placed; "
                r"nextpnr was not run \(yosys took \d+ (s|min) with ABC;")
    lut4, carry, need, percent = map(int, m.groups()[:4])
    assert need == lut4 + 2 * carry > 500 and percent == round(100 * need / 500)
    assert not (tmp_path / "o").exists()

    monkeypatch.setattr(synth, "run_flow", _no_flow)
    assert main(args) == 2
    assert capsys.readouterr().err.strip() == err


def test_every_resource_over_the_device_is_named():
    """With ``--no-fit-check`` the multipliers are counted only after yosys:
    a mapped design with more MULT18X18D than the device is refused before
    nextpnr like one over its logic, and the refusal names every resource
    that is over. The cells are yosys's for the wide pipeline
    (docs/synthesis.md#what-fits)."""
    wide = {"lut4": 91346, "carry": 15947, "ff": 68727, "mult18x18d": 313, "alu54b": 0,
            "bram": 37, "lutram": 0}
    refusal = synth._over_capacity("pipeline", synth.FlowResult(
        wide, 0.0, {}, {}, {"yosys": 786.6}, "abc", True))
    assert refusal.startswith(
        "the pipeline maps to 91346 LUT4 and 15947 CCU2C, at least 123240 logic cells where "
        "the LFE5U-85F has 83640 (147 %), and 313 MULT18X18D where the LFE5U-85F has 156, so "
        "it cannot be placed; nextpnr was not run (yosys took 13 min with ABC;")
    fits_but_multipliers = {**wide, "lut4": 40000, "carry": 10000}
    assert synth.over_device(fits_but_multipliers)
    assert synth._over_capacity("pipeline", synth.FlowResult(
        fits_but_multipliers, 0.0, {}, {}, {"yosys": 60}, "abc", True)).startswith(
        "the pipeline maps to 313 MULT18X18D where the LFE5U-85F has 156, so it cannot be placed")
    assert not synth.over_device({**fits_but_multipliers, "mult18x18d": 156})


#: lines of the tools' logs, as they print them (yosys; nextpnr-ecp5 with
#: router1 and router2), in the order they come, and the phase each gives
LOG_PHASES = [
    ("4. Executing ABC pass (technology mapping using ABC).", "in its ABC pass"),
    ("4.2. Extracting gate netlist of module `\\design' to `<abc-temp-dir>/input.blif'..",
     "in its ABC pass"),
    ("Info: Packing IOs..", "packing"),
    ("Info:     at initial placer iter 0, wirelen = 6275", "placing"),
    ("Info:     at iteration #1, type ALL: wirelen solved = 6275, spread = 6283, legal = 7181; "
     "time = 0.06s", "placing (analytical, iteration 1)"),
    ("Info: HeAP Placer Time: 0.42s", "placing (analytical, iteration 1)"),
    ("Info:   at iteration #5: temp = 0.000000, timing cost = 36, wirelen = 5163",
     "refining the placement (annealing, iteration 5)"),
    ("Info: Routing globals...", "routing"),
    ("Info: Routing 189 arcs.", "routing 189 arcs"),
    ("Info:    IterCnt |  w/ripup   wo/ripup |  w/r  wo/r |      arcs| batch(sec) total(sec)|",
     "routing 189 arcs"),
    ("Info:       1000 |       92        908 |   92   908 |     12345|       1.74       1.74|",
     "routing, 12345 arcs left"),
    ("Info: Running router2...", "routing"),
    ("Info:     iter=3 wires=2107 overused=18 overuse=19 archfail=NA",
     "routing, iteration 3, 18 wires overused"),
]


def test_the_heartbeat_says_what_the_tool_is_doing():
    """While yosys or nextpnr runs, the "still running" line adds what its log
    says it is doing: the latest line that tells, whatever follows it."""
    assert synth.tool_phase([]) is None
    assert synth.tool_phase(["", "Info: Logic utilisation before packing:"]) is None
    for n in range(1, len(LOG_PHASES) + 1):
        lines = [line for line, _ in LOG_PHASES[:n]]
        assert synth.tool_phase(lines) == LOG_PHASES[n - 1][1], lines[-1]


def test_a_running_tool_s_heartbeat_reads_its_log(tmp_path, monkeypatch):
    monkeypatch.setattr(synth, "HEARTBEAT_S", 0.2)
    script = ("import sys, time; print('Info: Routing 189 arcs.', flush=True); time.sleep(1)")
    said = []
    synth._run([sys.executable, "-c", script], tmp_path, tmp_path / "t.log", "nextpnr-ecp5",
               said.append)
    assert said and said[-1] == "nextpnr-ecp5 still running (0 min): routing 189 arcs"


def test_an_interrupted_flow_stops_its_tool(tmp_path, monkeypatch):
    """Interrupted while a tool runs (Ctrl-C, or SIGTERM as the command
    turns it), the flow kills the tool: a nextpnr left behind would run on
    for hours."""
    monkeypatch.setattr(synth, "HEARTBEAT_S", 0.1)
    started = []
    popen = synth.subprocess.Popen

    def keep(*args, **kwargs):
        started.append(popen(*args, **kwargs))
        return started[-1]

    def interrupt(line):
        raise KeyboardInterrupt

    monkeypatch.setattr(synth.subprocess, "Popen", keep)
    with pytest.raises(KeyboardInterrupt):
        synth._run([sys.executable, "-c", "import time; time.sleep(120)"], tmp_path,
                   tmp_path / "t.log", "nextpnr-ecp5", interrupt)
    assert started[0].poll() is not None


def test_a_tool_failure_is_one_line_naming_its_pass_and_error(tmp_path, monkeypatch):
    """A tool that stops with an error: the message names the last pass it
    entered and the error, and keeps the log."""
    monkeypatch.setenv("ARCSHADE_CACHE", str(tmp_path / "cache"))
    script = ("print('2.37. Executing OPT_MERGE pass (detect identical cells).'); "
              "print('2.38. Executing TECHMAP pass (map to technology primitives).'); "
              "print('wasm trap: call stack exhausted'); raise SystemExit(1)")
    with pytest.raises(synth.SynthError) as e:
        synth._run([sys.executable, "-c", script], tmp_path, tmp_path / "design.yosys.log",
                   "yosys")
    message = str(e.value)
    assert "\n" not in message
    assert message.startswith("yosys failed in its TECHMAP pass: call stack exhausted (log ")
    assert (tmp_path / "cache" / "synth" / "failed-design.yosys.log").exists()


def test_a_mapped_design_over_the_device_block_ram_is_refused_without_nextpnr(
        tmp_path, capsys, monkeypatch):
    """The classic Phong baseline's pixel units hold their ``1/sqrt`` table in
    a block RAM: with the device's block RAMs set to none, ``synth`` refuses
    after yosys, in one line naming the count, without running nextpnr on
    the design and without outputs."""
    monkeypatch.setenv("ARCSHADE_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(synth, "DEVICE_BLOCK_RAMS", 0)
    forbid_nextpnr_on_the_design(monkeypatch)
    cfg = PipelineConfig().replace(method={"interpolation": "phong", "mode": "per-scanline"})
    (tmp_path / "phong.toml").write_text(toml_of(cfg))
    args = ["synth", "--config", str(tmp_path / "phong.toml"), "--block", "pixels",
            "--mapper", "abc", "--out", str(tmp_path / "o"), "-q"]
    assert main(args) == 2
    _, m = one_line_refusal(
        capsys, r"the pixel units map to (\d+) DP16KD block RAMs where the LFE5U-85F has 0, "
                r"so it cannot be placed; nextpnr was not run \(yosys took \d+ (s|min) with ABC;")
    assert int(m.group(1)) >= 1
    assert not (tmp_path / "o").exists()


def test_a_netlist_with_a_net_driven_twice_is_mapped_again_with_abc(tmp_path, monkeypatch):
    """Where nextpnr finds a net that two cells drive in ABC9's netlist (the
    design has none: a defect of the mapper, seen with Yosys 0.71 on the
    wide span unit), the flow maps the design again with classic ABC and
    the record says so; any other nextpnr failure is the run's."""
    calls = []

    def yosys(verilog, top, work, abc9, say=None, tools="auto"):
        calls.append(("yosys", abc9))
        (work / f"{top}.json").write_text("{}")

    def nextpnr(top, speed, work, say, router, tools, threads):
        calls.append(("nextpnr",))
        if calls.count(("nextpnr",)) == 1:
            raise synth.SynthError("nextpnr-ecp5 failed: Net 'dut.d[3]' is multiply driven by "
                                   "cell ports dut.d_FF_1.Q and dut.d_FF_2.Q")

    monkeypatch.setattr(synth, "_yosys", yosys)
    monkeypatch.setattr(synth, "_nextpnr", nextpnr)
    monkeypatch.setattr(synth, "_refused", lambda *a: False)
    said = []
    synth.run_flow(tmp_path / "d.v", "design", 6, tmp_path, said.append)
    assert calls == [("yosys", True), ("nextpnr",), ("yosys", False), ("nextpnr",)]
    assert json.loads((tmp_path / "design.flow.json").read_text())["mapper"] == "abc"
    assert any(synth.MULTIPLY_DRIVEN in line for line in said)

    def broken(*a, **k):
        raise synth.SynthError("nextpnr-ecp5 failed: no placement found")

    monkeypatch.setattr(synth, "_nextpnr", broken)
    with pytest.raises(synth.SynthError, match="no placement"):
        synth.run_flow(tmp_path / "d.v", "design", 6, tmp_path, said.append)
