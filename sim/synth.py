"""Synthesis and timing on a Lattice ECP5 (LFE5U-85F, CABGA381): yosys
``synth_ecp5``, then nextpnr-ecp5, both read through their JSON reports.

Each run also synthesises, places and routes :class:`MultiplierProbe` (a bare
18 x 18 multiply, registered in and out) with the same flow, device and speed
grade: its fmax, ``dsp_limit_mhz``, is what the device's multiplier allows,
and ``fmax_mhz / dsp_limit_mhz`` says how close the design comes to it.
Results are cached by configuration, screen, block, speed grade and flow.
"""

from __future__ import annotations

import functools
import json
import re
import shutil
import subprocess
import sys
import sysconfig
import time
from dataclasses import dataclass
from pathlib import Path

from arcshade.model.config import PipelineConfig
from arcshade.model.errors import InputError

from .build_cache import cache_root, cached_dir, config_key

__all__ = ["BLOCKS", "DEVICE", "ROUTERS", "SynthError", "DoesNotFit", "synthesise",
           "block_component", "multiplier_demand", "word_cells"]

DEVICE = {"family": "ECP5", "part": "LFE5U-85F", "package": "CABGA381", "nextpnr": "--85k"}
#: the device's 18 x 18 multipliers (nextpnr's utilisation report: 156 MULT18X18D)
DEVICE_MULTIPLIERS = 156
#: the blocks of the pipeline, whose multipliers are all of its own
PIPELINE_BLOCKS = ("setup", "rows", "pixels")
#: the device's logic cells (nextpnr's utilisation report: 83 640 TRELLIS_COMB): a
#: LUT4 takes one, a CCU2C (two bits of a carry chain) two
DEVICE_LOGIC_CELLS = 83640
#: the device's block RAMs (nextpnr's utilisation report: 208 DP16KD)
DEVICE_BLOCK_RAMS = 208
#: yosys's LUT mappers: synth_ecp5's ABC9 (the default), or classic ABC
MAPPERS = ("abc9", "abc")
#: nextpnr's routers: router1 (its default), or router2
ROUTERS = ("router1", "router2")
#: the pipeline, or one of its blocks on its own
BLOCKS = ("pipeline", "setup", "rows", "spans", "pixels", "shading", "edge-setup")
#: the blocks, as messages name them
BLOCK_NAMES = {"pipeline": "pipeline", "setup": "triangle setup", "rows": "row unit",
               "spans": "span unit", "pixels": "pixel units", "shading": "shading unit",
               "edge-setup": "scheduled edge setup"}
SPEEDS = (6, 7, 8)
#: the clock constraint handed to nextpnr: above any reachable fmax, so that
#: it optimises for speed and reports what it achieved
TARGET_MHZ = 250
#: cell types counted in the report
CELLS = {"lut4": ("LUT4",), "carry": ("CCU2C",), "ff": ("TRELLIS_FF",),
         "mult18x18d": ("MULT18X18D",), "alu54b": ("ALU54B",), "bram": ("DP16KD",),
         "lutram": ("TRELLIS_DPR16X4",)}
#: bump when the flow changes, to invalidate cached results (and when the
#: device's limits or :func:`logic_cells` change: cached refusals rest on them)
FLOW_VERSION = 4


class SynthError(RuntimeError):
    """A synthesis or place-and-route step failed."""


class DoesNotFit(InputError):
    """The design needs more of a resource than the device has: refused
    before the flow (multipliers) or before nextpnr (logic, multipliers or
    block RAM), which would run for hours and then fail to place."""


#: where the flow's tools come from: ``auto`` takes each from the PATH when
#: it is there (a native build, multi-threaded) and else from the yowasp
#: package of the running Python environment; ``native`` and ``yowasp``
#: insist on one
TOOL_SOURCES = ("auto", "native", "yowasp")
#: the flow's tools, and the option each prints its version with
TOOLS = {"yosys": "-V", "nextpnr-ecp5": "--version"}
#: nextpnr's placement seed, recorded with every result
NEXTPNR_SEED = 1


@dataclass(frozen=True)
class Tool:
    """An EDA tool as the flow runs it.

    name : ``yosys`` or ``nextpnr-ecp5``; argv : the command that starts it;
    source : ``native`` (found on the PATH) or ``yowasp`` (the WebAssembly
    build of this Python environment, one thread); version : the first line
    it prints of its version
    """

    name: str
    argv: tuple[str, ...]
    source: str
    version: str

    def record(self) -> dict:
        return {"command": " ".join(self.argv), "source": self.source, "version": self.version}


