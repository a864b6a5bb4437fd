"""The setup stage's hand-off, cycle by cycle, against a reference in
Python under random ``valid`` and ``ready``.

The setup stage (a modulo-scheduled unit) accepts a triangle on the cycles
of its interval's grid where its queue has a place, a place freed the
cycle after its record leaves, and offers the record ``setup_cycles``
after acceptance: the schedule the cycle model replays."""

from __future__ import annotations

import random

import pytest
from amaranth.hdl import Fragment
from arcshade.hdl.pipeline import TriangleSetup
from arcshade.model.config import ConfigError
from arcshade.model.setup_graph import setup_latency

from .hard_cases import CONFIGS
from .rtl_util import run_clocked

pytestmark = pytest.mark.rtl


def pattern(seed, cycles, p_valid, p_ready):
    rng = random.Random(seed)
    return [(rng.random() < p_valid, rng.random() < p_ready) for _ in range(cycles)]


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

