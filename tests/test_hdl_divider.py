"""The restoring dividers against Python's floor division and modulo."""

from __future__ import annotations

import itertools
import re

import pytest
from amaranth.hdl import Const, Signal, signed, unsigned
from arcshade.hdl.divider import divmod_floor, divmod_unsigned
from hypothesis import given, settings
from hypothesis import strategies as st

from .conftest import rtl_examples
from .rtl_util import evaluate

pytestmark = pytest.mark.rtl


def run(n_shape, d_bits, cases, floor):
    n, d = Signal(n_shape), Signal(unsigned(d_bits))
    divide = divmod_floor if floor else divmod_unsigned

    def build(m):
        q, r = divide(m, n, d)
        return [q, r]

    got = evaluate(build, {"n": n, "d": d}, cases)
    return [tuple(v) for v in got]


@pytest.mark.parametrize(("n_shape", "d_bits"), [
    (unsigned(6), 3), (unsigned(3), 5), (unsigned(5), 5), (signed(6), 3), (signed(4), 5)])
def test_every_small_division_is_exact(n_shape, d_bits):
    """Every dividend against every non-zero divisor, dividends wider,
    narrower and as wide as the divisor (the narrow first stages)."""
    lo, hi = (-(1 << (n_shape.width - 1)), 1 << (n_shape.width - 1)) if n_shape.signed \
        else (0, 1 << n_shape.width)
    cases = [{"n": a, "d": b} for a, b in itertools.product(range(lo, hi), range(1, 1 << d_bits))]
    got = run(n_shape, d_bits, cases, floor=n_shape.signed)
    assert got == [divmod(c["n"], c["d"]) for c in cases]


@settings(max_examples=rtl_examples(60), deadline=None)
@given(st.lists(st.tuples(st.integers(-(1 << 39), (1 << 39) - 1), st.integers(1, (1 << 21) - 1)),
                min_size=20, max_size=20),
       st.booleans())
def test_wide_floor_division_is_exact(pairs, small_divisors):
    """40-bit signed dividends over 21-bit divisors (the raster's edge
    functions over ``|dy| * one``), with exact multiples and their
    neighbours, where the floor and the remainder turn."""
    if small_divisors:
        pairs = [(n, d % 37 + 1) for n, d in pairs]
    pairs += [(q * d + e, d) for (q, d) in [(p[0] >> 21, p[1]) for p in pairs[:6]]
              for e in (-1, 0, 1) if -(1 << 39) <= q * d + e < (1 << 39)]
    cases = [{"n": n, "d": d} for n, d in pairs]
    assert run(signed(40), 21, cases, floor=True) == [divmod(n, d) for n, d in pairs]


@settings(max_examples=rtl_examples(40), deadline=None)
@given(st.lists(st.tuples(st.integers(0, (1 << 49) - 1), st.integers(1, (1 << 24) - 1)),
                min_size=20, max_size=20))
def test_wide_unsigned_division_is_exact(pairs):
    """49-bit dividends over 24-bit divisors (a scaled word's quotient)."""
    cases = [{"n": n, "d": d} for n, d in pairs]
    assert run(unsigned(49), 24, cases, floor=False) == [divmod(n, d) for n, d in pairs]


@settings(max_examples=rtl_examples(20), deadline=None)
@given(st.lists(st.tuples(st.integers(0, (1 << 80) - 1), st.integers(1, (1 << 70) - 1)),
                min_size=10, max_size=10))
def test_division_wider_than_a_node_is_exact(pairs):
    """80-bit dividends over 70-bit divisors: each step's difference, whose
    sign is its comparison, keeps its whole width, which a node's cap at
    ``WORD_BITS`` would cut."""
    pairs += [(n // d * d + e, d) for n, d in pairs[:3] for e in (-1, 0) if n // d * d + e >= 0]
    cases = [{"n": n, "d": d} for n, d in pairs]
    assert run(unsigned(80), 70, cases, floor=False) == [divmod(n, d) for n, d in pairs]


@pytest.mark.parametrize("block", ["setup", "rows", "pixels"])
def test_no_block_leaves_a_division_to_yosys(block):
    """yosys maps ``//`` and ``%`` each to a divider as wide as the widest
    operand in every stage (docs/synthesis.md#what-fits): every division of
    the design is a restoring array here, and the row unit divides not at
    all (its edge walkers add)."""
    from amaranth.back import rtlil
    from arcshade.model.config import PipelineConfig
    from arcshade.sim.synth import block_component

    text = rtlil.convert(block_component(PipelineConfig(), 64, 32, block), emit_src=False)
    cells = re.findall(r"^\s*cell \\?\$(\w+)", text, flags=re.M)
    assert cells and not {"div", "mod", "divfloor", "modfloor"} & set(cells)
    if block == "rows":
        assert "sub" in cells  # sanity: the pattern reads cell types


@pytest.mark.parametrize(("dividend", "d_bits"), [(1 << 8, 5), (1 << 12, 12), (0b101101, 4)])
def test_a_constant_dividend_over_every_divisor(dividend, d_bits):
    """The reciprocals' form: a constant dividend (a power of two, or any
    constant) over every non-zero divisor, where yosys folds the first
    stages' comparisons with the constant's bits."""
    d = Signal(unsigned(d_bits))

    def build(m):
        return list(divmod_unsigned(m, Const(dividend, dividend.bit_length()), d))

    cases = [{"d": b} for b in range(1, 1 << d_bits)]
    assert [tuple(v) for v in evaluate(build, {"d": d}, cases)] == \
        [divmod(dividend, c["d"]) for c in cases]