def _yowasp_exe(name: str) -> str | None:
    """The yowasp script of the running interpreter's environment (found
    whether or not a virtual environment is activated), else the PATH's."""
    scripts = Path(sysconfig.get_path("scripts"))
    for exe in (scripts / f"yowasp-{name}", Path(sys.executable).parent / f"yowasp-{name}"):
        if exe.is_file():
            return str(exe)
    return shutil.which(f"yowasp-{name}")


@functools.cache
def find_tool(name: str, source: str = "auto") -> Tool:
    """The tool ``name`` (a key of :data:`TOOLS`) from ``source`` (one of
    :data:`TOOL_SOURCES`), with its version; :class:`SynthError` naming how
    to install it when it is not there."""
    if source not in TOOL_SOURCES:
        raise InputError(f"--tools: {source!r} is not one of {', '.join(TOOL_SOURCES)}")
    native = shutil.which(name) if source in ("auto", "native") else None
    if native is not None:
        argv, found = (native,), "native"
    elif source == "native":
        raise SynthError(f"{name} is not on the PATH (--tools native); --tools auto or "
                         "yowasp runs the yowasp build of this Python environment")
    else:
        exe = _yowasp_exe(name)
        if exe is None:
            raise SynthError(f"neither {name} nor yowasp-{name} is installed "
                             f"(pip install 'arcshade[synth]')")
        argv, found = (exe,), "yowasp"
    try:
        r = subprocess.run([*argv, TOOLS[name]], capture_output=True, text=True, timeout=600)
    except (OSError, subprocess.TimeoutExpired) as e:
        raise SynthError(f"{argv[0]} does not start: {e}") from None
    lines = (r.stdout + r.stderr).strip().splitlines()
    if r.returncode != 0 or not lines:
        raise SynthError(f"{argv[0]} {TOOLS[name]} failed (exit status {r.returncode})")
    return Tool(name, argv, found, lines[0].strip())


def _tool(name: str, source: str = "auto", threads: int = 1) -> list[str]:
    """The command line that starts ``name``; a native nextpnr with
    ``threads`` threads for its multi-threaded passes (placement)."""
    t = find_tool(name, source)
    extra = ["--threads", str(threads)] if t.source == "native" and name == "nextpnr-ecp5" \
        and threads > 1 else []
    return [*t.argv, *extra]


