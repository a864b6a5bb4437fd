"""``TimedQueue`` and the setup stage's hand-off, cycle by cycle, against a
reference queue in Python under random ``valid`` and ``ready``.

The setup stage holds an accepted triangle in an input register and writes
its setup record into the queue behind it, one cycle later (three copies of
the edge datapath) or three (one edge datapath, an edge per cycle); it must
accept, and offer, in exactly the cycles of a queue written on acceptance
with latency ``setup_cycles`` (the schedule the cycle model replays)."""

from __future__ import annotations

import dataclasses
import random
import re

import pytest
from amaranth.back import verilog
from amaranth.hdl import Fragment, unsigned
from arcshade.hdl.pipeline import TriangleSetup
from arcshade.hdl.timed_queue import MEMORY_BITS, RAM_LEAD, TimedQueue
from arcshade.model.config import ConfigError, PipelineConfig

from .hard_cases import CONFIGS
from .rtl_util import run_clocked

pytestmark = pytest.mark.rtl


class ReferenceQueue:
    """Entries readable ``delay`` cycles after the cycle they were written
    in; ``free_on_read``: an entry read in a cycle is free in that cycle."""

    def __init__(self, depth, delay, free_on_read):
        self.depth, self.delay, self.free_on_read = depth, delay, free_on_read
        self.entries = []  # (payload, due)

    def outputs(self, now, o_ready):
        valid = bool(self.entries) and now >= self.entries[0][1]
        read = valid and o_ready
        level = len(self.entries) - read
        i_ready = level < self.depth if self.free_on_read else len(self.entries) < self.depth
        head = self.entries[0][0] if valid else None
        return valid, read, level, i_ready, head

    def step(self, now, read, write, payload):
        if read:
            self.entries.pop(0)
        if write:
            self.entries.append((payload, now + self.delay))


def pattern(seed, cycles, p_valid, p_ready):
    rng = random.Random(seed)
    return [(rng.random() < p_valid, rng.random() < p_ready) for _ in range(cycles)]


#: a payload wider than one memory word: its bits 0, 1030 and 2090 are
#: in three memories side by side
SPREAD_OUT = (2100, (0, 1030, 2090))


@pytest.mark.parametrize("depth, delay, free_on_read, late, width", [
    (1, 1, True, 0, 8), (1, 3, False, 0, 8), (2, 1, False, 0, 8), (3, 5, True, 0, 8),
    (4, 2, True, 0, 8), (1, 3, True, 2, 8), (3, 5, True, 4, 8), (4, 6, False, 3, 8),
    (2, 2, False, 1, 8), (3, 5, True, 3, 8), (1, 2, False, 0, 8),
    # the row unit's span-start queue and the setup's, as the default has them
    (16, 15, False, 13, 8), (4, 40, True, 38, 8), (3, 6, True, 4, SPREAD_OUT[0])])
def test_timed_queue_matches_the_reference(depth, delay, free_on_read, late, width):
    """``late``: each entry's payload comes ``late`` cycles after its write,
    on ``late_payload``; the queue offers the same entries in the same
    cycles as one written with its payload. Where it comes two cycles
    before it is due, the entries are in memories, read a cycle ahead."""
    dut = TimedQueue(unsigned(width), depth, delay, free_on_read, late=late)
    assert bool(memories(dut)) == (late <= delay - RAM_LEAD)
    spread = SPREAD_OUT[1] if width == SPREAD_OUT[0] else (0,)

    def wide(v):
        return sum(v << at for at in spread)
    ref = ReferenceQueue(depth, delay, free_on_read)
    steps = pattern(depth * 10 + delay + late, 300, 0.6, 0.5)
    mismatches = []

    async def tb(ctx):
        value = 0
        written = []  # the payload of each cycle's write, or None
        for now, (valid, ready) in enumerate(steps):
            ctx.set(dut.i.valid, valid)
            ctx.set(dut.i.payload, wide(value) if not late else 0)
            if late:
                back = written[now - late] if now >= late else None
                ctx.set(dut.late_payload, 0 if back is None else wide(back))
            ctx.set(dut.o.ready, ready)
            want_valid, read, _, i_ready, head = ref.outputs(now, ready)
            got = (ctx.get(dut.o.valid), ctx.get(dut.i.ready))
            if got != (want_valid, i_ready) or \
                    (want_valid and ctx.get(dut.o.payload) != wide(head)):
                mismatches.append((now, got, (want_valid, i_ready)))
            write = valid and i_ready
            ref.step(now, read, write, value)
            written.append(value if write else None)
            value = (value + write) & 0xFF
            await ctx.tick()

    run_clocked(dut, tb)
    assert mismatches == []


