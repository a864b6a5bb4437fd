"""Running Amaranth logic in the simulator: combinational expressions, and
clocked designs driven by a testbench."""

from __future__ import annotations

import random

import numpy as np
from amaranth.hdl import Module, Signal, Value
from amaranth.sim import Simulator


def evaluate(build, inputs: dict, cases: list[dict]):
    """``build(m)`` returns an output signal (or a list of them) computed
    from the ``inputs`` signals; the output values for each case.

    All inputs are driven from one packed word, so that each case settles
    the logic once.
    """
    m = Module()
    out = build(m)
    outs = out if isinstance(out, (list, tuple)) else [out]
    offsets, total = {}, 0
    widths = {name: len(Value.cast(sig)) for name, sig in inputs.items()}
    for name in inputs:
        offsets[name] = total
        total += widths[name]
    packed = Signal(max(total, 1))
    for name, sig in inputs.items():
        m.d.comb += sig.eq(packed[offsets[name] : offsets[name] + widths[name]])
    results = []

    async def tb(ctx):
        for case in cases:
            word = 0
            for name in inputs:
                word |= (int(case[name]) & ((1 << widths[name]) - 1)) << offsets[name]
            ctx.set(packed, word)
            vals = [ctx.get(o) for o in outs]
            results.append(vals if isinstance(out, (list, tuple)) else vals[0])

    sim = Simulator(m)
    sim.add_testbench(tb)
    sim.run()
    return results


def comb(m, expr, shape) -> Signal:
    """A signal of ``shape`` driven by ``expr``."""
    s = Signal(shape)
    m.d.comb += s.eq(expr)
    return s


def run_clocked(dut, testbench) -> None:
    """Simulate ``dut`` with one clock, driven by ``testbench(ctx)`` (an
    async function that sets inputs, reads outputs and awaits ticks)."""
    sim = Simulator(dut)
    sim.add_clock(1e-6)
    sim.add_testbench(testbench)
    sim.run()


def run_unit(sched, cases: dict, count: int, seed: int, valid_p: float = 0.7,
             ready_p: float = 0.6, queue: int = 1):
    """Drive ``count`` runs through the unit, cycle by cycle, with random
    stalls on both streams (inputs offered, outputs taken, with these
    probabilities a cycle): the outputs, and the cycles of each run's input
    transfer and of its outputs' first offer (cycle 0 the first after
    reset)."""
    g = sched.graph
    from arcshade.hdl.scheduled_unit import ScheduledUnit

    dut = ScheduledUnit(sched, queue)
    got = {k: [] for k in g.outputs}
    starts, offered = [], []
    rnd = random.Random(seed)

    async def bench(ctx):
        fed = cycle = 0
        waiting = False  # an offer seen, not yet taken
        while len(offered) < count or any(len(v) < count for v in got.values()):
            valid = fed < count and rnd.random() < valid_p
            if valid:
                for k in g.inputs:
                    ctx.set(dut.i.payload[k], int(cases[k][fed]))
            ctx.set(dut.i.valid, valid)
            ready = rnd.random() < ready_p
            ctx.set(dut.o.ready, ready)
            if valid and ctx.get(dut.i.ready):
                starts.append(cycle)
                fed += 1
            if ctx.get(dut.o.valid):
                if not waiting:
                    offered.append(cycle)
                    waiting = True
                if ready:
                    for k in g.outputs:
                        got[k].append(ctx.get(dut.o.payload[k]))
                    waiting = False
            await ctx.tick()
            cycle += 1

    sim = Simulator(dut)
    sim.add_clock(1e-6)
    sim.add_testbench(bench)
    sim.run()
    return {k: np.array(v) for k, v in got.items()}, starts, offered


def mismatches(got: dict, want: dict) -> list:
    return [k for k in want if not np.array_equal(got[k], want[k])]
