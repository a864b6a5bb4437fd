"""Progress lines and the bar (sim/progress.py)."""

from __future__ import annotations

import io

from arcshade.sim.progress import Bar, Progress


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_a_bar_draws_on_a_terminal_only_after_its_delay():
    term = Terminal()
    Bar("pysim", 100, term, after_s=3600).update(50)
    assert term.getvalue() == ""  # not yet
    bar = Bar("pysim", 200, term, after_s=0.0)
    bar.update(50, "cycle 50")
    line = term.getvalue()
    assert line.startswith("\r  pysim [") and " 25%  cycle 50" in line and "left" in line
    assert line.count("#") == round(0.25 * 30)
    bar.clear()
    assert term.getvalue().endswith("\r\x1b[K")


def test_no_bar_in_a_log():
    log = io.StringIO()
    bar = Bar("run", 10, log, after_s=0.0)
    bar.update(5)
    bar.clear()
    assert not bar.enabled and log.getvalue() == ""


def test_stage_lines_and_the_planned_order():
    log = io.StringIO()
    p = Progress(stream=log)
    p.expect("pysim", "images")
    p.expect("raster", "golden", first=True)
    assert p.planned == ["raster", "golden", "pysim", "images"]
    p.done("raster")
    p.expect("budget", first=True)  # before the stages not yet done
    assert p.planned == ["raster", "budget", "golden", "pysim", "images"]
    p.say("compiling")
    lines = log.getvalue().splitlines()
    assert lines[0].split()[0] == "raster" and lines[0].endswith(" s")
    assert lines[1] == "    compiling"
    assert set(p.times) == {"raster"}


def test_quiet_progress_keeps_times_and_prints_nothing():
    log = Terminal()
    p = Progress(quiet=True, stream=log)
    p.done("golden")
    p.say("x")
    p.close()
    assert log.getvalue() == "" and "golden" in p.times


def test_the_bar_fits_the_terminal(monkeypatch):
    import os
    import shutil

    monkeypatch.setattr(shutil, "get_terminal_size", lambda *a: os.terminal_size((40, 24)))
    term = Terminal()
    Bar("pysim", 100, term, after_s=0.0).update(50, "cycle 50 of 100, 40 pixels")
    line = term.getvalue()
    assert len(line.removeprefix("\r").removesuffix("\x1b[K")) == 39
