"""Full-frame RTL runs in Verilator: the generated Verilog, compiled with the
C++ harness ``harness.cpp``, fed a stimulus file, its pixel stream read back.

The build (Verilog, then Verilator and the C++ compiler) is cached per
configuration and screen size (:mod:`arcshade.sim.build_cache`); a run is one
process that simulates about 1e5 cycles per second (docs/benchmarks.md).
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
import time
from importlib.resources import files
from pathlib import Path

from arcshade.hdl.records import pixel_layout
from arcshade.hdl.triangle_setup import triangle_layout
from arcshade.model.config import PipelineConfig

from .build_cache import cached_dir, cached_verilog, config_key
from .stream_files import Response, read_response, write_stimulus
from .verilog import TOP

__all__ = ["build", "run"]

#: C++ optimisation: -O1 builds in about half the time of -O2 and runs as fast
#: on this design (its logic is one large evaluation per cycle); one thread,
#: since ``--threads 2`` ran a 1024 x 1024 frame 1.4x slower (docs/benchmarks.md)
CXX_FLAGS = "-O1"


def _harness_source() -> str:
    return files("arcshade.sim").joinpath("harness.cpp").read_text()


def build(cfg: PipelineConfig, width: int, height: int, progress=None) -> Path:
    """The harness executable for this configuration and screen (cached)."""
    if shutil.which("verilator") is None:
        raise FileNotFoundError("verilator is not installed (apt-get install verilator)")
    source = _harness_source()
    key = config_key(cfg, width, height, harness=source, cxx=CXX_FLAGS)

    def make(d: Path):
        verilog = cached_verilog(cfg, width, height, progress)
        if progress is not None:
            progress("compiling the design with Verilator (a few minutes, once per "
                     "configuration)")
        (d / "harness.cpp").write_text(source)
        in_bits, out_bits = triangle_layout(cfg).size, pixel_layout(cfg).size
        cmd = ["verilator", "--cc", "--exe", "--build", "-j", "2", "-O3",
               "--x-assign", "fast", "--x-initial", "fast", "--noassert",
               "-Wno-fatal", "-Wno-lint", "-Wno-style", "--top-module", TOP,
               "-CFLAGS", f"{CXX_FLAGS} -DIN_BITS={in_bits} -DOUT_BITS={out_bits}",
               "--Mdir", str(d / "obj"), "-o", str(d / "harness"),
               str(d / "harness.cpp"), str(verilog)]
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError("verilator build failed:\n" + (r.stdout + r.stderr)[-4000:])
        shutil.rmtree(d / "obj")  # keep only the executable

    return cached_dir("verilator", key, make) / "harness"


def run(cfg: PipelineConfig, width: int, height: int, records: list[dict], *,
        expect: int, max_cycles: int, ready: float = 1.0, seed: int = 0,
        progress=None) -> Response:
    """Simulate the pipeline on triangle ``records`` until ``expect`` pixels
    (or ``max_cycles``); the pixel records and their cycles."""
    exe = build(cfg, width, height, progress)
    with tempfile.TemporaryDirectory(prefix="arcshade-verilator-") as tmp:
        stim, resp = Path(tmp) / "stimulus.bin", Path(tmp) / "response.bin"
        write_stimulus(stim, triangle_layout(cfg), records)
        t = time.perf_counter()
        r = subprocess.run([str(exe), str(stim), str(resp), repr(float(ready)), str(seed),
                            str(expect), str(max_cycles)], capture_output=True, text=True)
        seconds = time.perf_counter() - t
        if r.returncode != 0:
            raise RuntimeError(f"verilator harness failed: {r.stderr.strip()}")
        response = read_response(resp, pixel_layout(cfg).size)
        response.seconds = seconds
        return response
