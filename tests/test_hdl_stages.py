"""Pipeline stages cut into logic: the same integers, ``depth`` cycles later,
for inputs that change every cycle."""

from __future__ import annotations

import math
import random

import pytest
from amaranth.hdl import Module, Mux, Signal, signed, unsigned
from amaranth.sim import Simulator
from arcshade.hdl.divider import divmod_floor
from arcshade.hdl.fixed import node
from arcshade.hdl.stages import MIN_STAGE_NS, Stages, logic_ns, pipelined

N_BITS, D_BITS = 24, 9


def divide_and_scale(m, n, d, k):
    """Deep logic of a few operations: a floor division, a product, a
    comparison, a select."""
    q, r = divmod_floor(m, n, d)
    p = node(m, q * k)
    return {"q": q, "r": r, "p": p, "big": node(m, Mux(p > r, p - r, r))}


def run_pipelined(stages: int, cases):
    n, d, k = Signal(signed(N_BITS)), Signal(unsigned(D_BITS)), Signal(signed(6))
    block, out, cut = pipelined(lambda m: divide_and_scale(m, n, d, k), stages)
    top = Module()
    top.submodules.block = block
    top.d.sync += Signal(name="clocked").eq(1)  # a clock even for a block without stages
    got = []

    async def tb(ctx):
        for now in range(len(cases) + stages):
            if now < len(cases):
                ctx.set(n, cases[now][0])
                ctx.set(d, cases[now][1])
                ctx.set(k, cases[now][2])
            if now >= stages:
                got.append(tuple(ctx.get(out[name]) for name in ("q", "r", "p", "big")))
            await ctx.tick()

    sim = Simulator(top)
    sim.add_clock(1e-6)
    sim.add_testbench(tb)
    sim.run()
    return got, cut


def reference(n, d, k):
    q, r = divmod(n, d)
    p = q * k
    return q, r, p, p - r if p > r else r


@pytest.mark.parametrize("stages", [0, 1, 5, 40])
def test_a_pipelined_block_gives_each_cycles_result_stages_later(stages):
    """A new input every cycle, each result read exactly ``stages`` cycles
    later: the integers of the block without registers. Forty stages are
    more than the logic needs at :data:`MIN_STAGE_NS`, so the outputs are
    padded to the latency asked for."""
    rng = random.Random(stages)
    cases = [(rng.randrange(-(1 << (N_BITS - 1)), 1 << (N_BITS - 1)),
              rng.randrange(1, 1 << D_BITS), rng.randrange(-32, 32)) for _ in range(60)]
    got, cut = run_pipelined(stages, cases)
    assert got == [reference(*c) for c in cases]
    assert cut.depth <= stages
    if stages:
        assert cut.registers > 0
        assert cut.budget >= MIN_STAGE_NS
    if stages == 5:
        assert cut.depth == 5  # the estimate fills the latency it is given
    if stages == 0:
        assert cut.registers == 0 and cut.budget == math.inf


#: the trial modules below are built to be inspected, not elaborated
scratch = pytest.mark.filterwarnings("ignore:.*created but never used")


@scratch
def test_only_the_bits_read_are_delayed():
    """A late stage that reads a 4-bit field of a 64-bit record delays 4
    bits, not the record."""
    m = Module()
    record = Signal(64)
    with Stages(m, 2.0) as cut:
        a = node(m, record[:8] + 1)
        b = node(m, a * a)  # past the budget: a later stage
        c = node(m, b + record[60:64])
    assert cut.depth >= 1 and cut._stage(c) == cut.depth
    # a's stage, then b's: each later stage reads the field through one register more
    assert cut.registers <= 4 * cut.depth + len(a) + len(b)


@scratch
def test_logic_formed_at_once_may_not_read_a_later_stage():
    m = Module()
    x = Signal(16)
    with Stages(m, 2.0) as cut:
        y = node(m, x * x)
        z = node(m, y * y)  # a stage after y's
        with pytest.raises(ValueError, match="must be formed at once reads stage"):
            with cut.at_once():
                node(m, z + 1)


def test_the_delay_estimate_ranks_operations():
    """A multiply costs more than an add, an add more than a select, wider
    adds more than narrow ones, and a chain the sum of its parts."""
    a, b, s = Signal(16), Signal(16), Signal()

    def zero(_):
        return 0.0

    mul, add, mux = logic_ns(a * b, zero), logic_ns(a + b, zero), logic_ns(Mux(s, a, b), zero)
    assert mul > add > mux > 0
    assert logic_ns(Signal(40) + Signal(40), zero) > add
    assert logic_ns((a + b) * a, zero) == pytest.approx(add + mul)
    assert logic_ns(a[3:7], zero) == 0.0
