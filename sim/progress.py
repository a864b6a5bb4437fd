"""Progress on stderr: a line per finished stage, and a bar on long jobs.

A run prints each stage's wall time as it finishes. On a terminal, a job
that has lasted :data:`BAR_AFTER_S` seconds also shows a bar, one line
redrawn in place below the stage lines, cut to the terminal's width: the
run's stages done out of those planned (drawn as each ends), or the
Amaranth simulator's cycles, with the time left at the rate so far. Output
that is not a terminal (a log, a pipe) gets the lines only.
"""

from __future__ import annotations

import shutil
import sys
import time

__all__ = ["BAR_AFTER_S", "Bar", "Progress"]

#: a job shorter than this shows no bar
BAR_AFTER_S = 2.0
#: the bar's width in characters, and the least time between redraws
_WIDTH, _REDRAW_S = 30, 0.1


def _is_terminal(stream) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False


class Bar:
    """One progress bar on ``stream``, drawn only on a terminal and only
    once ``after_s`` seconds have passed since it was made.

    label : what progresses (``"run"``, ``"pysim"``)
    total : the count at completion (stages, cycles)
    """

    def __init__(self, label: str, total: int, stream=None, after_s: float = BAR_AFTER_S):
        self.label, self.total = label, max(1, int(total))
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = _is_terminal(self.stream)
        self.after_s = after_s
        self.start = time.perf_counter()
        self._drawn_at = None

    def update(self, done: int, note: str = "") -> None:
        """Show ``done`` of ``total``, with ``note`` after the bar."""
        if not self.enabled:
            return
        now = time.perf_counter()
        elapsed = now - self.start
        if elapsed < self.after_s or (self._drawn_at is not None
                                      and now - self._drawn_at < _REDRAW_S):
            return
        frac = min(max(done, 0) / self.total, 1.0)
        full = round(frac * _WIDTH)
        left = f", about {elapsed * (1 - frac) / frac:.0f} s left" if 0 < frac < 1 else ""
        line = (f"  {self.label} [{'#' * full}{'.' * (_WIDTH - full)}] "
                f"{100 * frac:3.0f}%  {note}  {elapsed:.0f} s{left}")
        # one line of the terminal, or the next redraw would leave it behind
        columns = shutil.get_terminal_size().columns
        self.stream.write("\r" + line[:max(columns - 1, 1)] + "\x1b[K")
        self.stream.flush()
        self._drawn_at = now

    def clear(self) -> None:
        """Remove the bar's line (before other output, and at the end)."""
        if self._drawn_at is not None:
            self.stream.write("\r\x1b[K")
            self.stream.flush()
            self._drawn_at = None


class Progress:
    """Stage-by-stage progress on stderr (silent when ``quiet``): a line per
    finished stage with its wall time, kept in :attr:`times`; with the
    stages planned (:meth:`expect`), a :class:`Bar` over them."""

    def __init__(self, quiet: bool = False, stream=None):
        self.quiet = quiet
        self.stream = stream if stream is not None else sys.stderr
        self.times: dict[str, float] = {}
        self.planned: list[str] = []
        self._t = time.perf_counter()
        self._bar = None if quiet else Bar("run", 1, self.stream)

    def expect(self, *stages: str, first: bool = False) -> None:
        """Plan more stages (the bar's total), in the order they will run:
        after those planned, or with ``first`` before those not yet done."""
        if first:
            done = [s for s in self.planned if s in self.times]
            self.planned = done + list(stages) + self.planned[len(done):]
        else:
            self.planned.extend(stages)

    def say(self, text: str) -> None:
        """A line of text between the stage lines (clearing the bar)."""
        if not self.quiet:
            self._bar.clear()
            print(f"    {text}", file=self.stream, flush=True)

    def done(self, stage: str) -> None:
        now = time.perf_counter()
        self.times[stage] = round(now - self._t, 6)
        self._t = now
        if self.quiet:
            return
        self._bar.clear()
        print(f"  {stage:<12} {self.times[stage]:8.3f} s", file=self.stream, flush=True)
        left = [s for s in self.planned if s not in self.times]
        if left:
            self._bar.total = max(1, len(self.planned))
            self._bar.update(len(self.planned) - len(left), f"next: {left[0]}")

    def close(self) -> None:
        """The job is over: remove the bar."""
        if self._bar is not None:
            self._bar.clear()
