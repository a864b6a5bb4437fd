"""The cycle model: the exact clock count of the intended RTL for a stream.

The machine (``docs/design.md`` draws it) has three units joined by queues,
and the model replays their hand-offs with ``o.ready`` held high:

* **setup** -- a modulo-scheduled pipeline: it accepts a triangle on a
  grid of ``setup_interval`` cycles (counted from the first acceptance) and
  has its record ready ``setup_cycles`` after accepting it
  (:func:`pipeline_cycles` takes the latency from the setup's schedule).
  At most ``setup_queue`` triangles are in it or waiting for the row unit,
  so a triangle is accepted only after the row unit has taken the one
  ``setup_queue`` places ahead, at the first grid cycle from the cycle
  after (setup of later triangles overlaps the rows of earlier ones).
* **row unit** -- issues rows on a grid of ``row_interval`` cycles (from
  the first acceptance): it takes a set-up triangle on the first grid cycle
  after it has issued every row of the previous one, with its row 0, then
  issues a row on each grid cycle: every row the triangle's edges walk,
  including rows above the screen or with no visible pixel (those issue
  but are not queued). A row with visible pixels waits for one of the
  ``row_fifo`` places of the span starts being formed or queued, free from
  the cycle after the span unit takes one; its span's first step comes
  ``row_latency`` cycles after issue at the earliest (:func:`pipeline_cycles`
  takes the latency from the row unit's schedule).
* **span unit** -- pops a row when its start values are ready and the
  previous span has finished, and steps one pixel per cycle from the first
  covered pixel (pixels off screen to the left are stepped, not output) to
  the last visible one. A pixel leaves ``pixel_latency`` cycles after its step
  (plus the shading unit's pipeline, when the effects shade).

A row's queue entry is freed when the span unit pops it. The first triangle
is accepted at cycle 0; the count is the cycle after the last output pixel
(or after the row unit's last issue, for a stream without pixels).

The replay is a loop over rows (not pixels): a few microseconds per row.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .config import Interpolation, Timing
from .geometry import Frame
from .normalise import rsqrt_plan

__all__ = ["CycleReport", "cycle_model", "output_latency", "pipeline_cycles"]


@dataclass(frozen=True)
class CycleReport:
    """Predicted timing of a stream.

    total : clock cycles from accepting the first triangle to the cycle after
        the last output pixel
    pixels : visible pixels output
    span_busy : cycles the span unit steps (visible plus off-screen pixels)
    hidden_steps : off-screen pixels stepped
    rows_issued : rows the row unit issues
    pixel_cycle : (P,) int64 the cycle each visible pixel leaves, stream order
    wait_setup, wait_rows : cycles the span unit, its span done, waited for
        the next span's values: on a row whose triangle's setup was late
        (the row unit had finished the triangle before), or on the row unit
        itself (its latency, interval or queue)
    """

    total: int
    pixels: int
    span_busy: int
    hidden_steps: int
    rows_issued: int
    pixel_cycle: np.ndarray
    wait_setup: int = 0
    wait_rows: int = 0

    @property
    def bound_by(self) -> str:
        """The unit that set the frame's time: ``pixels`` when the span unit
        stepped more cycles than it waited, else the unit it waited on most
        (``setup`` or ``rows``)."""
        if self.span_busy >= self.wait_setup + self.wait_rows:
            return "pixels"
        return "setup" if self.wait_setup >= self.wait_rows else "rows"

    @property
    def per_pixel(self) -> float:
        return self.total / self.pixels if self.pixels else float("nan")

    def total_at(self, latency_change: int) -> int:
        """The frame's cycles if every pixel were ``latency_change`` cycles
        later out of the pipeline (another shading unit): the schedule up to
        the span unit is the same, so the last pixel moves by as much."""
        return self.total + latency_change if self.pixels else self.total

    def to_dict(self) -> dict:
        return {
            "total": self.total,
            "pixels": self.pixels,
            "per_pixel": round(self.per_pixel, 6) if self.pixels else None,
            "span_busy": self.span_busy,
            "span_idle": self.total - self.span_busy,
            "hidden_steps": self.hidden_steps,
            "rows_issued": self.rows_issued,
            "span_wait_setup": self.wait_setup,
            "span_wait_rows": self.wait_rows,
            "bound_by": self.bound_by,
        }


def output_latency(cfg) -> int:
    """Cycles every pixel of ``cfg``'s pipeline spends after the span unit's
    ``pixel_latency``: the Phong baseline's normalisation unit, then the
    shading unit."""
    f = cfg.formats
    norm = rsqrt_plan(f.normal_frac, f.state_frac).stages \
        if cfg.method.interpolation is Interpolation.PHONG else 0
    return norm + cfg.effects.shade_latency


def pipeline_cycles(frame: Frame, cfg) -> CycleReport:
    """:func:`cycle_model` of ``frame`` in ``cfg``'s pipeline: the setup's
    latency as its schedule gives it for the frame's screen
    (:func:`~arcshade.model.setup_graph.setup_latency`), and every pixel's
    :func:`output_latency`."""
    from .row_graph import row_latency
    from .setup_graph import setup_latency

    r = frame.raster
    timing = dataclasses.replace(cfg.timing,
                                 setup_cycles=setup_latency(cfg, r.width, r.height),
                                 row_latency=row_latency(cfg, r.width, r.height))
    return cycle_model(frame, timing, output_latency(cfg))


def cycle_model(frame: Frame, timing: Timing, shade_latency: int = 0) -> CycleReport:
    """Replay the RTL's schedule for ``frame``'s triangle stream;
    ``shade_latency`` is what every pixel spends after the span unit's
    ``pixel_latency`` (:func:`output_latency` of the configuration)."""
    ls, si, sq = timing.setup_cycles, timing.setup_interval, timing.setup_queue
    if ls < 1:
        raise ValueError("cycle_model: timing.setup_cycles unresolved (0); pipeline_cycles "
                         "takes it from the setup's schedule")
    ir, lr = timing.row_interval, timing.row_latency
    if lr < 1:
        raise ValueError("cycle_model: timing.row_latency unresolved (0); pipeline_cycles "
                         "takes it from the row unit's schedule")
    depth, lp = timing.row_fifo, timing.pixel_latency + shade_latency
    r = frame.raster
    steps = frame.steps.tolist()
    nrows = r.rows_per_tri.tolist()
    span_start = [0] * len(steps)  # per row; rows without pixels keep 0
    popped: list[int] = []  # span start time of each queued row, queue order

    taken: list[int] = []  # the cycle the row unit took each triangle
    setup_begin = -si
    row_end = 0
    span_free = 0
    row = 0
    wait = {"setup": 0, "rows": 0}
    for i, n in enumerate(nrows):
        setup_begin += si
        if i >= sq:
            # the place triangle i - sq took is free from the cycle after
            setup_begin = max(setup_begin, taken[i - sq] + 1)
            setup_begin = -(-setup_begin // si) * si  # on the interval's grid
        ready = -(-(setup_begin + ls) // ir) * ir  # the first grid cycle with the record
        row_start = max(ready, row_end)
        late_setup = ready > row_end  # the row unit waited for this triangle
        taken.append(row_start)
        issue = row_start - ir
        for _ in range(n):
            issue += ir
            s = steps[row]
            if s:
                q = len(popped)
                if q >= depth:
                    # the place the row depth ahead took is free from the
                    # cycle after the span unit took that row: its first step
                    issue = max(issue, -(-popped[q - depth] // ir) * ir)
                begin = max(issue + lr, span_free)
                if begin > span_free and popped:  # the span unit waited (not at the start)
                    wait["setup" if late_setup else "rows"] += begin - span_free
                late_setup = False  # later rows of the triangle: the row unit's pace
                span_free = begin + s
                popped.append(begin)
                span_start[row] = begin
            row += 1
        row_end = issue + ir if n else row_start + ir

    prow, _, pstep = frame.pixel_rows()
    pixel_cycle = np.asarray(span_start, dtype=np.int64)[prow] + pstep + lp
    total = int(pixel_cycle.max()) + 1 if pixel_cycle.size else row_end
    busy = int(frame.steps.sum())
    return CycleReport(
        total=max(total, 0),
        pixels=int(pixel_cycle.size),
        span_busy=busy,
        hidden_steps=busy - int(pixel_cycle.size),
        rows_issued=int(sum(nrows)),
        pixel_cycle=pixel_cycle,
        wait_setup=wait["setup"],
        wait_rows=wait["rows"],
    )