def block_component(cfg: PipelineConfig, width: int, height: int, block: str):
    """The Amaranth component for ``block`` (one of :data:`BLOCKS`)."""
    if block == "pipeline":
        from arcshade.hdl.pipeline import Pipeline

        return Pipeline(cfg, width, height)
    if block == "setup":
        from arcshade.hdl.pipeline import TriangleSetup

        return TriangleSetup(cfg, width, height)
    if block == "rows":
        from arcshade.hdl.row_unit import RowUnit

        return RowUnit(cfg, width, height)
    if block == "spans":
        from arcshade.hdl.span_recurrence import SpanRecurrence

        return SpanRecurrence(cfg)
    if block == "pixels":  # the span unit and what follows it: normalisation, shading
        from arcshade.hdl.pipeline import PixelUnits

        return PixelUnits(cfg)
    if block == "shading":
        from arcshade.hdl.shading_unit import ShadingUnit

        if not cfg.effects.shade:
            raise InputError("--block shading: the configuration's effects do not shade")
        return ShadingUnit(cfg)
    if block == "edge-setup":  # one edge's arc setup on shared units (model/schedule.py)
        from arcshade.hdl.scheduled_unit import ScheduledUnit
        from arcshade.model.schedule import FEWEST, schedule
        from arcshade.model.setup_graph import edge_graph

        if cfg.method.linear:
            raise InputError("--block edge-setup: the baselines' edges have no arc setup")
        # the three edges of a triangle every setup_interval cycles, on one
        # engine with as few units as that interval needs
        coord = cfg.formats.coord
        graph = edge_graph(cfg, cfg.formats.subpixel_bits, coord.max_int - coord.min_int)
        ii = max(1, cfg.timing.setup_interval // 3)
        sched = schedule(graph, FEWEST, interval=ii)
        return ScheduledUnit(sched, queue=-(-(sched.length + 1) // ii) + 1)
    raise InputError(f"--block: {block!r} is not one of {', '.join(BLOCKS)}")


@dataclass
class FlowResult:
    cells: dict
    fmax_mhz: float
    critical_path: dict
    utilisation: dict
    seconds: dict
    mapper: str  # "abc9", or "abc" where asked for or where ABC9 failed
    #: the mapped design needs more logic cells, multipliers or block RAMs
    #: than the device has (:func:`over_device`): nextpnr was not run, and
    #: fmax, path and utilisation are empty
    over_capacity: bool = False


#: seconds between "still running" lines while a tool works
HEARTBEAT_S = 60


#: what a tool's log says it is doing, by its latest line that says it:
#: ``(pattern, phrase)``, the phrase formatted with the pattern's groups
_PHASES = (
    (re.compile(r"^\d+(?:\.\d+)*\. Executing (\S+) pass"), "in its {} pass"),  # yosys
    # nextpnr: router2's iterations, router1's progress lines, the placers
    (re.compile(r"iter=(\d+) wires=\d+ overused=(\d+)"),
     "routing, iteration {}, {} wires overused"),
    (re.compile(r"^Info:\s+\d+ \|\s+\d+\s+\d+ \|\s+\d+\s+\d+ \|\s+(\d+)\|"),
     "routing, {} arcs left"),
    (re.compile(r"^Info: Routing (\d+) arcs"), "routing {} arcs"),
    (re.compile(r"^Info: (?:Routing globals|Routing\.\.|Running router2)"), "routing"),
    (re.compile(r"^Info:\s+at iteration #(\d+): temp ="),
     "refining the placement (annealing, iteration {})"),
    (re.compile(r"^Info:\s+at iteration #(\d+), type"), "placing (analytical, iteration {})"),
    (re.compile(r"^Info:\s+at initial placer iter"), "placing"),
    (re.compile(r"^Info: Packing"), "packing"),
)


def tool_phase(lines) -> str | None:
    """What a tool is doing, from the lines of its log so far (the last
    that :data:`_PHASES` reads), or None."""
    for line in reversed(lines):
        for pattern, phrase in _PHASES:
            if m := pattern.search(line):
                return phrase.format(*m.groups())
    return None


def _log_tail(log: Path, size: int = 1 << 16) -> list[str]:
    with open(log, "rb") as f:
        f.seek(max(0, f.seek(0, 2) - size))
        return f.read().decode(errors="replace").splitlines()


def _exited(proc: subprocess.Popen, timeout: float) -> bool:
    """Wait up to ``timeout`` seconds for ``proc``; whether it has ended."""
    try:
        proc.wait(timeout=timeout)
        return True
    except subprocess.TimeoutExpired:
        return False


def _run(cmd, cwd: Path, log: Path, what: str, say=None):
    """Run a tool into ``log``; say every :data:`HEARTBEAT_S` seconds that it
    is still running, and what its log says it is doing (a whole pipeline
    keeps yosys busy for minutes and nextpnr for hours)."""
    t0 = time.perf_counter()
    with open(log, "w") as f:
        proc = subprocess.Popen(cmd, cwd=cwd, stdout=f, stderr=subprocess.STDOUT)
        try:
            while not _exited(proc, HEARTBEAT_S):
                if say is not None:
                    phase = tool_phase(_log_tail(log))
                    say(f"{what} still running ({(time.perf_counter() - t0) / 60:.0f} min)"
                        + (f": {phase}" if phase else ""))
        except BaseException:
            # interrupted: a nextpnr left behind would run on for hours
            proc.kill()
            proc.wait()
            raise
    if proc.returncode != 0:
        lines = log.read_text(errors="replace").splitlines()
        kept = cache_root() / "synth" / f"failed-{log.name}"
        kept.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(log, kept)  # the work folder goes when the build fails
        raise SynthError(_failure(what, lines, kept))


#: a yosys log's "N.M. Executing NAME pass" lines, and a tool's error lines
_PASS = re.compile(r"Executing (\S+) pass")
_ERROR = re.compile(r"(?:ERROR:|wasm trap:)(.*)")


def _failure(what: str, lines: list[str], kept: Path) -> str:
    """A tool's failure in one line where its log says what and where (the
    last pass it entered, its last error), else with the log's last lines."""
    passes = [m.group(1) for m in map(_PASS.search, lines) if m]
    errors = [m.group(1).strip() for m in map(_ERROR.search, lines) if m]
    if errors:
        where = f" in its {passes[-1]} pass" if passes else ""
        return f"{what} failed{where}: {errors[-1]} (log {kept})"
    return f"{what} failed (log {kept}):\n" + "\n".join(lines[-15:])


def _cells(stat: dict) -> dict:
    by_type = (stat.get("design") or {}).get("num_cells_by_type")
    if by_type is None:  # no design summary: sum the modules
        by_type = {}
        for mod in stat.get("modules", {}).values():
            for k, v in mod.get("num_cells_by_type", {}).items():
                by_type[k] = by_type.get(k, 0) + v
    return {key: int(sum(by_type.get(t, 0) for t in types)) for key, types in CELLS.items()}


def _readable(cell: str) -> str:
    """A yosys-mapped cell name cut back to the signal it came from."""
    for cut in ("_TRELLIS", "_LUT4", "_CCU2C", "_PFUMX", "_L6MUX", "$"):
        if cut in cell:
            cell = cell[: cell.index(cut)]
    return cell


#: the kinds of cell a path's logic steps pass, by the mapped cell's name
PATH_KINDS = (("multiplier", "MULT18X18D"), ("carry", "CCU2C"), ("lut", ""))


def _critical_path(report: dict) -> dict:
    """The worst path of nextpnr's report: its ends, delays and depth, the
    delay by kind of cell (multipliers, carry chains, LUTs), and the
    operations it passes (the logic's signal names, which
    :func:`arcshade.hdl.fixed.node` gives the forming function's name)."""
    paths = report.get("critical_paths") or []
    if not paths:
        return {}
    steps = paths[0].get("path", [])
    if not steps:
        return {}
    kinds, by_cell = {}, {name: {"steps": 0, "ns": 0.0} for name, _ in PATH_KINDS}
    through = []
    for s in steps:
        kinds[s.get("type")] = kinds.get(s.get("type"), 0.0) + s.get("delay", 0.0)
        if s.get("type") != "logic":
            continue
        cell = s.get("to", {}).get("cell", "?")
        kind = next(name for name, key in PATH_KINDS if key in cell)
        by_cell[kind]["steps"] += 1
        by_cell[kind]["ns"] += s.get("delay", 0.0)
        name = _readable(cell).rsplit(".", 1)[-1]
        if name and (not through or through[-1] != name):
            through.append(name)
    end = _readable(steps[-1]["to"]["cell"])
    if not end.rsplit(".", 1)[-1]:  # a register yosys named itself: the net it captures
        end = next((s["net"] for s in reversed(steps) if s.get("net")), end)
    return {
        "from": _readable(steps[0]["from"]["cell"]),
        "to": end,
        "delay_ns": round(sum(kinds.values()), 3),
        "logic_ns": round(kinds.get("logic", 0.0), 3),
        "routing_ns": round(kinds.get("routing", 0.0), 3),
        "logic_levels": sum(1 for s in steps if s.get("type") == "logic"),
        "by_cell": {k: {"steps": v["steps"], "ns": round(v["ns"], 3)} for k, v in by_cell.items()},
        "through": through[:60],
    }


def _yosys(verilog: Path, top: str, work: Path, abc9: bool, say=None, tools: str = "auto") -> None:
    if abc9:
        synth = f"synth_ecp5 -top {top} -json {top}.json"
    else:  # synth_ecp5's own script, with classic ABC in place of its ABC9 LUT mapping
        synth = (f"synth_ecp5 -top {top} -run :map_luts; "
                 "techmap -map +/lattice/latches_map.v; abc -lut 4; clean; "
                 f"synth_ecp5 -top {top} -json {top}.json -run map_cells:")
    script = f"read_verilog {verilog.name}; {synth}; tee -q -o {top}.stat.json stat -json"
    _run(_tool("yosys", tools) + ["-p", script], work, work / f"{top}.yosys.log", "yosys", say)


def logic_cells(cells: dict) -> int:
    """The logic cells (TRELLIS_COMB) that mapped ``cells`` (as ``CELLS``
    counts them) need at least: one per LUT4, two per CCU2C. nextpnr's
    packing adds some (123 946 where this gives 117 376, on a narrow
    pipeline mapped with classic ABC), so it is a lower bound."""
    return cells["lut4"] + 2 * cells["carry"]


def over_device(cells: dict) -> bool:
    """The mapped ``cells`` need more logic cells (:func:`logic_cells`),
    18 x 18 multipliers or block RAMs than the device has."""
    return bool(_over(cells))


def _over(cells: dict) -> list[str]:
    # what the mapped cells need beyond the device, each as a phrase
    part = DEVICE["part"]
    need = logic_cells(cells)
    over = []
    if need > DEVICE_LOGIC_CELLS:
        over.append(f"{cells['lut4']} LUT4 and {cells['carry']} CCU2C, at least {need} logic "
                    f"cells where the {part} has {DEVICE_LOGIC_CELLS} "
                    f"({100 * need / DEVICE_LOGIC_CELLS:.0f} %)")
    # (--no-fit-check skips the count before the flow; yosys's share pass
    # may merge some, and what is left over cannot be placed)
    if cells["mult18x18d"] > DEVICE_MULTIPLIERS:
        over.append(f"{cells['mult18x18d']} MULT18X18D where the {part} has "
                    f"{DEVICE_MULTIPLIERS}")
    if cells["bram"] > DEVICE_BLOCK_RAMS:
        over.append(f"{cells['bram']} DP16KD block RAMs where the {part} has "
                    f"{DEVICE_BLOCK_RAMS}")
    return over


def run_flow(verilog: Path, top: str, speed: int, work: Path, say, mapper: str = "abc9",
             router: str = "router1", tools: str = "auto", threads: int = 1) -> None:
    """yosys and nextpnr on one Verilog file, in ``work``: leaves
    ``TOP.stat.json``, ``TOP.report.json`` and ``TOP.flow.json`` there.
    When the mapped design needs more logic cells, multipliers or block
    RAMs than the device has (:func:`over_device`), nextpnr, which would search for a
    placement for hours and fail, is not run: the flow record says
    ``over_capacity``."""
    seconds = {}
    t = time.perf_counter()
    say(f"yosys synth_ecp5 {top}" + (" (classic ABC)" if mapper == "abc" else ""))
    if mapper == "abc9":
        try:
            _yosys(verilog, top, work, abc9=True, say=say, tools=tools)
        except SynthError:
            # ABC9 fails on some large netlists without a message; the classic
            # ABC mapping is the flow's fallback, and the record says so
            say(f"yosys synth_ecp5 {top}: ABC9 failed, mapping with ABC")
            mapper = "abc"
    if mapper == "abc":
        _yosys(verilog, top, work, abc9=False, say=say, tools=tools)
    seconds["yosys"] = round(time.perf_counter() - t, 1)
    if _refused(work, top, seconds, mapper):
        return
    t = time.perf_counter()
    try:
        _nextpnr(top, speed, work, say, router, tools, threads)
    except SynthError as e:
        if mapper != "abc9" or MULTIPLY_DRIVEN not in str(e):
            raise
        # Yosys 0.71's ABC9 can leave two flip-flops driving one net (seen on
        # the wide span unit); the design has no such net, so map it again
        # with classic ABC, and the record says so
        say(f"nextpnr-ecp5 {top}: the ABC9 netlist has a net {MULTIPLY_DRIVEN}; "
            "mapping with ABC")
        mapper = "abc"
        t = time.perf_counter()
        _yosys(verilog, top, work, abc9=False, say=say, tools=tools)
        seconds["yosys"] = round(seconds["yosys"] + time.perf_counter() - t, 1)
        if _refused(work, top, seconds, mapper):
            return
        t = time.perf_counter()
        _nextpnr(top, speed, work, say, router, tools, threads)
    seconds["nextpnr"] = round(time.perf_counter() - t, 1)
    (work / f"{top}.flow.json").write_text(json.dumps({"seconds": seconds, "mapper": mapper}))
    (work / f"{top}.json").unlink()  # the netlist: large, and not needed again


#: nextpnr's words for a net with two drivers
MULTIPLY_DRIVEN = "is multiply driven"


def _refused(work: Path, top: str, seconds: dict, mapper: str) -> bool:
    """Where the mapped design needs more than the device has, record the
    refusal (``over_capacity``) in place of nextpnr's run."""
    cells = _cells(json.loads((work / f"{top}.stat.json").read_text()))
    if not over_device(cells):
        return False
    (work / f"{top}.flow.json").write_text(json.dumps(
        {"seconds": seconds, "mapper": mapper, "over_capacity": True}))
    (work / f"{top}.json").unlink()
    return True


def _nextpnr(top: str, speed: int, work: Path, say, router: str, tools: str,
             threads: int) -> None:
    say(f"nextpnr-ecp5 {top} (speed grade {speed}, {router})")
    _run(_tool("nextpnr-ecp5", tools, threads) + [
        DEVICE["nextpnr"], "--package", DEVICE["package"], "--speed", str(speed),
        "--json", f"{top}.json", "--freq", str(TARGET_MHZ), "--timing-allow-fail",
        "--seed", str(NEXTPNR_SEED), "--router", router, "--report", f"{top}.report.json",
    ], work, work / f"{top}.nextpnr.log", "nextpnr-ecp5", say)


def read_flow(work: Path, top: str) -> FlowResult:
    """The figures of a :func:`run_flow` in ``work``, from its JSON reports."""
    stat = json.loads((work / f"{top}.stat.json").read_text())
    cells = _cells(stat)
    flow = json.loads((work / f"{top}.flow.json").read_text())
    if flow.get("over_capacity"):
        if not over_device(cells):  # FLOW_VERSION was not bumped
            raise SynthError(f"{work} holds a refusal the device's limits no longer give: "
                             "remove it")
        return FlowResult(cells, 0.0, {}, {}, flow["seconds"], flow["mapper"], True)
    report = json.loads((work / f"{top}.report.json").read_text())
    fmax = report.get("fmax") or {}
    if not fmax:
        raise SynthError(f"nextpnr reported no clock for {top}")
    achieved = min(v["achieved"] for v in fmax.values())
    util = {k: {"used": v.get("used"), "available": v.get("available")}
            for k, v in (report.get("utilization") or {}).items() if v.get("used")}
    return FlowResult(cells, float(achieved), _critical_path(report), util,
                      flow["seconds"], flow["mapper"])


def _verilog_of(component, name: str) -> str:
    from amaranth.back import verilog
    from arcshade.hdl.serial_harness import SerialHarness

    return verilog.convert(SerialHarness(component), name=name, emit_src=False)


def synthesise(cfg: PipelineConfig, width: int, height: int, *, block: str = "pipeline",
               speed: int = 6, fit_check: bool = True, mapper: str = "abc9",
               router: str = "router1", tools: str = "auto", threads: int = 1,
               progress=None) -> dict:
    """Area and fmax of ``block`` in ``cfg`` (cached); the ``synth.json`` record.

    With ``fit_check``, first :func:`multiplier_demand`: a block whose count
    exceeds the device's MULT18X18D raises :class:`DoesNotFit` before the flow.
    A block whose mapped logic, multipliers or block RAMs exceed the
    device's (:func:`over_device`) raises it after yosys, without nextpnr,
    ``fit_check`` or not: the logic count is a lower bound. ``mapper`` is
    yosys's LUT mapper (:data:`MAPPERS`), ``router`` nextpnr's router
    (:data:`ROUTERS`), ``tools`` where the tools come from
    (:data:`TOOL_SOURCES`), ``threads`` a native nextpnr's threads. Results
    are cached by the tools' versions as well: the same design moves with
    them. The record names the tools, their versions and nextpnr's seed."""
    if speed not in SPEEDS:
        raise InputError(f"--speed: {speed} is not one of {', '.join(map(str, SPEEDS))}")
    if block not in BLOCKS:
        raise InputError(f"--block: {block!r} is not one of {', '.join(BLOCKS)}")
    if mapper not in MAPPERS:
        raise InputError(f"--mapper: {mapper!r} is not one of {', '.join(MAPPERS)}")
    if router not in ROUTERS:
        raise InputError(f"--router: {router!r} is not one of {', '.join(ROUTERS)}")
    if threads < 1:
        raise InputError(f"--threads: {threads} must be at least 1")
    found = {name: find_tool(name, tools) for name in TOOLS}
    versions = {name: t.version for name, t in found.items()}

    def say(text):
        if progress is not None:
            progress(text)

    def probe_dir(d: Path):
        from amaranth.back import verilog
        from arcshade.hdl.multiplier_probe import MultiplierProbe

        (d / "probe.v").write_text(verilog.convert(MultiplierProbe(18), name="probe",
                                                   emit_src=False))
        run_flow(d / "probe.v", "probe", speed, d, say, mapper, router, tools, threads)

    def design_dir(d: Path):
        say(f"generating Verilog for the {block} block")
        component = block_component(cfg, width, height, block)
        (d / "design.v").write_text(_verilog_of(component, "design"))
        run_flow(d / "design.v", "design", speed, d, say, mapper, router, tools, threads)

    demand = multiplier_demand(cfg, width, height, block, say)
    if fit_check and demand > DEVICE_MULTIPLIERS:
        raise DoesNotFit(_does_not_fit(cfg, width, height, block, demand, say))
    # the probe goes through the same mapper and router; the defaults keep
    # the keys they had before there was a choice
    chosen = {**({} if mapper == "abc9" else {"mapper": mapper}),
              **({} if router == "router1" else {"router": router})}
    probe = read_flow(cached_dir("synth", config_key(
        None, None, None, probe="mult18", speed=speed, flow=FLOW_VERSION, tools=versions,
        **chosen),
        probe_dir), "probe")
    if probe.over_capacity:
        raise SynthError("the multiplier probe exceeds the device's logic")
    design = read_flow(cached_dir("synth", config_key(
        cfg, width, height, block=block, speed=speed, flow=FLOW_VERSION, tools=versions,
        **chosen),
        design_dir), "design")
    if design.over_capacity:
        raise DoesNotFit(_over_capacity(block, design))
    probe, design = probe.__dict__, design.__dict__
    fmax, limit = design["fmax_mhz"], probe["fmax_mhz"]
    return {
        "device": {**{k: v for k, v in DEVICE.items() if k != "nextpnr"}, "speed": speed},
        "block": block,
        "screen": {"width": width, "height": height},
        **design["cells"],
        "mult18x18d_demand": demand,
        "fmax_mhz": round(fmax, 2),
        "mpixel_per_s": round(fmax, 2) if block in ("pipeline", "spans", "pixels") else None,
        "dsp_limit_mhz": round(limit, 2),
        "fmax_over_dsp_limit": round(fmax / limit, 3),
        "critical_path": design["critical_path"],
        "utilisation": design["utilisation"],
        "mapper": design["mapper"],
        "router": router,
        "tools": {name: t.record() for name, t in found.items()},
        "nextpnr_seed": NEXTPNR_SEED,
        "threads": threads if found["nextpnr-ecp5"].source == "native" else 1,
        "tool_seconds": {"design": design["seconds"], "probe": probe["seconds"]},
        "config": cfg.to_dict(),
    }


def _over_capacity(block: str, design: FlowResult) -> str:
    over = _over(design.cells)
    what = ", ".join(over[:-1]) + ", and " + over[-1] if len(over) > 1 else over[0]
    return (f"the {_maps(block)} to {what}, so it cannot be placed; nextpnr was "
            f"not run (yosys took {_duration(design.seconds['yosys'])} with "
            f"{design.mapper.upper()}; docs/synthesis.md#what-fits)")


def _maps(block: str) -> str:
    name = BLOCK_NAMES[block]
    return f"{name} {'map' if name.endswith('units') else 'maps'}"


def _duration(seconds: float) -> str:
    return f"{seconds:.0f} s" if seconds < 120 else f"{seconds / 60:.0f} min"


def summary_lines(rec: dict) -> list[str]:
    cp = rec.get("critical_path") or {}
    lines = [
        f"{rec['block']} on {rec['device']['part']} speed {rec['device']['speed']}: "
        f"{rec['lut4']} LUT4, {rec['carry']} CCU2C, {rec['ff']} FF, "
        f"{rec['mult18x18d']} MULT18X18D, {rec['bram']} DP16KD",
        f"fmax {rec['fmax_mhz']:.1f} MHz; multiplier limit {rec['dsp_limit_mhz']:.1f} MHz; "
        f"ratio {rec['fmax_over_dsp_limit']:.3f}",
    ]
    if cp:
        lines.append(f"critical path {cp['delay_ns']} ns ({cp['logic_levels']} logic levels, "
                     f"{cp['logic_ns']} ns logic, {cp['routing_ns']} ns routing): "
                     f"{cp['from']} -> {cp['to']}")
        if cp.get("through"):
            lines.append("  through " + " -> ".join(cp["through"]))
    tools = rec.get("tools") or {}
    if tools:
        lines.append("tools: " + "; ".join(f"{t['version']} ({t['source']})"
                                            for t in tools.values())
                     + f"; nextpnr seed {rec['nextpnr_seed']}")
    return lines



def _does_not_fit(cfg, width, height, block, demand, say) -> str:
    """The refusal's one line."""
    where = ""
    if block == "pipeline":  # say which blocks take them: the queues have no multiplies
        parts = {b: multiplier_demand(cfg, width, height, b, say) for b in PIPELINE_BLOCKS}
        where = " (" + ", ".join(f"{BLOCK_NAMES[b]} {n}" for b, n in parts.items()) + ")"
    return (f"the {_maps(block)} to {demand} MULT18X18D before yosys's "
            f"resource sharing{where}; the {DEVICE['part']} has {DEVICE_MULTIPLIERS}, so it "
            f"cannot be placed unless yosys's share pass merges {demand - DEVICE_MULTIPLIERS} "
            "of them "
            "(--no-fit-check maps it anyway; docs/synthesis.md#what-fits)")


#: the word-level pass of :func:`word_cells`: no technology mapping, so it
#: finishes on the whole pipeline (about a minute), where the flow takes hours.
#: ``opt_clean`` before ``opt``: ``opt_dff`` turns a register of a constant
#: (a pipeline stage of a product that a configuration ties to zero) into
#: that constant, and leaves the wires that alias it with init values that
#: conflict, which the next ``opt_clean`` refuses ("Conflicting init
#: values", yosys issue 6195), unless the aliases were merged first
WORD_LEVEL = "proc; flatten; opt_clean; opt -fast; wreduce; opt_clean"


def _block_stat(cfg: PipelineConfig, width: int, height: int, block: str, script: str,
                what: str, say=None) -> dict:
    """yosys's ``stat`` of ``block`` after the passes ``script`` (cached by
    configuration, screen, block and script): the design's summary."""
    from amaranth.back import verilog as back

    from .build_cache import cached_verilog
    from .verilog import TOP

    top = TOP if block == "pipeline" else f"arcshade_{block}"

    def build(d: Path):
        # yosys runs in d and sees only relative paths: the WebAssembly build
        # cannot open every absolute one (a cache under /tmp, for one)
        source = d / f"{top}.v"
        if block == "pipeline":
            shutil.copyfile(cached_verilog(cfg, width, height, progress=say), source)
        else:
            source.write_text(back.convert(block_component(cfg, width, height, block),
                                           name=top, emit_src=False), encoding="utf-8")
        if say is not None:
            say(f"yosys: {what} of the {block} (up to a minute)")
        run = (f"read_verilog {source.name}; hierarchy -top {top}; {script}; "
               "tee -q -o stat.json stat -json")
        _run(_tool("yosys") + ["-q", "-p", run], d, d / "yosys.log", "yosys", say)

    key = config_key(cfg, width, height, word_cells=script, flow=FLOW_VERSION, block=block)
    stat = json.loads((cached_dir("cells", key, build) / "stat.json").read_text())
    return stat.get("design") or next(iter(stat["modules"].values()))


def word_cells(cfg: PipelineConfig, width: int, height: int, block: str = "pipeline",
               say=None) -> dict:
    """yosys's word-level cell count of ``block`` (one of :data:`BLOCKS`;
    ``WORD_LEVEL``, then ``stat``): ``{"cells": N, "mul": N, "by_type": {...}}``,
    cached by configuration, screen and block. A measure of what a
    configuration elaborates (multipliers, adders, registers), not of LUTs
    on a device."""
    design = _block_stat(cfg, width, height, block, WORD_LEVEL, "word-level cell count", say)
    by_type = {k: int(v) for k, v in design.get("num_cells_by_type", {}).items()}
    return {"cells": int(design.get("num_cells", sum(by_type.values()))),
            "mul": by_type.get("$mul", 0),
            "by_type": by_type}


#: ``synth_ecp5``'s own split of ``$mul`` into 18 x 18 multipliers (mul2dsp
#: with the widths the ECP5 script passes); ``$__MUL18X18`` cells each
#: become one MULT18X18D, the slices narrower than 2 bits stay in LUTs
MULTIPLIER_MAP = ("techmap -map +/mul2dsp.v -D DSP_A_MAXWIDTH=18 -D DSP_B_MAXWIDTH=18 "
                  "-D DSP_A_MINWIDTH=2 -D DSP_B_MINWIDTH=2 -D DSP_NAME=$__MUL18X18")
#: the steps of ``synth_ecp5`` up to its multiplier mapping, without ``share``:
#: a SAT search for operators whose results are used only in exclusive mux
#: branches, which had not finished after five minutes on the triangle setup.
#: It can only merge multiplies, so the count is an upper bound (exact on the
#: span units, where the full flow finishes)
DEMAND_FLOW = ("proc; flatten; opt_expr; opt_clean; opt -nodffe -nosdff; wreduce; "
               f"peepopt; opt_clean; {MULTIPLIER_MAP}")


def multiplier_demand(cfg: PipelineConfig, width: int, height: int, block: str = "pipeline",
                      say=None) -> int:
    """The MULT18X18D that ``synth_ecp5`` maps ``block``'s multiplies to
    (cached by configuration, screen and block): seconds for a block, under a
    minute for the pipeline, where the whole flow takes hours. Counted
    before :func:`synthesise` runs the flow, to refuse a design the device
    cannot hold. Counted on the block alone: the pin harness the flow wraps
    it in (:class:`SerialHarness`) multiplies nothing. The pipeline's is the
    sum of its blocks' (the queues and wiring between them multiply
    nothing), each counted once."""
    if block == "pipeline":
        return sum(multiplier_demand(cfg, width, height, b, say) for b in PIPELINE_BLOCKS)
    design = _block_stat(cfg, width, height, block, DEMAND_FLOW, "multiplier count", say)
    return int(design.get("num_cells_by_type", {}).get("$__MUL18X18", 0))
