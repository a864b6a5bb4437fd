"""``TimedQueue`` and the setup stage's hand-off, cycle by cycle, against a
reference in Python under random ``valid`` and ``ready``.

The setup stage (a modulo-scheduled unit) accepts a triangle on the cycles
of its interval's grid where its queue has a place, a place freed the
cycle after its record leaves, and offers the record ``setup_cycles``
after acceptance: the schedule the cycle model replays."""

from __future__ import annotations

import random
import re

import pytest
from amaranth.back import verilog
from amaranth.hdl import Fragment, unsigned
from arcshade.hdl.pipeline import TriangleSetup
from arcshade.hdl.timed_queue import MEMORY_BITS, RAM_LEAD, TimedQueue
from arcshade.model.config import ConfigError
from arcshade.model.setup_graph import setup_latency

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


@pytest.mark.parametrize("interval", [3, 12])
def test_the_setup_stage_hands_off_as_the_cycle_model_says(interval):
    """Random ``valid`` and ``ready``, a setup queue of 2: ``i.ready`` is
    high on the grid's cycles with a place free, ``o.valid`` and the
    triangle offered are those of a queue written on acceptance,
    ``setup_cycles`` long, whose places free a cycle after a read."""
    cfg = CONFIGS["narrow"][0].replace(timing={"setup_queue": 2, "setup_interval": interval})
    latency = setup_latency(cfg, 64, 64)
    dut = TriangleSetup(cfg, width=64, height=64)
    steps = pattern(7, 60 * interval + 4 * latency, 0.7, 0.4)
    mismatches, taken, full = [], [], []

    async def tb(ctx):
        tri, queue, free, freed = 0, [], 2, 0
        for now, (valid, ready) in enumerate(steps):
            ctx.set(dut.i.valid, valid)
            ctx.set(dut.i.payload.tri, tri)
            ctx.set(dut.o.ready, ready)
            free += freed  # a place read in the cycle before
            want_ready = now % interval == 0 and free > 0
            want_valid = bool(queue) and now >= queue[0][1]
            got = (ctx.get(dut.i.ready), ctx.get(dut.o.valid))
            if got != (want_ready, want_valid) or \
                    (want_valid and ctx.get(dut.o.payload.tri) != queue[0][0]):
                mismatches.append((now, got, (want_ready, want_valid)))
            freed = int(want_valid and ready)
            if freed:
                queue.pop(0)
            if valid and now % interval == 0 and free == 0:
                full.append(now)
            if valid and want_ready:
                queue.append((tri, now + latency))
                taken.append(now)
                free -= 1
                tri += 1
            await ctx.tick()

    run_clocked(dut, tb)
    assert mismatches == []
    # the pattern exercises both limits: the interval and a full queue
    assert len(taken) >= 10 and len(full) >= 3


def test_a_setup_latency_below_the_schedules_is_refused():
    cfg = CONFIGS["narrow"][0].replace(timing={"setup_cycles": 5})
    with pytest.raises(ConfigError, match="setup_cycles = 5: the setup's schedule needs"):
        Fragment.get(TriangleSetup(cfg, width=64, height=64), None)

