"""Pipeline stages cut into logic: the same integers, ``depth`` cycles later,
for inputs that change every cycle."""

from __future__ import annotations

import math
import random
import re

import pytest
from amaranth.back import rtlil
from amaranth.hdl import Const, Module, Mux, Signal, signed, unsigned
from amaranth.sim import Simulator
from arcshade.hdl.divider import divmod_floor
from arcshade.hdl.fixed import node
from arcshade.hdl.stages import (
    MIN_STAGE_NS,
    Stages,
    _Probe,
    _scratch,
    aligned,
    in_last_stage,
    logic_ns,
    multiplier_tiles,
    pipelined,
)
from hypothesis import given, settings
from hypothesis import strategies as st

from .conftest import rtl_examples

pytestmark = pytest.mark.rtl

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


def test_only_the_bits_read_are_delayed():
    """A late stage that reads a 4-bit field of a 64-bit record delays 4
    bits, not the record."""
    # inspected, never elaborated: silenced, since Amaranth warns of an unused
    # module when it is collected, which may be during a later test
    m = _scratch()
    record = Signal(64)
    with Stages(m, 2.0) as cut:
        a = node(m, record[:8] + 1)
        b = node(m, a * a)  # past the budget: a later stage
        c = node(m, b + record[60:64])
    assert cut.depth >= 1 and cut._stage(c) == cut.depth
    # a's stage, then b's: each later stage reads the field through one register more
    assert cut.registers <= 4 * cut.depth + len(a) + len(b)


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


CHAIN = 6  # products in a chain, one per stage


def as_word(x: int) -> int:
    """The low 12 bits of ``x`` as a signed word."""
    x &= 0xFFF
    return x - ((x & 0x800) << 1)


def product_chain(m, x, factors):
    """``x`` times each factor in turn, the low 12 bits of each product kept
    as a signed word: a product per stage."""
    for f in factors:
        x = node(m, node(m, x * f)[:12].as_signed())
    return x


def chain_reference(x, factors):
    for f in factors:
        x = as_word(x * f)
    return x


def product_sum(m, x, factors):
    """``x`` times each factor, summed: products that could all be formed in
    the first stage."""
    return node(m, sum(node(m, x * f) for f in factors))


def sum_reference(x, factors):
    return sum(x * f for f in factors)


def run_shared(build, gaps, stages=CHAIN - 1, interval=2):
    """``build(m, x, factors)`` pipelined over ``stages`` with ``interval``,
    fed a valid input after each of ``gaps`` cycles and random inputs in
    the cycles between: the result of each valid input (by cycle) and the
    cut."""
    x = Signal(signed(12))
    factors = [Signal(signed(12), name=f"f{k}") for k in range(CHAIN)]
    valid = Signal()
    block, out, cut = pipelined(lambda m: build(m, x, factors), stages, interval=interval,
                                valid=valid)
    rng = random.Random(len(gaps))
    when = [sum(gaps[:k + 1]) for k in range(len(gaps))]
    cases = {t: [rng.randrange(-2048, 2048) for _ in range(CHAIN + 1)] for t in when}
    got = {}

    async def tb(ctx):
        for now in range(when[-1] + stages + 1):
            ctx.set(valid, now in cases)
            # what a stalled input holds does not matter
            case = cases.get(now) or [rng.randrange(-2048, 2048) for _ in range(CHAIN + 1)]
            for sig, v in zip([x, *factors], case, strict=True):
                ctx.set(sig, v)
            if now - stages in cases:
                got[now - stages] = ctx.get(out)
            await ctx.tick()

    sim = Simulator(block)
    sim.add_clock(1e-6)
    sim.add_testbench(tb)
    sim.run()
    return got, cases, cut