def memories(queue) -> list[int]:
    """The word widths of the memories that ``queue`` keeps its entries in,
    from its Verilog (none: registers)."""
    text = verilog.convert(queue, name="top")
    words = [int(w) + 1 for w in re.findall(r"^\s*reg \[(\d+):0\] entries_\d+ \[", text, re.M)]
    # each marked for block RAM, with no logic for a read-write collision
    assert text.count('(* ram_style = "block" *)') == text.count("(* no_rw_check = 1 *)") \
        == len(words)
    return words


def test_entries_in_block_ram_are_cut_into_words():
    """A 2 100-bit entry is kept in words of at most ``MEMORY_BITS``."""
    queue = TimedQueue(unsigned(SPREAD_OUT[0]), 4, 40, True, late=38)
    assert memories(queue) == [MEMORY_BITS, MEMORY_BITS, 52]


def test_a_payload_may_not_come_after_its_entry_is_due():
    with pytest.raises(ValueError, match="at most delay - 1 = 2 cycles after its write, not 3"):
        TimedQueue(unsigned(8), 2, 3, True, late=3)


@pytest.mark.parametrize("interval", [1, 2, 3, 4])
def test_the_setup_stage_hands_off_as_a_queue_written_on_acceptance(interval):
    """Random ``valid`` and ``ready``, a setup queue of 2: ``i.ready``,
    ``o.valid`` and the triangle index offered are those of a queue written
    in the cycle of acceptance, ``setup_cycles`` long. Intervals 1 and 2
    form the record the cycle after acceptance, 3 and 4 over three cycles.
    A triangle may arrive while the one before it is still in the input
    register (interval 1, or 3 in the cycle its record is written), which
    then counts against the queue."""
    cfg = CONFIGS["narrow"][0].replace(timing={"setup_queue": 2, "setup_interval": interval,
                                               "setup_cycles": 5})
    t = cfg.timing
    dut = TriangleSetup(cfg, width=64, height=64)
    assert dut.shares_edges == (interval >= 3)
    ref = ReferenceQueue(t.setup_queue, t.setup_cycles, free_on_read=True)
    steps = pattern(7, 160, 0.7, 0.4)
    mismatches, taken, full = [], [], []

    async def tb(ctx):
        cool, tri = 0, 0
        for now, (valid, ready) in enumerate(steps):
            ctx.set(dut.i.valid, valid)
            ctx.set(dut.i.payload.tri, tri)
            ctx.set(dut.o.ready, ready)
            want_valid, read, _, room, head = ref.outputs(now, ready)
            want_ready = cool == 0 and room
            got = (ctx.get(dut.i.ready), ctx.get(dut.o.valid))
            if got != (want_ready, want_valid) or \
                    (want_valid and ctx.get(dut.o.payload.tri) != head):
                mismatches.append((now, got, (want_ready, want_valid)))
            take = valid and want_ready
            if valid and cool == 0 and not room:
                full.append(now)
            ref.step(now, read, take, tri)
            cool = t.setup_interval - 1 if take else max(cool - 1, 0)
            if take:
                taken.append(now)
                tri += 1
            await ctx.tick()

    run_clocked(dut, tb)
    assert mismatches == []
    # the pattern exercises both limits: the interval and a full queue
    assert len(taken) >= 10 and len(full) >= 5


def test_the_setup_stage_needs_its_input_register():
    # the configuration refuses it (tests/test_cli.py); the stage says why
    # to a caller that builds its timing by hand
    cfg = PipelineConfig()
    # this instance only, past the configuration's own check
    object.__setattr__(cfg, "timing", dataclasses.replace(cfg.timing, setup_cycles=1))
    with pytest.raises(ConfigError, match="setup_cycles = 1: the RTL pipeline needs at least 2"):
        Fragment.get(TriangleSetup(cfg, width=64, height=64), None)
