"""Verilog of a configured pipeline, and the checks it passes."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

from arcshade.model.config import PipelineConfig

__all__ = ["TOP", "LINT_WAIVERS", "generate", "lint", "compile_icarus"]

#: the top module's name
TOP = "arcshade_pipeline"

#: Verilator warnings waived for generated Verilog, and why (docs/rtl.md)
LINT_WAIVERS = {
    "WIDTH": "the generator extends and truncates operands on purpose (products and "
             "shifts are formed wide, then cut to the destination's width)",
    "UNUSEDSIGNAL": "unused high bits of wide intermediates and of stream payload fields "
                    "that a stage passes on without reading",
    "DECLFILENAME": "the file holds the top module and its submodules under their own names",
}


def generate(cfg: PipelineConfig, width: int, height: int) -> str:
    """The Verilog text of :class:`~arcshade.hdl.pipeline.Pipeline`."""
    from amaranth.back import verilog
    from arcshade.hdl.pipeline import Pipeline

    # no source locations: the text depends only on the configuration
    return verilog.convert(Pipeline(cfg, width, height), name=TOP, emit_src=False)


def lint(path: Path) -> subprocess.CompletedProcess:
    """``verilator --lint-only -Wall`` with the documented waivers."""
    if shutil.which("verilator") is None:
        raise FileNotFoundError("verilator is not installed")
    waivers = [f"-Wno-{w}" for w in LINT_WAIVERS]
    return subprocess.run(["verilator", "--lint-only", "-Wall", *waivers, "--top-module", TOP,
                           str(path)], capture_output=True, text=True)


def compile_icarus(path: Path, out: Path) -> subprocess.CompletedProcess:
    """``iverilog`` compiles the file (Verilog-2005 as generated)."""
    if shutil.which("iverilog") is None:
        raise FileNotFoundError("iverilog is not installed")
    return subprocess.run(["iverilog", "-o", str(out), "-s", TOP, str(path)],
                          capture_output=True, text=True)
