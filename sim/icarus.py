"""RTL runs in Icarus Verilog under cocotb: the generated Verilog, compiled
once per configuration and screen size (cached), and the testbench
:mod:`arcshade.sim.cocotb_bench` run on a stimulus file."""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np
from arcshade.hdl.records import pixel_layout
from arcshade.hdl.triangle_setup import triangle_layout
from arcshade.model.config import PipelineConfig

from .build_cache import cached_dir, cached_verilog, config_key
from .stream_files import Response, read_response, write_stimulus
from .verilog import TOP

__all__ = ["build", "run", "TIMESCALE"]

#: Amaranth's Verilog carries no timescale; the bench's clock is 10 ns
TIMESCALE = ("1ns", "1ps")
#: the language the design is read as. Amaranth's Verilog is Verilog-2005, and
#: its combinational blocks are made to run at time zero by a register with an
#: initial value in their sensitivity list, which under SystemVerilog's rules
#: (the runner's default) raises no event: such a block would stay X until its
#: inputs first change, and a pipeline register would carry the X on
GENERATION = "-g2005"


def build(cfg: PipelineConfig, width: int, height: int, progress=None) -> Path:
    """The cocotb build folder (``sim.vvp``) for this configuration (cached)."""
    if shutil.which("iverilog") is None:
        raise FileNotFoundError("iverilog is not installed (apt-get install iverilog)")
    from cocotb_tools.runner import get_runner

    def make(d: Path):
        verilog = cached_verilog(cfg, width, height, progress)
        if progress is not None:
            progress("compiling the design with Icarus Verilog")
        get_runner("icarus").build(sources=[verilog], hdl_toplevel=TOP, build_dir=d,
                                   timescale=TIMESCALE, build_args=[GENERATION],
                                   log_file=d / "build.log")

    return cached_dir("icarus", config_key(cfg, width, height, generation=GENERATION), make)


def run(cfg: PipelineConfig, width: int, height: int, records: list[dict], *,
        expect: int, max_cycles: int, ready: float = 1.0, seed: int = 0,
        expected: np.ndarray | None = None, expected_cycles: np.ndarray | None = None,
        progress=None, keep: Path | None = None) -> Response:
    """Simulate the pipeline on triangle ``records`` until ``expect`` pixels
    (or ``max_cycles``); the pixel records and their cycles.

    expected, expected_cycles : when given, the bench itself compares the
        pixels (P, 6) and their cycles, and :class:`AssertionError` reports a
        failed comparison (with the response still read back)
    keep : write the bench's log and results here (default: a temporary folder)
    """
    from cocotb_tools.runner import get_results, get_runner

    build_dir = build(cfg, width, height, progress)
    with tempfile.TemporaryDirectory(prefix="arcshade-icarus-") as tmp:
        work = Path(keep) if keep is not None else Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        stim, resp = work / "stimulus.bin", work / "response.bin"
        write_stimulus(stim, triangle_layout(cfg), records)
        env = {"ARCSHADE_STIMULUS": str(stim), "ARCSHADE_RESPONSE": str(resp),
               "ARCSHADE_READY": repr(float(ready)), "ARCSHADE_SEED": str(seed),
               "ARCSHADE_EXPECT": str(expect), "ARCSHADE_MAX_CYCLES": str(max_cycles)}
        if expected is not None:
            arrays = {"pixels": expected, "config": json.dumps(cfg.to_dict())}
            if expected_cycles is not None:
                arrays["cycles"] = expected_cycles
            np.savez(work / "expected.npz", **arrays)
            env["ARCSHADE_EXPECTED"] = str(work / "expected.npz")
        try:
            results = get_runner("icarus").test(
                test_module="arcshade.sim.cocotb_bench", hdl_toplevel=TOP,
                hdl_toplevel_lang="verilog", build_dir=build_dir,
                test_dir=work, extra_env={**os.environ, **env}, timescale=TIMESCALE,
                log_file=work / "sim.log")
            failed = get_results(results)[1]
        except SystemExit:  # the runner exits when a cocotb test failed
            failed = 1
        if not resp.exists():
            raise RuntimeError(f"the cocotb bench wrote no response; see {work / 'sim.log'}")
        response = read_response(resp, pixel_layout(cfg).size)
        if failed:
            log = (work / "sim.log").read_text(errors="replace")
            lines = [ln for ln in log.splitlines() if "AssertionError" in ln or "differ" in ln]
            raise AssertionError("cocotb bench failed: " + (lines[-1] if lines else log[-2000:]))
        return response
