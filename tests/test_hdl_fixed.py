"""The Amaranth fixed-point helpers against the golden model's functions."""

from __future__ import annotations

import numpy as np
import pytest
from amaranth.hdl import Signal, signed, unsigned
from arcshade.hdl.fixed import (
    ShiftAmount,
    add_shift_round,
    fit,
    shift_round,
    shift_round_coarse,
    shift_round_fine,
    shift_round_last,
    shift_round_middle,
)
from arcshade.model.fixed import FixedFormat, Overflow, Rounding
from arcshade.model.fixed import shift_round as model_shift_round

from .rtl_util import evaluate

pytestmark = pytest.mark.rtl


def cases_with_ties(rng, count, width, max_shift):
    v = rng.integers(-(1 << (width - 1)), 1 << (width - 1), size=count)
    s = rng.integers(0, max_shift + 1, size=count)
    # force exact ties and near ties on a third of the cases
    tie = rng.uniform(size=count) < 0.33
    k = rng.integers(-(1 << (width - max_shift - 2)), 1 << (width - max_shift - 2), size=count)
    tv = (2 * k + 1) << np.maximum(s - 1, 0)
    v = np.where(tie & (s > 0), tv + rng.integers(-1, 2, size=count), v)
    return [{"v": int(a), "s": int(b)} for a, b in zip(v, s, strict=True)]


@pytest.mark.parametrize("rounding", list(Rounding))
def test_variable_shift_round_matches_model(rounding):
    rng = np.random.default_rng(1)
    v = Signal(signed(40))
    s = Signal(unsigned(5))

    def build(m):
        out = Signal(signed(41))
        m.d.comb += out.eq(shift_round(v, s, rounding))
        return out

    cases = cases_with_ties(rng, 1500, 40, 31)
    got = evaluate(build, {"v": v, "s": s}, cases)
    want = [int(model_shift_round(np.int64(c["v"]), c["s"], rounding)) for c in cases]
    assert got == want


@pytest.mark.parametrize("rounding", list(Rounding))
@pytest.mark.parametrize("stages", [2, 3])
def test_shift_round_in_stages_matches_model(rounding, stages):
    """The coarse and fine halves that the span unit's loop registers
    between (lookahead >= 4), or from lookahead 8 the coarse, middle and
    last thirds with the amount decoded apart (as the unit holds it in
    registers), shifts up to 58 and exact ties included."""
    rng = np.random.default_rng(2)
    v = Signal(signed(60))
    s = Signal(unsigned(6))

    def build(m):
        out = Signal(signed(61))
        if stages == 2:
            t, sticky = shift_round_coarse(v, s)
            m.d.comb += out.eq(shift_round_fine(t, sticky, s, rounding))
        else:
            amount = ShiftAmount(Signal(6), Signal())
            of = ShiftAmount.of(s)
            m.d.comb += [amount.minus_one.eq(of.minus_one), amount.zero.eq(of.zero)]
            t, sticky = shift_round_coarse(v, amount)
            word, low = shift_round_middle(t, sticky, amount, rounding)
            m.d.comb += out.eq(shift_round_last(word, low, amount, rounding))
        return out

    cases = cases_with_ties(rng, 1500, 60, 58)
    got = evaluate(build, {"v": v, "s": s}, cases)
    want = [int(model_shift_round(np.int64(c["v"]), c["s"], rounding)) for c in cases]
    assert got == want


@pytest.mark.parametrize("rounding", list(Rounding))
@pytest.mark.parametrize("shift", [0, 1, 2, 7, 23])
def test_constant_shift_round_matches_model(rounding, shift):
    rng = np.random.default_rng(shift)
    v = Signal(signed(36))

    def build(m):
        out = Signal(signed(37))
        m.d.comb += out.eq(shift_round(v, shift, rounding))
        return out

    cases = [{"v": c["v"]} for c in cases_with_ties(rng, 400, 36, shift)]
    got = evaluate(build, {"v": v}, cases)
    want = [int(model_shift_round(np.int64(c["v"]), shift, rounding)) for c in cases]
    assert got == want


@pytest.mark.parametrize("rounding", list(Rounding))
@pytest.mark.parametrize("shift", [0, 1, 8])
@pytest.mark.parametrize("a_signed", [True, False], ids=["signed-a", "unsigned-a"])
def test_add_shift_round_is_the_sum_in_one_adder(rounding, shift, a_signed):
    """The span unit's last adder (lookahead >= 4): ``a + shift_round(v)``,
    with exact ties at this shift and the values either side of them."""
    rng = np.random.default_rng(10 + shift)
    a = Signal(signed(26) if a_signed else unsigned(25))
    v = Signal(signed(36))

    def build(m):
        out = Signal(signed(38))
        m.d.comb += out.eq(add_shift_round(a, v, shift, rounding))
        return out

    count = 600
    vs = rng.integers(-(1 << 35), 1 << 35, size=count)
    if shift > 0:
        k = rng.integers(-(1 << (34 - shift)), 1 << (34 - shift), size=count)
        ties = ((2 * k + 1) << (shift - 1)) + rng.integers(-1, 2, size=count)
        vs = np.where(rng.uniform(size=count) < 0.5, ties, vs)
    lo, hi = (-(1 << 25), 1 << 25) if a_signed else (0, 1 << 25)
    cases = [{"v": int(x), "a": int(y)} for x, y in zip(vs, rng.integers(lo, hi, size=count),
                                                         strict=True)]
    got = evaluate(build, {"a": a, "v": v}, cases)
    want = [c["a"] + int(model_shift_round(np.int64(c["v"]), shift, rounding)) for c in cases]
    assert got == want


@pytest.mark.parametrize("fmt", [FixedFormat(True, 1, 6), FixedFormat(False, 3, 2)])
@pytest.mark.parametrize("overflow", list(Overflow))
def test_fit_matches_model(fmt, overflow):
    v = Signal(signed(14))

    def build(m):
        out = Signal(signed(fmt.width + 1))
        m.d.comb += out.eq(fit(v, fmt, overflow))
        return out

    values = list(range(-(1 << 13), 1 << 13, 7)) + [fmt.min_int, fmt.max_int,
                                                   fmt.min_int - 1, fmt.max_int + 1]
    got = evaluate(build, {"v": v}, [{"v": x} for x in values])
    want = fmt.fit(np.array(values), overflow).tolist()
    assert got == want
