"""Co-simulation: the RTL on a frame's triangle stream, compared pixel for
pixel (as integers) and cycle for cycle with the golden model."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from arcshade.model.config import PipelineConfig
from arcshade.model.cycles import CycleReport
from arcshade.model.geometry import Frame
from arcshade.model.golden import GoldenResult

from .stimulus import expected_pixels, triangle_records

__all__ = [
    "SIMULATORS", "CosimResult", "compare", "fields_of", "pixel_rows", "run_rtl", "run_pysim",
]



def fields_of(cfg: PipelineConfig) -> list[str]:
    """The columns of a pixel row, in the order of :func:`expected_pixels`."""
    names = ["tri", "x", "y", *(f"lane{k}" for k in range(cfg.effects.lane_count))]
    return names + (["intensity"] if cfg.effects.shade else [])


@dataclass
class CosimResult:
    sim: str
    bit_exact: bool
    mismatches: dict
    cycles_rtl: int
    cycles_model: int
    cycle_exact: bool
    sim_seconds: float = 0.0  # the simulator's own run time (Verilator), else 0

    def report(self) -> dict:
        return {"bit_exact": self.bit_exact, "mismatches": self.mismatches,
                "cycle_exact": self.cycle_exact}


def compare(want: np.ndarray, got: np.ndarray, limit: int = 5, fields=None) -> dict:
    """Pixel rows (:func:`pixel_rows`) expected vs produced: the count of
    rows that differ (missing and extra rows included) and the first few,
    their columns named by ``fields`` (default ``col0``, ``col1``, ...)."""
    fields = fields or [f"col{j}" for j in range(want.shape[1])]
    n = min(len(want), len(got))
    diff = np.flatnonzero((want[:n] != got[:n]).any(axis=1)) if n else np.zeros(0, int)
    count = int(diff.size) + abs(len(want) - len(got))
    first = []
    for i in diff[:limit].tolist():
        first.append({"index": i, **{f"want_{k}": int(want[i, j]) for j, k in enumerate(fields)},
                      **{f"got_{k}": int(got[i, j]) for j, k in enumerate(fields)}})
    if len(got) < len(want) and len(first) < limit:
        first.append({"index": len(got), "missing": len(want) - len(got)})
    if len(got) > len(want) and len(first) < limit:
        first.append({"index": len(want), "extra": len(got) - len(want)})
    return {"count": count, "first": first}


def pixel_rows(fields: dict) -> np.ndarray:
    """``(P, C)`` int64 pixel rows (:func:`fields_of`) from unpacked pixel
    records (:meth:`~arcshade.sim.stream_files.Response.fields`)."""
    lanes = sorted((k for k in fields if k.startswith("lanes.")), key=lambda k: int(k[6:]))
    cols = [fields["tri"], fields["x"], fields["y"], *(fields[k] for k in lanes)]
    if "intensity" in fields:
        cols.append(fields["intensity"])
    return np.column_stack(cols).astype(np.int64).reshape(-1, len(cols))


#: the RTL simulators :func:`run_rtl` drives
SIMULATORS = ("pysim", "icarus", "verilator")


def run_rtl(sim: str, frame: Frame, verts, normals, cfg: PipelineConfig, gold: GoldenResult,
            cycles: CycleReport, *, ready: float = 1.0, seed: int = 0,
            vcd: Path | None = None, progress=None, on_cycle=None,
            corrupt: int | None = None) -> CosimResult:
    """The pipeline's RTL in simulator ``sim`` (one of :data:`SIMULATORS`)
    on ``frame``'s stream, compared with the golden model; ``verts``,
    ``normals`` the frame's input (subpixel integers and float normals,
    input order).

    ready : probability that the output is ready in a cycle (backpressure)
    vcd : pysim only, write a waveform
    progress : called with a line of text on long steps
    on_cycle : pysim only, called as ``on_cycle(cycle, pixels)`` every
        2 000 cycles, in place of ``progress``'s line (for a bar)
    corrupt : flip the low bit of this expected pixel's last column (its
        intensity, or its last lane), to show that the comparison can fail
    """
    if sim not in SIMULATORS:
        raise ValueError(f"unknown simulator {sim!r}")
    want = expected_pixels(frame, gold)
    if corrupt is not None:
        want = want.copy()
        want[corrupt, -1] ^= 1
    recs = triangle_records(verts, normals, cfg)
    budget = 2 * cycles.total + 200 if ready >= 1 else int(8 * cycles.total / ready) + 200
    width, height = frame.raster.width, frame.raster.height
    seconds = 0.0
    if sim == "pysim":
        from arcshade.hdl.pipeline import Pipeline

        from .pysim import run_stream

        def tick(c, n):
            if on_cycle is not None:
                on_cycle(c, n)
            elif progress is not None:
                progress(f"cycle {c} of {cycles.total}: {n} pixels")

        run = run_stream(Pipeline(cfg, width, height), recs, ready=ready, seed=seed,
                         expect=len(want), max_cycles=budget, vcd=vcd, progress=tick)
        got = np.array([[o["tri"], o["x"], o["y"], *o["lanes"],
                         *([o["intensity"]] if "intensity" in o else [])] for o in run.outputs],
                       dtype=np.int64).reshape(-1, want.shape[1])
        out_cycles = np.asarray(run.out_cycles, dtype=np.int64)
        simulated = run.cycles
    else:
        from arcshade.hdl.records import pixel_layout

        if sim == "verilator":
            from .verilator import run
        else:
            from .icarus import run
        resp = run(cfg, width, height, recs, expect=len(want), max_cycles=budget,
                   ready=ready, seed=seed, progress=progress)
        got = pixel_rows(resp.fields(pixel_layout(cfg)))
        out_cycles, simulated = resp.cycles, resp.total
        seconds = resp.seconds
    mism = compare(want, got, fields=fields_of(cfg))
    total = int(out_cycles[-1]) + 1 if out_cycles.size else simulated
    exact = (ready >= 1 and out_cycles.size == cycles.pixel_cycle.size
             and bool(np.array_equal(out_cycles, cycles.pixel_cycle)))
    return CosimResult(sim, mism["count"] == 0, mism, total, cycles.total, exact, seconds)


def run_pysim(frame: Frame, verts, normals, cfg: PipelineConfig, gold: GoldenResult,
              cycles: CycleReport, **kw) -> CosimResult:
    """:func:`run_rtl` in the Amaranth simulator."""
    return run_rtl("pysim", frame, verts, normals, cfg, gold, cycles, **kw)