def test_stages_two_apart_share_their_multipliers():
    """Valid inputs at least two cycles apart, with other inputs in the
    cycles between: every valid input's result is right, from half the
    multipliers (six products in six stages, three multipliers)."""
    rng = random.Random(2)
    got, cases, cut = run_shared(product_chain, [rng.choice([2, 2, 3, 5]) for _ in range(40)])
    assert got == {t: chain_reference(c[0], c[1:]) for t, c in cases.items()}
    assert cut.depth == CHAIN - 1
    assert cut.multipliers == (CHAIN // 2, CHAIN)


@settings(max_examples=rtl_examples(15), deadline=None, database=None)
@given(st.lists(st.integers(2, 7), min_size=3, max_size=24), st.booleans())
def test_shared_multipliers_are_exact_for_any_spacing_of_valid_inputs(gaps, chain):
    """Whatever the gaps between valid inputs, from the interval up, each
    valid input's result is that of the block without registers."""
    build, reference = (product_chain, chain_reference) if chain else (product_sum,
                                                                        sum_reference)
    got, cases, _ = run_shared(build, gaps, stages=CHAIN - 1 if chain else CHAIN + 1)
    assert got == {t: reference(c[0], c[1:]) for t, c in cases.items()}


@settings(max_examples=rtl_examples(10), deadline=None, database=None)
@given(st.lists(st.integers(3, 8), min_size=3, max_size=20))
def test_three_stages_share_a_multiplier_at_interval_3(gaps):
    """At ``interval = 3`` a multiplier serves three stages, its operands
    through two multiplexers: the chain's six products on two multipliers,
    exact for any gaps from 3 up."""
    got, cases, cut = run_shared(product_chain, gaps, interval=3)
    assert got == {t: chain_reference(c[0], c[1:]) for t, c in cases.items()}
    assert cut.multipliers == (CHAIN // 3, CHAIN)


def test_shared_multipliers_are_wrong_for_inputs_closer_than_the_interval():
    """The check can fail: inputs a cycle apart meet in the stages that
    share a multiplier, and the later one's results are wrong."""
    got, cases, _ = run_shared(product_chain, [2, 1] * 10)
    want = {t: chain_reference(c[0], c[1:]) for t, c in cases.items()}
    assert sum(got[t] != want[t] for t in want) >= 5


def test_products_spread_over_the_stages_that_share_them():
    """Six products that the first stage could hold all go to stages of
    their own where the latency leaves room (each stage at most its even
    share, a quarter more), so that pairs of stages share three
    multipliers."""
    got, cases, cut = run_shared(product_sum, [2, 3] * 15, stages=CHAIN + 1)
    assert got == {t: sum_reference(c[0], c[1:]) for t, c in cases.items()}
    assert sorted(cut._stage_tiles.values()) == [0] * (len(cut._stage_tiles) - CHAIN) + [1] * CHAIN
    assert cut.multipliers == (CHAIN // 2, CHAIN)


def test_shared_multipliers_never_feed_each_other():
    """``b`` and ``a = b * z`` in one stage, ``p1`` and ``p2 = p1 * w`` in
    the next. The largest saving pairs ``b`` with ``p2``; pairing ``a``
    with ``p1`` as well would feed each multiplier from the other's result:
    a combinational loop, whichever input the multiplexers select. Two
    multipliers never merge where one's result reaches the other's
    operands, so the block converts (``rtlil`` raises on a loop)."""
    m = Module()
    x, y, w = (Signal(signed(20), name=n) for n in "xyw")
    z, v = Signal(signed(8)), Signal(signed(8))
    with Stages(m, 30.0, interval=2, valid=Signal()) as cut:
        b = node(m, x * y)
        a = node(m, b[:16].as_signed() * z)
        p1 = node(m, a[:16].as_signed() * v)
        p2 = node(m, p1[:20].as_signed() * w)
    cut.share()
    assert [cut._stage(s) for s in (b, a, p1, p2)] == [0, 0, 1, 1]
    rtlil.convert(m, ports=[x, y, w, z, v, p2])
    # b and p2 (four each) share; a and p1 (one each) may not
    assert cut.multipliers == (6, 10)


def test_a_product_nothing_reads_shares_no_multiplier():
    """A product that the outputs do not read would pair with one that they
    do, saving a multiplier that synthesis removes anyway, and its operands'
    multiplexers would stay: it keeps a multiplier of its own."""
    m = _scratch()  # inspected, never elaborated
    x, y, z = (Signal(signed(12), name=n) for n in "xyz")
    with Stages(m, 5.0, interval=2, valid=Signal()) as cut:
        live = node(m, x * y)
        dead = node(m, live[:12].as_signed() * z)
        out = cut.align(node(m, live + 1))
    assert [cut._stage(s) for s in (live, dead)] == [0, 1]
    cut.share(out)
    assert cut.multipliers == (1, 1)
    # and the dead product is still driven, by a multiplier of its own
    text = rtlil.convert(m, ports=[x, y, z, dead, out])
    assert re.search(r"wire width 24 output 5 +signed ", text)  # an input, were it undriven


def test_multiplier_tiles_count_the_ecp5s_18_x_18_pieces():
    """yosys's ``mul2dsp`` cuts each operand into 18-bit pieces, and a last
    piece of one bit becomes logic: a signed operand of 19 bits is one
    piece, of 20 two; an unsigned operand in a signed product has a sign
    bit more (so one bit is two there); products by a power of two, and
    unsigned products by one bit, map to logic.
    (``tests/test_synth.py`` checks these against yosys itself.)"""
    s18, s19, s20, u18, s35, s36 = (Signal(signed(18)), Signal(signed(19)), Signal(signed(20)),
                                    Signal(unsigned(18)), Signal(signed(35)), Signal(signed(36)))
    assert multiplier_tiles(s18 * s18) == 1
    assert multiplier_tiles(s19 * s18) == 1
    assert multiplier_tiles(s20 * s18) == 2
    assert multiplier_tiles(u18 * s18) == 1  # 19 bits as a signed operand
    assert multiplier_tiles(Signal(unsigned(19)) * s18) == 2
    assert multiplier_tiles(u18 * u18) == 1
    assert multiplier_tiles(s35 * s35) == 4
    assert multiplier_tiles(s36 * s18) == 2
    assert multiplier_tiles(Signal(signed(64)) * s19) == 4
    assert multiplier_tiles(s36 * Const(16, 5)) == 0  # a shift
    assert multiplier_tiles(s36 * Const(5, 3)) == 2
    assert multiplier_tiles(s36 * Signal()) == 2  # one bit, signed: two
    assert multiplier_tiles(u18 * Signal()) == 0
    assert multiplier_tiles(s36 + s18) == 0


def test_a_kept_budget_builds_the_same_design_once(tmp_path, monkeypatch):
    """The budget that ``pipelined`` searched for is kept in the build cache:
    a later process (here: the same one with its own memory cleared) builds
    the block once, into the same design; an unreadable kept budget means
    searching again."""
    from arcshade.hdl import stages
    from arcshade.sim.build_cache import KeptBudgets

    monkeypatch.setenv("ARCSHADE_CACHE", str(tmp_path))
    monkeypatch.setattr(stages, "kept_budgets", KeptBudgets())
    monkeypatch.setattr(stages, "_budgets", {})
    cuts, tries = [], []
    real_cut, real_try = stages._cut, stages._Probe.depth_at
    monkeypatch.setattr(stages, "_cut", lambda *a: cuts.append(a[2]) or real_cut(*a))
    monkeypatch.setattr(stages._Probe, "depth_at",
                        lambda self, *a: tries.append(a) or real_try(self, *a))

    def design():
        n, d, k = Signal(16), Signal(8), Signal(signed(6))
        block, _, _ = pipelined(lambda m: divide_and_scale(m, n, d, k), 3, key=("toy", 3))
        return rtlil.convert(block, ports=[n, d, k])

    first, searched = design(), len(tries)
    # the first budget is too tight: it grew, on the probe's record; one cut
    assert searched > 1 and len(cuts) == 1
    for kept in (True, False):
        stages._budgets.clear()
        cuts.clear()
        tries.clear()
        assert design() == first and len(cuts) == 1
        assert len(tries) == (0 if kept else searched)
        for f in (tmp_path / "budgets").iterdir():
            f.write_text("[1.0")  # unreadable: searched again


def probe_and_cut_depths(build, budgets, interval=1, valid=None, spreads=(math.inf,)):
    """The depth :meth:`_Probe.depth_at` replays and the depth a cut by
    :class:`Stages` reaches, at each budget and products per stage."""
    with _Probe(shared=interval > 1) as probe:
        probe.signals(build(probe.m))
    out = []
    for budget in budgets:
        for spread in spreads:
            m = _scratch()
            with Stages(m, budget, interval, valid, spread) as cut:
                cut.signals(build(m))
            out.append((budget, spread, probe.depth_at(budget, spread), cut.depth))
    return out


def mixed_block(m, x, factors, reg):
    """Products, a division, values aligned to the depth so far part-way
    (through registers of their own in a cut), and a register placed in
    the last stage: each way a block tells :class:`Stages` where its
    values are."""
    a = node(m, x * factors[0])
    q, _ = divmod_floor(m, node(m, a[:12] + 3000), factors[1])
    b, c = aligned([a, node(m, q + x)])
    in_last_stage(reg)
    m.d.sync += reg.eq(c)
    return node(m, product_sum(m, b[:12].as_signed(), factors[2:]) + reg + c * factors[1])


@settings(max_examples=rtl_examples(40), deadline=None, database=None)
@given(st.floats(4.0, 80.0), st.sampled_from([1, 2, 3]), st.sampled_from([math.inf, 1, 2, 3]))
def test_the_probe_replays_the_cut_exactly(budget, interval, spread):
    """The depth of a cut, replayed from one build's record, is the depth
    the cut itself reaches, at any budget and spread of products: so the
    budget search on the record picks what a search by cutting would."""
    x = Signal(signed(12))
    factors = [Signal(signed(12), name=f"f{k}") for k in range(CHAIN)]
    reg = Signal(16)
    for build in (lambda m: mixed_block(m, x, factors, reg),
                  lambda m: product_chain(m, x, factors)):
        ((_, _, replayed, real),) = probe_and_cut_depths(
            build, [budget], interval, Signal(), [spread])
        assert replayed == real


@pytest.mark.parametrize("interval", [1, 2])
def test_the_replay_rounds_as_the_cut_does(interval):
    """A path whose delay falls on the budget to the last bit (1.58 + 1.66
    + 1.9 ns, none exact in binary): summed in another order than the cut
    sums it, it could land on the other side. The replay and the cut place
    by one function, so they agree on both sides of the tie."""
    x, y, y2, z = Signal(1), Signal(1), Signal(2), Signal(5)

    def build(m):
        return node(m, (node(m, x + y) + y2) + z)

    with _Probe(shared=interval > 1) as probe:
        probe.signals(build(probe.m))
    tie = probe.longest_ns
    depths = probe_and_cut_depths(build, [tie, math.nextafter(tie, 0.0)], interval, Signal())
    assert [(replayed, real) for _, _, replayed, real in depths] == [(0, 0), (1, 1)]


