"""Scaled words in Amaranth: :class:`arcshade.model.fixed.Scaled`, in logic.

Each function builds the combinational logic of the model operation of the
same name and gives the same integers: a leading-one detector and barrel
shifters for the normalisation, dividers and a digit-by-digit square root for
the reciprocal, quotient and root. The model's docstrings state the rounding.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from amaranth.hdl import Const, Module, Mux, Value, signed, unsigned
from arcshade.model.fixed import Rounding

from .divider import divmod_unsigned
from .fixed import WORD_BITS, node, shift_left, shift_round

__all__ = ["EXP_BITS", "SValue", "bit_length", "isqrt", "clamp"]

#: width of a scaled word's exponent (values from 2**-256 to 2**255)
EXP_BITS = 10
def bit_length(m: Module, v: Value) -> Value:
    """Bits of unsigned ``v``: the position of its leading one, plus one
    (a leading-one detector, as a tree of depth log2 of the width)."""
    v = Value.cast(v).as_unsigned()
    if len(v) == 1:
        return v
    half = 1 << ((len(v) - 1).bit_length() - 1)  # the largest power of 2 below len(v)
    hi, lo = v[half:], v[:half]
    return node(m, Mux(hi != 0, bit_length(m, hi) + half, bit_length(m, lo)))


def isqrt(m: Module, v: Value) -> Value:
    """``floor(sqrt(v))`` of unsigned ``v``, two bits per stage."""
    v = Value.cast(v).as_unsigned()
    width = len(v) + (len(v) & 1)
    half = width // 2
    rem = Const(0, half + 2)
    root = Const(0, half)
    for i in reversed(range(0, width, 2)):
        rem = ((rem << 2) | v[i : i + 2])[: half + 2]
        trial = ((root << 2) | 1)[: half + 2]
        # its sign is the comparison too; the words keep their whole widths,
        # which a node's cap at WORD_BITS would cut in a root of over 124 bits
        diff = node(m, rem - trial, signed(half + 3))
        ge = node(m, ~diff[-1])
        rem = node(m, Mux(ge, diff, rem)[: half + 2], unsigned(half + 2))
        root = node(m, ((root << 1) | ge)[:half], unsigned(half))
    return root


def _lengths(op, bits: int) -> set:
    """The bit lengths of ``op(a, b)`` over normalised ``bits``-bit
    mantissas, from its extremes (``op`` is monotone in each operand)."""
    ends = (1 << (bits - 1), (1 << bits) - 1)
    return {op(a, b).bit_length() for a in ends for b in ends}


def clamp(v: Value, lo: int, hi: int) -> Value:
    return Mux(v < lo, lo, Mux(v > hi, hi, v))


@dataclass(frozen=True)
class SValue:
    """A scaled word: unsigned ``mant`` of ``bits`` bits, signed ``exp``."""

    mant: Value
    exp: Value
    bits: int

    @classmethod
    def from_int(cls, m: Module, v, scale, bits: int) -> SValue:
        v = node(m, Value.cast(v).as_unsigned())
        # unsigned minus signed: an exact signed difference
        sh = bit_length(m, v) - Const(bits, signed(bits.bit_length() + 1))
        right = clamp(sh, 0, 62)[:6]
        left = clamp(-sh, 0, bits)[: bits.bit_length()]
        sh = node(m, sh)
        r = node(m, Mux(sh > 0, shift_round(v, right, Rounding.HALF_UP)[: bits + 1],
                        shift_left(v, left, bits + 1)))
        carry = r[bits]
        mant = node(m, Mux(carry, r >> 1, r)[:bits])
        e = (Value.cast(scale) + sh + carry).as_signed()
        return cls(mant, node(m, Mux(mant == 0, 0, e)[:EXP_BITS].as_signed()), bits)

    @classmethod
    def from_int_of_length(cls, m: Module, v, scale, bits: int, lengths) -> SValue:
        """:meth:`from_int` of ``v`` whose bit length is one of ``lengths``
        (at most two, adjacent) or which is zero: what the product, quotient,
        reciprocal and root of normalised mantissas give. Where ``from_int``
        finds the leading one over the whole word and shifts by any amount,
        one bit selects between two constant shifts, with the same rounding
        (half up). Any other ``v`` gives a meaningless word: the callers
        zero those cases, as the model does."""
        lo, hi = min(lengths), max(lengths)
        if hi - lo > 1:
            return cls.from_int(m, v, scale, bits)
        v = node(m, Value.cast(v).as_unsigned())
        top = v[hi - 1] if hi > lo and hi <= len(v) else Const(0)
        sh = lo - bits  # the shift at the lower length, one more at the higher

        def halved(s):  # floor(v * 2**(1 - s)): rounded half up by the + 1 below
            return v >> (s - 1) if s >= 1 else v << (1 - s)

        r = node(m, ((Mux(top, halved(sh + 1), halved(sh)) + 1) >> 1)[: bits + 1])
        carry = r[bits]  # rounding up carried into a new bit: renormalise once
        mant = node(m, Mux(carry, r >> 1, r)[:bits])
        e = (Value.cast(scale) + Mux(top, sh + 1, sh) + carry).as_signed()
        return cls(mant, node(m, Mux(mant == 0, 0, e)[:EXP_BITS].as_signed()), bits)

    @classmethod
    def const(cls, mant: int, exp: int, bits: int) -> SValue:
        return cls(Const(mant, bits), Const(exp, signed(EXP_BITS)), bits)

    def _zero_where(self, cond) -> SValue:
        return SValue(Mux(cond, 0, self.mant)[: self.bits],
                      Mux(cond, 0, self.exp)[:EXP_BITS].as_signed(), self.bits)

    def mul(self, m: Module, other: SValue) -> SValue:
        b = self.bits
        return SValue.from_int_of_length(m, self.mant * other.mant, self.exp + other.exp, b,
                                         _lengths(lambda x, y: x * y, b))

    def times_pow2(self, n: int) -> SValue:
        return SValue(self.mant, Mux(self.mant == 0, 0, self.exp + n)[:EXP_BITS].as_signed(),
                      self.bits)

    def recip(self, m: Module) -> SValue:
        b = self.bits
        q, _ = divmod_unsigned(m, Const(1 << (2 * b), 2 * b + 1),
                               Mux(self.mant == 0, 1, self.mant))
        return SValue.from_int_of_length(
            m, q, -2 * b - self.exp, b, _lengths(lambda x, _: (1 << (2 * b)) // x, b),
        )._zero_where(self.mant == 0)

    def div(self, m: Module, other: SValue) -> SValue:
        b = self.bits
        q, _ = divmod_unsigned(m, self.mant << b, Mux(other.mant == 0, 1, other.mant))
        return SValue.from_int_of_length(
            m, q, self.exp - other.exp - b, b, _lengths(lambda x, y: (x << b) // y, b),
        )._zero_where(other.mant == 0)

    def sqrt(self, m: Module) -> SValue:
        b = self.bits
        odd = self.exp[0]
        k = b + (b & 1)
        v = node(m, ((self.mant << odd) << k)[: 2 * b + 2])
        e = self.exp - odd - k
        # the root of the least and the greatest mantissa, at either parity
        lengths = {math.isqrt(x << k).bit_length()
                   for x in (1 << (b - 1), (1 << b) - 1, 1 << b, (1 << (b + 1)) - 2)}
        return SValue.from_int_of_length(m, isqrt(m, v), e >> 1, b, lengths)

    def one_minus_quarter(self, m: Module) -> SValue:
        f = self.bits + 2
        # a normalised mantissa with exp >= 4 - bits is a value of at least 8,
        # whose result is 0; below that, q < 8 * 2**f fits f + 3 bits
        over = (self.mant != 0) & (self.exp >= 4 - self.bits)
        q = node(m, self.times_pow2(-2).to_fixed(f, width=f + 3))
        r = node(m, Const(1 << f, f + 2) - q)
        r = Mux(over | (r.as_signed() < 0), 0, r)[: f + 1]
        return SValue.from_int(m, r, -f, self.bits)

    def to_fixed(self, frac: int, rounding: Rounding = Rounding.HALF_UP,
                 width: int = WORD_BITS) -> Value:
        """Rounded to ``frac`` fraction bits; ``width`` bits are enough for
        the value (the caller's bound; wider values wrap, as in int64)."""
        s = self.exp + frac
        left = clamp(s, 0, 62)[:6]
        right = clamp(-s, 0, 62)[:6]
        return Mux(s >= 0, shift_left(self.mant, left, width),
                   shift_round(self.mant, right, rounding)[:width])

    def scale_fixed(self, v, rounding: Rounding = Rounding.HALF_UP, m: Module | None = None):
        """``v * self`` for signed ``v``, result in ``v``'s format (with ``m``,
        the product is a signal of its own: shared subexpressions stay
        shared)."""
        p = Value.cast(v).as_signed() * self.mant
        if m is not None:
            p = node(m, p)
        # exponents above zero count as zero, as in the model
        return shift_round(p, clamp(-self.exp, 0, 62)[:6], rounding)

    def minimum_one(self) -> SValue:
        b = self.bits
        one_exp = -(b - 1)
        above = (self.mant != 0) & ((self.exp > one_exp) |
                                     ((self.exp == one_exp) & (self.mant > (1 << (b - 1)))))
        return SValue(Mux(above, 1 << (b - 1), self.mant)[:b],
                      Mux(above, one_exp, self.exp)[:EXP_BITS].as_signed(), b)

    def is_above_one(self) -> Value:
        """``self > 1`` (the arcs that ``minimum_one`` clamps)."""
        b = self.bits
        one_exp = -(b - 1)
        return (self.mant != 0) & ((self.exp > one_exp) |
                                   ((self.exp == one_exp) & (self.mant > (1 << (b - 1)))))
