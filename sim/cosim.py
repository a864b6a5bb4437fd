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

__all__ = ["CosimResult", "compare", "run_pysim"]

#: fields of a pixel record, in the order of :func:`expected_pixels`
FIELDS = ("tri", "x", "y", "n0", "n1", "n2")


@dataclass
class CosimResult:
    sim: str
    bit_exact: bool
    mismatches: dict
    cycles_rtl: int
    cycles_model: int
    cycle_exact: bool

    def report(self) -> dict:
        return {"bit_exact": self.bit_exact, "mismatches": self.mismatches,
                "cycle_exact": self.cycle_exact}


def compare(want: np.ndarray, got: np.ndarray, limit: int = 5) -> dict:
    """Pixel records ``(P, 6)`` expected vs produced: the count of rows that
    differ (missing and extra rows included) and the first few."""
    n = min(len(want), len(got))
    diff = np.flatnonzero((want[:n] != got[:n]).any(axis=1)) if n else np.zeros(0, int)
    count = int(diff.size) + abs(len(want) - len(got))
    first = []
    for i in diff[:limit].tolist():
        first.append({"index": i, **{f"want_{k}": int(want[i, j]) for j, k in enumerate(FIELDS)},
                      **{f"got_{k}": int(got[i, j]) for j, k in enumerate(FIELDS)}})
    if len(got) < len(want) and len(first) < limit:
        first.append({"index": len(got), "missing": len(want) - len(got)})
    if len(got) > len(want) and len(first) < limit:
        first.append({"index": len(want), "extra": len(got) - len(want)})
    return {"count": count, "first": first}


def run_pysim(frame: Frame, verts, normals, cfg: PipelineConfig, gold: GoldenResult,
              cycles: CycleReport, *, ready: float = 1.0, seed: int = 0,
              vcd: Path | None = None, progress=None) -> CosimResult:
    """The :class:`~arcshade.hdl.pipeline.Pipeline` in the Amaranth
    simulator on ``frame``'s stream; ``verts``, ``normals`` its input
    (subpixel integers and float normals, input order)."""
    from arcshade.hdl.pipeline import Pipeline

    from .pysim import run_stream

    want = expected_pixels(frame, gold)
    dut = Pipeline(cfg, frame.raster.width, frame.raster.height)
    recs = triangle_records(verts, normals, cfg)
    budget = 2 * cycles.total + 200 if ready >= 1 else int(8 * cycles.total / ready) + 200
    run = run_stream(dut, recs, ready=ready, seed=seed, expect=len(want), max_cycles=budget,
                     vcd=vcd, progress=progress)
    got = np.array([[o["tri"], o["x"], o["y"], *o["normal"]] for o in run.outputs],
                   dtype=np.int64).reshape(-1, 6)
    mism = compare(want, got)
    total = run.out_cycles[-1] + 1 if run.out_cycles else run.cycles
    exact = ready >= 1 and run.out_cycles == cycles.pixel_cycle.tolist()
    return CosimResult("pysim", mism["count"] == 0, mism, total, cycles.total, exact)
