"""Tests of :mod:`arcshade.model.fixed` against exact integer / ``Fraction``
references written independently here.

Every reference works in Python integers and :class:`fractions.Fraction`, so it
cannot share an overflow or float-rounding mistake with the numpy code under
test. The tests marked "regression" failed on an earlier version of the module
(the comment says how).
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from arcshade.model.fixed import (
    FixedFormat,
    Overflow,
    Rounding,
    Scaled,
    WidthError,
    bit_length,
    check_width,
    isqrt,
    shift_round,
)
from hypothesis import example, given, settings
from hypothesis import strategies as st

from .exact import ref_round

SETTINGS = settings(deadline=None, database=None)
HALF = Fraction(1, 2)
ROUNDINGS = list(Rounding)


# --------------------------------------------------------------------------
# independent exact references


def ref_shift(v: int, s: int, rounding: Rounding) -> int:
    return ref_round(Fraction(v, 1 << s), rounding)


def floor_log2(x: Fraction) -> int:
    """``floor(log2(x))`` for a positive rational, exactly."""
    k = x.numerator.bit_length() - x.denominator.bit_length()
    while Fraction(2) ** k > x:
        k -= 1
    while Fraction(2) ** (k + 1) <= x:
        k += 1
    return k


def ref_sig_round(x: Fraction, bits: int) -> tuple[int, int]:
    """``x >= 0`` rounded half-up to ``bits`` significant bits, as a normalised
    ``(mant, exp)`` with ``2**(bits-1) <= mant < 2**bits`` (or ``(0, 0)``)."""
    if x == 0:
        return 0, 0
    e = floor_log2(x) - (bits - 1)  # x / 2**e in [2**(bits-1), 2**bits)
    m = math.floor(x / Fraction(2) ** e + HALF)
    if m == 1 << bits:  # rounded up into the next binade
        m, e = m >> 1, e + 1
    return m, e


def value(mant: int, exp: int) -> Fraction:
    return Fraction(mant) * Fraction(2) ** exp


def ref_fit(v: int, fmt_signed: bool, width: int, overflow: Overflow) -> int:
    lo = -(1 << (width - 1)) if fmt_signed else 0
    hi = (1 << (width - 1)) - 1 if fmt_signed else (1 << width) - 1
    if overflow is Overflow.SATURATE:
        return min(max(v, lo), hi)
    return (v - lo) % (1 << width) + lo  # two's complement: modulo 2**width


def as_list(a) -> list[int]:
    return [int(t) for t in np.asarray(a).ravel()]


# --------------------------------------------------------------------------
# shift_round

HAND_TABLE = [
    # (v, shift, rounding, expected) -- each worked out by hand
    (5, 1, Rounding.HALF_UP, 3),  # 2.5 -> 3
    (-5, 1, Rounding.HALF_UP, -2),  # -2.5 -> -2 (ties towards +inf)
    (5, 1, Rounding.CONVERGENT, 2),  # 2.5 -> 2 (even)
    (7, 1, Rounding.CONVERGENT, 4),  # 3.5 -> 4 (even)
    (-5, 1, Rounding.CONVERGENT, -2),  # -2.5 -> -2
    (-7, 1, Rounding.CONVERGENT, -4),  # -3.5 -> -4
    (-5, 1, Rounding.TRUNCATE, -3),  # floor(-2.5)
    (5, 1, Rounding.TRUNCATE, 2),
    (-1, 1, Rounding.TRUNCATE, -1),  # floor(-0.5)
    (-1, 1, Rounding.HALF_UP, 0),  # -0.5 -> 0
    (-1, 1, Rounding.CONVERGENT, 0),  # -0.5 -> 0 (even)
    (1, 1, Rounding.HALF_UP, 1),  # 0.5 -> 1
    (1, 1, Rounding.CONVERGENT, 0),  # 0.5 -> 0
    (-3, 1, Rounding.HALF_UP, -1),  # -1.5 -> -1
    (-3, 1, Rounding.CONVERGENT, -2),  # -1.5 -> -2
    (6, 2, Rounding.HALF_UP, 2),  # 1.5 -> 2
    (6, 2, Rounding.CONVERGENT, 2),  # 1.5 -> 2
    (10, 2, Rounding.CONVERGENT, 2),  # 2.5 -> 2
    (10, 2, Rounding.HALF_UP, 3),  # 2.5 -> 3
    (-6, 2, Rounding.HALF_UP, -1),  # -1.5 -> -1
    (-6, 2, Rounding.TRUNCATE, -2),  # floor(-1.5)
    (-6, 2, Rounding.CONVERGENT, -2),  # -1.5 -> -2
    (7, 2, Rounding.HALF_UP, 2),  # 1.75 -> 2
    (7, 2, Rounding.CONVERGENT, 2),  # 1.75 -> 2 (not a tie)
    (-7, 2, Rounding.TRUNCATE, -2),  # floor(-1.75)
    (9, 2, Rounding.CONVERGENT, 2),  # 2.25 -> 2
    (3, 0, Rounding.TRUNCATE, 3),
    (3, 0, Rounding.HALF_UP, 3),
    (-3, 0, Rounding.CONVERGENT, -3),
    (0, 40, Rounding.HALF_UP, 0),
    (2**61 - 1, 61, Rounding.HALF_UP, 1),  # 1 - 2**-61 -> 1
    (2**61 - 1, 61, Rounding.TRUNCATE, 0),
    (-(2**61 - 1), 61, Rounding.TRUNCATE, -1),
    (-(2**61 - 1), 61, Rounding.HALF_UP, -1),
    (2**60, 61, Rounding.HALF_UP, 1),  # 0.5 -> 1
    (2**60, 61, Rounding.CONVERGENT, 0),  # 0.5 -> 0
    (3 * 2**60, 61, Rounding.CONVERGENT, 2),  # 1.5 -> 2
    (-(3 * 2**60), 61, Rounding.HALF_UP, -1),  # -1.5 -> -1
    # the documented extreme domain: |v| < 2**62, shift <= 62
    (2**61, 62, Rounding.HALF_UP, 1),  # 0.5 -> 1
    (2**61, 62, Rounding.CONVERGENT, 0),
    (-(2**61), 62, Rounding.HALF_UP, 0),  # -0.5 -> 0
    (-(2**61), 62, Rounding.CONVERGENT, 0),
    (-(2**61), 62, Rounding.TRUNCATE, -1),
    (2**62 - 1, 62, Rounding.HALF_UP, 1),
    (-(2**62 - 1), 62, Rounding.TRUNCATE, -1),
    (-(2**62 - 1), 62, Rounding.CONVERGENT, -1),
    (2**62 - 1, 0, Rounding.HALF_UP, 2**62 - 1),
]


@pytest.mark.parametrize("v, s, rounding, expected", HAND_TABLE)
def test_shift_round_hand_table(v, s, rounding, expected):
    assert ref_shift(v, s, rounding) == expected  # the reference agrees with the hand value
    got = shift_round(np.array([v], dtype=np.int64), s, rounding)
    assert got.dtype == np.int64
    assert as_list(got) == [expected]
    # scalar inputs work too
    assert int(shift_round(v, s, rounding)) == expected


V61 = st.integers(-(2**61) + 1, 2**61 - 1)


@st.composite
def shift_case(draw):
    """A shift and values for it: random, exact ties (2q+1)*2**(s-1) of either
    sign, neighbours of ties, multiples of 2**s, and the extremes."""
    s = draw(st.integers(0, 40))
    qmax = (2**61 - 1) // (1 << s) // 2 - 1
    tie = st.integers(-qmax, qmax).map(lambda q: (2 * q + 1) * (1 << s) // 2)
    near_tie = st.tuples(tie, st.sampled_from([-1, 1])).map(lambda t: t[0] + t[1])
    multiple = st.integers(-qmax, qmax).map(lambda q: q << s)
    extreme = st.sampled_from([2**61 - 1, -(2**61) + 1, 0, 1, -1, 2**60, -(2**60)])
    values = draw(st.lists(st.one_of(V61, tie, near_tie, multiple, extreme), min_size=1,
                           max_size=40))
    return s, values


@SETTINGS
@given(shift_case(), st.sampled_from(ROUNDINGS))
def test_shift_round_matches_exact_reference(case, rounding):
    s, values = case
    got = shift_round(np.array(values, dtype=np.int64), s, rounding)
    assert as_list(got) == [ref_shift(v, s, rounding) for v in values]


@SETTINGS
@given(st.lists(st.tuples(V61, st.integers(0, 40)), min_size=1, max_size=40),
       st.sampled_from(ROUNDINGS))
def test_shift_round_per_element_shift(pairs, rounding):
    v = np.array([p[0] for p in pairs], dtype=np.int64)
    s = np.array([p[1] for p in pairs], dtype=np.int64)
    assert as_list(shift_round(v, s, rounding)) == [ref_shift(a, b, rounding) for a, b in pairs]


@SETTINGS
@given(st.lists(V61, min_size=1, max_size=30), st.sampled_from(ROUNDINGS))
def test_shift_round_zero_shift_is_identity(values, rounding):
    v = np.array(values, dtype=np.int64)
    assert as_list(shift_round(v, 0, rounding)) == values
    assert as_list(shift_round(v, np.zeros_like(v), rounding)) == values


def test_shift_round_ties_every_shift():
    """Every tie +-(2q+1)*2**(s-1), q in 0..3, for every shift 1..62."""
    for s in range(1, 63):
        vals = [sign * (2 * q + 1) << (s - 1) for q in range(4) for sign in (1, -1)
                if (2 * q + 1) << (s - 1) < 2**62]
        v = np.array(vals, dtype=np.int64)
        for rounding in ROUNDINGS:
            assert as_list(shift_round(v, s, rounding)) == [
                ref_shift(x, s, rounding) for x in vals
            ], (s, rounding)


def test_shift_round_broadcasts():
    v = np.arange(-8, 8, dtype=np.int64).reshape(4, 4)
    s = np.array([0, 1, 2, 3], dtype=np.int64)
    for rounding in ROUNDINGS:
        got = shift_round(v, s, rounding)
        assert got.shape == (4, 4)
        want = [[ref_shift(int(v[i, j]), int(s[j]), rounding) for j in range(4)]
                for i in range(4)]
        assert got.tolist() == want


# --------------------------------------------------------------------------
# FixedFormat


def test_fixed_format_geometry():
    f = FixedFormat(True, 1, 15)
    assert (f.width, f.min_int, f.max_int) == (17, -(2**16), 2**16 - 1)
    assert f.lsb == 2.0**-15
    assert f.name == "sfix17.15"
    u = FixedFormat(False, 12, 4)
    assert (u.width, u.min_int, u.max_int) == (16, 0, 2**16 - 1)
    assert u.name == "ufix16.4"
    g = FixedFormat(True, 0, 7)
    assert (g.width, g.min_int, g.max_int) == (8, -128, 127)
    w = FixedFormat(False, 63, 0)
    assert (w.width, w.min_int, w.max_int) == (63, 0, 2**63 - 1)
    s = FixedFormat(True, 62, 1)
    assert (s.width, s.min_int, s.max_int) == (64, -(2**63), 2**63 - 1)


@st.composite
def fixed_format(draw, max_mag_bits=63):
    signed = draw(st.booleans())
    total = draw(st.integers(1, max_mag_bits))
    frac = draw(st.integers(0, total))
    return FixedFormat(signed, total - frac, frac)


@SETTINGS
@given(fixed_format(), st.lists(st.integers(-(2**63), 2**63 - 1), min_size=1, max_size=30),
       st.sampled_from(list(Overflow)))
def test_fit_matches_reference(fmt, values, overflow):
    # every format check_width allows: up to 63 magnitude bits (signed width 64)
    got = fmt.fit(np.array(values, dtype=np.int64), overflow)
    want = [ref_fit(v, fmt.signed, fmt.width, overflow) for v in values]
    assert as_list(got) == want
    assert not np.any(fmt.overflows(got))
    inside = [fmt.min_int <= v <= fmt.max_int for v in values]
    assert as_list(fmt.overflows(np.array(values, dtype=np.int64))) == [not t for t in inside]


def test_fit_hand_examples():
    f = FixedFormat(True, 3, 0)  # 4-bit signed, [-8, 7]
    v = np.array([7, 8, 9, -8, -9, 16, -17], dtype=np.int64)
    assert as_list(f.fit(v, Overflow.WRAP)) == [7, -8, -7, -8, 7, 0, -1]
    assert as_list(f.fit(v, Overflow.SATURATE)) == [7, 7, 7, -8, -8, 7, -8]
    u = FixedFormat(False, 2, 1)  # 3-bit unsigned, [0, 7]
    v = np.array([7, 8, -1, 13], dtype=np.int64)
    assert as_list(u.fit(v, Overflow.WRAP)) == [7, 0, 7, 5]
    assert as_list(u.fit(v, Overflow.SATURATE)) == [7, 7, 0, 7]


def test_fit_wrap_widest_signed_format():
    # regression: fit(WRAP) built the Python int mask 2**64 - 1, and numpy raised
    # OverflowError converting it to int64
    # FixedFormat(True, 63, 0) passes check_width (63 magnitude bits) and is the
    # full int64; wrapping is the identity on every int64.
    f = FixedFormat(True, 63, 0)
    v = np.array([0, 5, -5, 2**63 - 1, -(2**63)], dtype=np.int64)
    assert as_list(f.fit(v, Overflow.WRAP)) == as_list(v)


def test_fit_unsigned_63_bits():
    f = FixedFormat(False, 60, 3)
    v = np.array([-1, 2**63 - 1, -(2**63), 12345], dtype=np.int64)
    for overflow in Overflow:
        want = [ref_fit(x, False, 63, overflow) for x in as_list(v)]
        assert as_list(f.fit(v, overflow)) == want


def ref_quantise(x: float, fmt: FixedFormat, rounding: Rounding,
                 overflow: Overflow = Overflow.SATURATE) -> int:
    if math.isinf(x):
        return fmt.max_int if x > 0 else fmt.min_int  # saturate only
    q = ref_round(Fraction(x) * 2**fmt.frac_bits, rounding)
    return ref_fit(q, fmt.signed, fmt.width, overflow)


QUANT_FORMATS = [
    FixedFormat(True, 1, 15),
    FixedFormat(False, 0, 8),
    FixedFormat(True, 3, 0),
    FixedFormat(True, 0, 30),
    FixedFormat(False, 12, 4),
    FixedFormat(True, 20, 20),
]


@pytest.mark.parametrize("fmt", QUANT_FORMATS, ids=lambda f: f.name)
@pytest.mark.parametrize("rounding", ROUNDINGS)
def test_quantise_ties_and_out_of_range(fmt, rounding):
    lsb = Fraction(1, 2**fmt.frac_bits)
    # exact ties (k + 1/2) LSB of both signs, near-ties, integers, and values far
    # outside the range (which saturate)
    units = [Fraction(k, 2) for k in range(-9, 10)] + [
        Fraction(1, 4), Fraction(3, 4), Fraction(-1, 4), Fraction(-3, 4), Fraction(5, 4),
    ]
    xs = [float(u * lsb) for u in units]
    top = Fraction(fmt.max_int) * lsb
    bot = Fraction(fmt.min_int) * lsb
    xs += [float(top), float(top + lsb / 2), float(top + lsb), float(bot), float(bot - lsb / 2),
           float(bot - lsb), float(top * 3 + 1), float(bot * 3 - 1), 1e30, -1e30,
           math.inf, -math.inf]
    got = fmt.quantise(np.array(xs), rounding, Overflow.SATURATE)
    assert got.dtype == np.int64
    assert as_list(got) == [ref_quantise(x, fmt, rounding) for x in xs]


def test_quantise_hand_examples():
    f = FixedFormat(True, 3, 2)  # LSB 0.25, range [-8, 7.75]
    x = np.array([0.125, -0.125, 0.375, -0.375, 0.625, 100.0, -100.0])
    assert as_list(f.quantise(x, Rounding.HALF_UP)) == [1, 0, 2, -1, 3, 31, -32]
    assert as_list(f.quantise(x, Rounding.CONVERGENT)) == [0, 0, 2, -2, 2, 31, -32]
    assert as_list(f.quantise(x, Rounding.TRUNCATE)) == [0, -1, 1, -2, 2, 31, -32]


@st.composite
def grid_float(draw, fmt: FixedFormat):
    """A float on the 2**-(frac_bits+3) grid with |x / lsb| < 2**49: every value
    (and y + 1/2 in LSB units) is exact in float64, so any rounding mistake is
    the module's, not float's."""
    k = draw(st.one_of(st.integers(-(2**52), 2**52),
                       st.integers(-(2**10), 2**10).map(lambda j: 4 * (2 * j + 1))))
    return float(Fraction(k, 2 ** (fmt.frac_bits + 3)))


@SETTINGS
@given(st.data(), fixed_format(max_mag_bits=52), st.sampled_from(ROUNDINGS),
       st.sampled_from(list(Overflow)))
def test_quantise_grid_values(data, fmt, rounding, overflow):
    xs = data.draw(st.lists(grid_float(fmt), min_size=1, max_size=30))
    got = fmt.quantise(np.array(xs), rounding, overflow)
    assert as_list(got) == [ref_quantise(x, fmt, rounding, overflow) for x in xs]


ANY_FLOAT = st.floats(min_value=-(2.0**60), max_value=2.0**60, allow_nan=False)


@SETTINGS
@given(st.lists(ANY_FLOAT, min_size=1, max_size=30), fixed_format(),
       st.sampled_from([Rounding.TRUNCATE, Rounding.CONVERGENT]))
def test_quantise_any_float_floor_and_even(xs, fmt, rounding):
    got = fmt.quantise(np.array(xs), rounding, Overflow.SATURATE)
    assert as_list(got) == [ref_quantise(x, fmt, rounding) for x in xs]


# regression: quantise(HALF_UP) computed floor(y + 0.5) in float64; the addition
# rounds, so the largest float below 0.5 LSB gave 1 and odd y in [2**52, 2**53)
# LSB gave y + 1 (the three explicit examples)
@SETTINGS
@given(st.lists(ANY_FLOAT, min_size=1, max_size=30), fixed_format())
@example([float(np.nextafter(0.5, 0.0))], FixedFormat(True, 10, 0))
@example([2.0**52 + 1], FixedFormat(True, 60, 0))
@example([-(2.0**52 + 1)], FixedFormat(True, 60, 0))
def test_quantise_any_float_half_up(xs, fmt):
    got = fmt.quantise(np.array(xs), Rounding.HALF_UP, Overflow.SATURATE)
    assert as_list(got) == [ref_quantise(x, fmt, Rounding.HALF_UP) for x in xs]


# regression: quantise clipped to +-2**62 before fit, so formats with 63 magnitude
# bits saturated at +-2**62 instead of max_int / min_int
@pytest.mark.parametrize("fmt", [FixedFormat(False, 63, 0), FixedFormat(True, 63, 0)],
                         ids=lambda f: f.name)
def test_quantise_saturates_widest_formats(fmt):
    got = fmt.quantise(np.array([1e30, -1e30]), Rounding.HALF_UP, Overflow.SATURATE)
    assert as_list(got) == [fmt.max_int, fmt.min_int]


@SETTINGS
@given(st.data(), fixed_format(max_mag_bits=52))
def test_to_float_round_trip(data, fmt):
    # every format integer up to 53 bits is exact in float64
    vals = data.draw(st.lists(st.integers(fmt.min_int, fmt.max_int), min_size=1, max_size=30))
    v = np.array(vals, dtype=np.int64)
    x = fmt.to_float(v)
    assert [Fraction(float(t)) for t in x] == [Fraction(a, 2**fmt.frac_bits) for a in vals]
    for rounding in ROUNDINGS:
        for overflow in Overflow:
            assert as_list(fmt.quantise(x, rounding, overflow)) == vals


# --------------------------------------------------------------------------
# check_width


def test_check_width():
    check_width(0, "nothing")
    check_width(63, "the widest")
    for bits in (64, 65, 100):
        with pytest.raises(WidthError, match="the thing"):
            check_width(bits, "the thing")
    assert issubclass(WidthError, ValueError)


def test_format_construction_limits():
    with pytest.raises(WidthError):
        FixedFormat(True, 40, 30)
    with pytest.raises(WidthError):
        FixedFormat(False, 64, 0)
    with pytest.raises(WidthError):
        FixedFormat(True, 0, 64)
    FixedFormat(True, 63, 0)
    FixedFormat(False, 0, 63)
    with pytest.raises(ValueError):
        FixedFormat(True, 0, 0)
    with pytest.raises(ValueError):
        FixedFormat(True, -1, 4)
    with pytest.raises(ValueError):
        FixedFormat(False, 4, -1)


# --------------------------------------------------------------------------
# bit_length and isqrt

SPECIAL_BIT_VALUES = sorted(
    {0, 1, 2, 3}
    | {1 << k for k in range(63)}
    | {(1 << k) - 1 for k in range(1, 64)}
    | {(1 << k) + 1 for k in range(1, 63)}
    | {(1 << k) - d for k in range(53, 63) for d in (1, 2, 3, 255, 256, 257, 511, 512, 513)}
)


def test_bit_length_special_values():
    vals = SPECIAL_BIT_VALUES
    got = bit_length(np.array(vals, dtype=np.int64))
    assert as_list(got) == [v.bit_length() for v in vals]


@SETTINGS
@given(st.lists(st.one_of(st.integers(0, 2**63 - 1), st.sampled_from(SPECIAL_BIT_VALUES),
                          st.integers(53, 62).flatmap(
                              lambda k: st.integers((1 << k) - 2000, (1 << k) + 2000))),
                min_size=1, max_size=50))
def test_bit_length_random(vals):
    got = bit_length(np.array(vals, dtype=np.int64))
    assert as_list(got) == [v.bit_length() for v in vals]


def test_bit_length_top_of_range():
    # regression: bit_length returned 64 for v in [2**63 - 512, 2**63 - 1] (float(v)
    # rounds to 2**63, frexp gives 64, and the correction shifted by at most 62)
    vals = list(range(2**63 - 512, 2**63))  # documented domain: 0 <= v < 2**63
    got = bit_length(np.array(vals, dtype=np.int64))
    assert as_list(got) == [63] * len(vals)


ISQRT_SPECIAL = sorted(
    {0, 1, 2, 3, 4, 2**62 - 1}
    | {r * r for r in (2**31 - 1, 2**31 - 2, 2**26, 2**26 + 1, 3037000499 // 2)}
    | {r * r - 1 for r in (2**31 - 1, 2**26, 94906265, 94906266, 2**27 + 12345)}
)


def test_isqrt_special_values():
    got = isqrt(np.array(ISQRT_SPECIAL, dtype=np.int64))
    assert as_list(got) == [math.isqrt(v) for v in ISQRT_SPECIAL]


ROOT = st.integers(0, 2**31 - 1)


@SETTINGS
@given(st.lists(st.one_of(st.integers(0, 2**62 - 1),
                          ROOT.map(lambda r: r * r),
                          ROOT.filter(lambda r: r > 0).map(lambda r: r * r - 1),
                          ROOT.map(lambda r: r * r + 1)),
                min_size=1, max_size=50))
def test_isqrt_random(vals):
    vals = [v for v in vals if v < 2**62]
    got = isqrt(np.array(vals, dtype=np.int64))
    assert as_list(got) == [math.isqrt(v) for v in vals]


# --------------------------------------------------------------------------
# Scaled

BITS = st.integers(8, 30)  # PipelineConfig allows coef_bits in 8..30


def mant_strategy(bits):
    lo, hi = 1 << (bits - 1), (1 << bits) - 1
    return st.one_of(st.integers(lo, hi), st.sampled_from([lo, lo + 1, hi - 1, hi]))


@st.composite
def scaled_case(draw, n_operands=1, exp_lo=-60, exp_hi=30, max_size=16):
    """bits and ``n_operands`` normalised operands of one shape."""
    bits = draw(BITS)
    size = draw(st.integers(1, max_size))
    ops = []
    for _ in range(n_operands):
        m = draw(st.lists(mant_strategy(bits), min_size=size, max_size=size))
        e = draw(st.lists(st.integers(exp_lo, exp_hi), min_size=size, max_size=size))
        ops.append(Scaled(np.array(m, dtype=np.int64), np.array(e, dtype=np.int64), bits))
    return bits, ops


def scaled_values(s: Scaled) -> list[Fraction]:
    return [value(m, e) for m, e in zip(as_list(s.mant), as_list(s.exp), strict=True)]


def assert_normalised(s: Scaled):
    for m, e in zip(as_list(s.mant), as_list(s.exp), strict=True):
        if m == 0:
            assert e == 0
        else:
            assert 1 << (s.bits - 1) <= m < 1 << s.bits


@SETTINGS
@given(BITS, st.lists(st.tuples(
    st.one_of(st.integers(0, 2**62 - 1), st.integers(0, 2**40), st.integers(0, 300),
              st.integers(1, 61).map(lambda k: (1 << k) - 1),
              st.integers(1, 61).map(lambda k: 1 << k),
              st.integers(2, 61).map(lambda k: (3 << (k - 1)) - 1)),
    st.integers(-80, 40)), min_size=1, max_size=30))
def test_from_int_normalises_and_rounds_half_up(bits, pairs):
    v = np.array([p[0] for p in pairs], dtype=np.int64)
    sc = np.array([p[1] for p in pairs], dtype=np.int64)
    s = Scaled.from_int(v, sc, bits)
    assert_normalised(s)
    want = [ref_sig_round(Fraction(a) * Fraction(2) ** b, bits) for a, b in pairs]
    assert list(zip(as_list(s.mant), as_list(s.exp), strict=True)) == want


def test_from_int_hand_examples():
    # 4-bit mantissas
    s = Scaled.from_int(np.array([0, 1, 15, 16, 17, 23, 24, 31, 255]), 0, 4)
    # 1 -> 8*2**-3; 15 exact; 16 -> 8*2**1; 17 = 8.5*2 -> 9*2 (tie up); 23 = 11.5*2
    # -> 12*2; 24 -> 12*2; 31 = 15.5*2 -> 16*2 = 8*2**2 (carry); 255 -> 16*16 = 8*2**5
    assert as_list(s.mant) == [0, 8, 15, 8, 9, 12, 12, 8, 8]
    assert as_list(s.exp) == [0, -3, 0, 1, 1, 1, 1, 2, 5]
    with pytest.raises(ValueError):
        Scaled.from_int(np.array([3, -1]), 0, 8)


# Error bounds of the arithmetic, derived from how each op rounds. Throughout, b
# is ``bits``, X the exact result, r the returned value, "ulp" the weight of the
# result mantissa's LSB, and an input mantissa m lies in [2**(b-1), 2**b).
#
# * mul: the exact product P = ma*mb (< 2**(2b), no error yet) is rounded once,
#   half up, to b bits by from_int: correctly rounded, |r - X| <= ulp/2 and, as
#   X >= 2**(b-1) ulp, |r - X| <= 2**-b * X.
#
# * recip, div when ma >= mb, sqrt when its floor root has b+1 bits: an integer
#   q = floor(Q) of an exact Q with b+1 bits (q in [2**b, 2**(b+1))) is rounded
#   half up by one bit. If q is even, r = q and 0 <= Q - r < 1 = ulp/2; if q is
#   odd, r = q + 1 and 0 < r - Q <= 1 = ulp/2 (floor and round-up compensate).
#   So |r - X| <= ulp/2 <= 2**-b * X, and r is exactly the half-up rounding of X
#   to b bits (an exact tie needs Q an odd integer, which rounds up).
#   (recip's q = 2**(b+1) for m = 2**(b-1) is exact.)
#
# * div when ma < mb: q = floor(ma * 2**b / mb) is already in [2**(b-1), 2**b),
#   so from_int does not shift and r = floor(X): 0 <= X - r < ulp, hence
#   |r - X| < 2**-(b-1) * X. Not correctly rounded (the class docstring's "to
#   nearest" does not hold here), but within one ulp.
#
# * sqrt: m = mant << odd << k with k = b + (b & 1) and e = exp - odd - k even.
#   For odd b, k = b + 1 and m >= 2**(2b), so isqrt(m) >= 2**b: the half-ulp
#   case. For even b, k = b and m >= 2**(2b) exactly when odd == 1 (mant << 1
#   >= 2**b); for an even exponent isqrt(m) < 2**b has b bits and r = floor(X):
#   0 <= X - r < ulp, |r - X| < 2**-(b-1) * X.


def check_half_ulp(r: Fraction, x: Fraction, bits: int):
    assert abs(r - x) <= x / 2**bits


def check_floor_ulp(rm: int, re: int, x: Fraction):
    r = value(rm, re)
    assert r <= x < r + Fraction(2) ** re


@SETTINGS
@given(scaled_case(n_operands=2))
def test_mul_is_correctly_rounded(case):
    bits, (a, b) = case
    p = a.mul(b)
    assert_normalised(p)
    for (rm, re), xa, xb in zip(zip(as_list(p.mant), as_list(p.exp), strict=True),
                               scaled_values(a), scaled_values(b), strict=True):
        x = xa * xb
        assert (rm, re) == ref_sig_round(x, bits)
        check_half_ulp(value(rm, re), x, bits)


@SETTINGS
@given(scaled_case())
def test_recip_within_half_ulp(case):
    bits, (a,) = case
    r = a.recip()
    assert_normalised(r)
    for rm, re, xa in zip(as_list(r.mant), as_list(r.exp), scaled_values(a), strict=True):
        x = 1 / xa
        check_half_ulp(value(rm, re), x, bits)
        assert (rm, re) == ref_sig_round(x, bits)  # derived above: correctly rounded


@SETTINGS
@given(scaled_case(n_operands=2))
def test_div_within_one_ulp(case):
    bits, (a, b) = case
    q = a.div(b)
    assert_normalised(q)
    for rm, re, ma, mb, xa, xb in zip(as_list(q.mant), as_list(q.exp), as_list(a.mant),
                                      as_list(b.mant), scaled_values(a), scaled_values(b),
                                      strict=True):
        x = xa / xb
        assert abs(value(rm, re) - x) < x / 2 ** (bits - 1)  # the overall one-ulp bound
        if ma >= mb:
            check_half_ulp(value(rm, re), x, bits)
            assert (rm, re) == ref_sig_round(x, bits)
        else:
            check_floor_ulp(rm, re, x)


@SETTINGS
@given(scaled_case(exp_lo=-70, exp_hi=40))
def test_sqrt_within_one_ulp(case):
    bits, (a,) = case
    r = a.sqrt()
    assert_normalised(r)
    lo1, hi1 = (1 - Fraction(1, 2 ** (bits - 1))) ** 2, (1 + Fraction(1, 2 ** (bits - 1))) ** 2
    loh, hih = (1 - Fraction(1, 2**bits)) ** 2, (1 + Fraction(1, 2**bits)) ** 2
    for rm, re, ea, xa in zip(as_list(r.mant), as_list(r.exp), as_list(a.exp),
                              scaled_values(a), strict=True):
        rv = value(rm, re)
        # |r - sqrt(xa)| < 2**-(b-1) sqrt(xa)  <=>  (1-d)**2 xa < r**2 < (1+d)**2 xa
        assert lo1 * xa < rv * rv < hi1 * xa
        if bits % 2 == 1 or ea % 2 == 1:
            assert loh * xa <= rv * rv <= hih * xa  # half-ulp case
        else:
            # floor case: r <= sqrt(xa) < r + ulp
            assert rv * rv <= xa < (rv + Fraction(2) ** re) ** 2


def test_zero_handling():
    z = Scaled.zeros((3,), 16)
    one = Scaled.from_int(np.array([1, 1, 1]), 0, 16)
    for s in (z.recip(), one.div(z), z.div(one), z.sqrt(), z.mul(one)):
        assert as_list(s.mant) == [0, 0, 0]
        assert as_list(s.exp) == [0, 0, 0]


def test_arithmetic_hand_examples():
    b = 4
    three = Scaled.from_int(np.array([3]), 0, b)  # 12 * 2**-2
    one = Scaled.from_int(np.array([1]), 0, b)  # 8 * 2**-3
    # 1/3 = 10.67 * 2**-5 -> 11 * 2**-5 (recip is correctly rounded)
    assert (as_list(three.recip().mant), as_list(three.recip().exp)) == ([11], [-5])
    # 1 / 3 by div: ma < mb, floor: 10 * 2**-5
    d = one.div(three)
    assert (as_list(d.mant), as_list(d.exp)) == ([10], [-5])
    # 3 * 3 = 9 exact
    m = three.mul(three)
    assert m.to_float().tolist() == [9.0]
    # sqrt(4) = 2 exact, sqrt(2) = 1.414 -> 11 * 2**-3 = 1.375 (floor case, even b)
    four = Scaled.from_int(np.array([4, 2]), 0, b)
    s = four.sqrt()
    assert s.to_float().tolist() == [2.0, 1.375]


@st.composite
def to_fixed_case(draw):
    bits = draw(BITS)
    frac = draw(st.integers(0, 40))
    size = draw(st.integers(1, 16))
    m = draw(st.lists(st.one_of(mant_strategy(bits), st.just(0)), min_size=size, max_size=size))
    # s = exp + frac in [-80, 62 - bits]: left shifts stay below 2**62
    e = draw(st.lists(st.integers(-80 - frac, 62 - bits - frac), min_size=size, max_size=size))
    e = [0 if mm == 0 else ee for mm, ee in zip(m, e, strict=True)]
    return bits, frac, Scaled(np.array(m, dtype=np.int64), np.array(e, dtype=np.int64), bits)


@SETTINGS
@given(to_fixed_case(), st.sampled_from(ROUNDINGS))
def test_to_fixed_matches_exact_rounding(case, rounding):
    bits, frac, s = case
    got = s.to_fixed(frac, rounding)
    want = [ref_round(x * 2**frac, rounding) for x in scaled_values(s)]
    assert as_list(got) == want


@SETTINGS
@given(to_fixed_case())
def test_to_fixed_default_is_half_up(case):
    bits, frac, s = case
    want = [ref_round(x * 2**frac, Rounding.HALF_UP) for x in scaled_values(s)]
    assert as_list(s.to_fixed(frac)) == want


@st.composite
def scale_fixed_case(draw):
    bits = draw(BITS)
    size = draw(st.integers(1, 12))
    lanes = draw(st.integers(1, 4))
    vbits = 61 - bits  # |v * mant| < 2**61
    m = draw(st.lists(st.one_of(mant_strategy(bits), st.just(0)), min_size=size, max_size=size))
    # exponents <= 0, as in every use in the pipeline
    e = draw(st.lists(st.integers(-62, 0), min_size=size, max_size=size))
    vmag = 2 ** (vbits - 3) - 1
    v = draw(st.lists(st.lists(st.integers(-vmag, vmag), min_size=lanes, max_size=lanes),
                      min_size=size, max_size=size))
    e = [0 if mm == 0 else ee for mm, ee in zip(m, e, strict=True)]
    return bits, Scaled(np.array(m, dtype=np.int64), np.array(e, dtype=np.int64), bits), v


@SETTINGS
@given(scale_fixed_case(), st.sampled_from(ROUNDINGS))
def test_scale_fixed_matches_exact_rounding(case, rounding):
    bits, s, v = case
    # per-row scalars applied to lane vectors, as the pipeline does
    got = s[..., None].scale_fixed(np.array(v, dtype=np.int64), rounding)
    want = [[ref_round(x * a, rounding) for a in row]
            for x, row in zip(scaled_values(s), v, strict=True)]
    assert got.tolist() == want
    # and element-wise, default rounding half up
    flat = s.scale_fixed(np.array([row[0] for row in v], dtype=np.int64))
    assert as_list(flat) == [ref_round(x * row[0], Rounding.HALF_UP)
                             for x, row in zip(scaled_values(s), v, strict=True)]


def test_scale_fixed_counts_exponents_above_zero_as_zero():
    # the logic has no left shifter: 3 * 2**2 scales like 3 * 2**0
    s = Scaled(np.array([3, 3]), np.array([2, 0]), 8)
    assert as_list(s.scale_fixed(np.array([5, 5]))) == [15, 15]


def test_scale_fixed_ties():
    # 0.5 * 3 = 1.5, 0.5 * -3 = -1.5, 0.75 * 2 = 1.5 (b = 8)
    s = Scaled(np.array([128, 128, 192]), np.array([-8, -8, -8]), 8)
    v = np.array([3, -3, 2])
    assert as_list(s.scale_fixed(v)) == [2, -1, 2]
    assert as_list(s.scale_fixed(v, Rounding.CONVERGENT)) == [2, -2, 2]
    assert as_list(s.scale_fixed(v, Rounding.TRUNCATE)) == [1, -2, 1]


@SETTINGS
@given(BITS.flatmap(lambda b: st.tuples(st.just(b), st.lists(st.tuples(
    st.one_of(mant_strategy(b), st.just(0)), st.integers(-(b - 1) - 4, -(b - 1) + 4)),
    min_size=1, max_size=20))))
def test_minimum_one(case):
    bits, pairs = case
    one_exp = -(bits - 1)
    pairs = [(m, 0 if m == 0 else e) for m, e in pairs]
    pairs += [(1 << (bits - 1), one_exp), ((1 << (bits - 1)) + 1, one_exp),
              ((1 << bits) - 1, one_exp - 1), (1 << (bits - 1), one_exp + 1), (0, 0)]
    s = Scaled(np.array([p[0] for p in pairs], dtype=np.int64),
               np.array([p[1] for p in pairs], dtype=np.int64), bits)
    c = s.minimum_one()
    for (m, e), cm, ce in zip(pairs, as_list(c.mant), as_list(c.exp), strict=True):
        if value(m, e) > 1:
            assert (cm, ce) == (1 << (bits - 1), one_exp)  # exactly one, normalised
        else:
            assert (cm, ce) == (m, e)  # unchanged, representation included
