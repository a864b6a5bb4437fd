"""Fixed-point formats and bit-true integer arithmetic on numpy ``int64`` arrays.

This module is the one home of the pipeline's number formats. The golden model
uses it directly; the Amaranth helpers of :mod:`arcshade.hdl` take the same
:class:`FixedFormat`, :class:`Rounding` and :class:`Overflow` objects, so the
two sides cannot drift apart.

Two kinds of word are used by the pipeline:

* :class:`FixedFormat` -- a two's-complement (or unsigned) word with
  ``int_bits`` integer bits and ``frac_bits`` fraction bits, the sign bit not
  counted in ``int_bits``. An integer ``v`` stands for ``v * 2**-frac_bits``.
* :class:`Scaled` -- an unsigned mantissa of ``bits`` significant bits and a
  per-element binary exponent, ``value = mant * 2**exp``. The pipeline uses it
  for quantities whose magnitude spans many octaves (the recurrence
  coefficient ``k`` of a long span is below ``2**-40``): one leading-zero count
  and one barrel shift in hardware, and the relative precision stays
  ``2**-bits`` at every magnitude.

Every function works array-at-a-time on ``int64`` arrays of any shape and never
silently overflows: the caller guarantees the documented input ranges, and
:func:`check_width` refuses configurations whose intermediates exceed 63 bits.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

__all__ = [
    "Rounding",
    "Overflow",
    "FixedFormat",
    "WidthError",
    "check_width",
    "shift_round",
    "bit_length",
    "isqrt",
    "Scaled",
]

INT64_BITS = 63  # magnitude bits of a signed int64


class Rounding(enum.StrEnum):
    """How discarded low bits are rounded.

    ``truncate`` drops them (floor: towards minus infinity, as a hardware
    right shift does); ``half_up`` adds half an LSB first (ties towards plus
    infinity); ``convergent`` rounds ties to the even neighbour.
    """

    TRUNCATE = "truncate"
    HALF_UP = "half_up"
    CONVERGENT = "convergent"


class Overflow(enum.StrEnum):
    """What happens to a value outside a format's range: ``wrap`` keeps the low
    bits (two's complement), ``saturate`` clamps to the nearest end."""

    WRAP = "wrap"
    SATURATE = "saturate"


class WidthError(ValueError):
    """A configuration needs an intermediate word wider than int64 holds."""


def check_width(bits: int, what: str) -> None:
    """Refuse an intermediate of ``bits`` magnitude bits (sign excluded)."""
    if bits > INT64_BITS:
        raise WidthError(
            f"{what} needs {bits} magnitude bits, more than the 63 an int64 holds; "
            "narrow the word lengths"
        )


def shift_round(v, shift, rounding: Rounding = Rounding.HALF_UP) -> np.ndarray:
    """``v * 2**-shift`` rounded to an integer.

    Parameters
    ----------
    v : int64 array, any shape
    shift : int or int64 array broadcastable to ``v``, ``0 <= shift <= 62``
    rounding : Rounding

    Returns
    -------
    int64 array of the broadcast shape. ``shift == 0`` returns ``v`` unchanged.
    The caller keeps ``|v| < 2**62`` so that the rounding offset cannot
    overflow.
    """
    v = np.asarray(v, dtype=np.int64)
    s = np.asarray(shift, dtype=np.int64)
    if rounding is Rounding.TRUNCATE:
        return v >> s
    # 1 << (s - 1) is 0 for s == 0, so the same expression covers no shift
    half = np.where(s > 0, np.left_shift(np.int64(1), np.maximum(s - 1, 0)), 0)
    if rounding is Rounding.HALF_UP:
        return (v + half) >> s
    q = v >> s
    r = v - (q << s)
    up = (r > half) | ((r == half) & (s > 0) & ((q & 1) == 1))
    return q + up


def bit_length(v) -> np.ndarray:
    """Number of bits of ``v`` (``0`` for ``0``), for ``0 <= v < 2**63``.

    The float estimate can be one off for values above ``2**53``; the two
    integer checks correct it.
    """
    v = np.asarray(v, dtype=np.int64)
    _, e = np.frexp(v.astype(np.float64))
    # float(v) may round up to 2**63 for v near the top: no int64 has 64 bits
    e = np.minimum(e.astype(np.int64), 63)
    e = np.where((e > 0) & ((v >> np.clip(e - 1, 0, 62)) == 0), e - 1, e)
    e = np.where((e < 63) & ((v >> np.clip(e, 0, 62)) != 0), e + 1, e)
    return np.where(v == 0, 0, e)


def isqrt(v) -> np.ndarray:
    """``floor(sqrt(v))`` exactly, for ``0 <= v < 2**62`` (the digit-by-digit
    square root of hardware gives exactly this)."""
    v = np.asarray(v, dtype=np.int64)
    r = np.floor(np.sqrt(v.astype(np.float64))).astype(np.int64)
    r = np.where(r * r > v, r - 1, r)
    r = np.where((r + 1) * (r + 1) <= v, r + 1, r)
    return r


@dataclass(frozen=True)
class FixedFormat:
    """A fixed-point word: ``signed``, ``int_bits`` (sign excluded) and
    ``frac_bits``.

    ``FixedFormat(True, 1, 15)`` is the 17-bit signed word holding
    ``[-2, 2 - 2**-15]`` in steps of ``2**-15``.
    """

    signed: bool
    int_bits: int
    frac_bits: int

    def __post_init__(self):
        if self.int_bits < 0 or self.frac_bits < 0:
            raise ValueError(f"format {self}: bit counts must not be negative")
        if self.int_bits + self.frac_bits == 0:
            raise ValueError(f"format {self}: a word needs at least one bit")
        check_width(self.int_bits + self.frac_bits, f"format {self.name}")

    @property
    def width(self) -> int:
        """Total bits, sign included."""
        return self.int_bits + self.frac_bits + int(self.signed)

    @property
    def name(self) -> str:
        return f"{'s' if self.signed else 'u'}fix{self.width}.{self.frac_bits}"

    @property
    def min_int(self) -> int:
        return -(1 << (self.int_bits + self.frac_bits)) if self.signed else 0

    @property
    def max_int(self) -> int:
        return (1 << (self.int_bits + self.frac_bits)) - 1

    @property
    def lsb(self) -> float:
        return 2.0**-self.frac_bits

    def fit(self, v, overflow: Overflow = Overflow.SATURATE) -> np.ndarray:
        """Bring integers into this format's range by wrapping or saturating."""
        v = np.asarray(v, dtype=np.int64)
        if overflow is Overflow.SATURATE:
            return np.clip(v, self.min_int, self.max_int)
        if self.width >= 64:
            return v  # int64 is itself the 64-bit two's-complement word
        mask = (1 << self.width) - 1
        w = v & mask
        if self.signed:
            # sign-extend: set every bit above the word (no int64 overflow)
            w = np.where(w > self.max_int, w | np.int64(-(1 << self.width)), w)
        return w

    def overflows(self, v) -> np.ndarray:
        """Boolean mask of integers outside this format's range."""
        v = np.asarray(v, dtype=np.int64)
        return (v < self.min_int) | (v > self.max_int)

    def quantise(
        self,
        x,
        rounding: Rounding = Rounding.HALF_UP,
        overflow: Overflow = Overflow.SATURATE,
    ) -> np.ndarray:
        """Float array to integers of this format."""
        y = np.asarray(x, dtype=np.float64) * 2.0**self.frac_bits
        fl = np.floor(y)
        with np.errstate(invalid="ignore"):  # inf - inf: the clip below decides
            if rounding is Rounding.TRUNCATE:
                q = fl
            elif rounding is Rounding.HALF_UP:
                q = fl + (y - fl >= 0.5)  # y - floor(y) is exact; y + 0.5 may round
            else:
                q = np.rint(y)  # IEEE round-half-even
        # 2**63 - 1024 is the largest float64 below 2**63: beyond it (and at
        # the other end) convert through the int64 limits, exactly
        big = 2.0**63 - 1024
        out = np.clip(q, -big, big).astype(np.int64)
        out = np.where(q > big, np.iinfo(np.int64).max, out)
        out = np.where(q < -big, np.iinfo(np.int64).min, out)
        return self.fit(out, overflow)

    def to_float(self, v) -> np.ndarray:
        return np.asarray(v, dtype=np.float64) * self.lsb


@dataclass(frozen=True)
class Scaled:
    """Non-negative values ``mant * 2**exp`` with ``bits``-bit mantissas.

    ``mant`` is normalised (``2**(bits-1) <= mant < 2**bits``) or zero;
    ``mant`` and ``exp`` are int64 arrays of one shape. ``from_int``, ``mul``
    and ``recip`` round their exact result once, to nearest (ties up), as the
    hardware does after its leading-zero count; ``div`` and ``sqrt`` round a
    floor quotient or root of at least ``bits`` bits, so they are within one
    unit in the last place (and exact when that floor is).
    """

    mant: np.ndarray
    exp: np.ndarray
    bits: int

    # -- construction ---------------------------------------------------------
    @classmethod
    def from_int(cls, v, scale, bits: int) -> Scaled:
        """Normalise integers ``v >= 0`` standing for ``v * 2**scale``."""
        v = np.asarray(v, dtype=np.int64)
        if np.any(v < 0):
            raise ValueError("Scaled values are non-negative")
        scale = np.broadcast_to(np.asarray(scale, dtype=np.int64), v.shape)
        sh = bit_length(v) - bits
        right = np.maximum(sh, 0)
        m = np.where(sh > 0, shift_round(v, right), v << np.maximum(-sh, 0))
        # rounding up may carry into bit ``bits``: renormalise once
        carry = m >> bits
        m = m >> carry
        e = scale + sh + carry
        e = np.where(m == 0, 0, e)
        return cls(m, e, bits)

    @classmethod
    def from_float(cls, x, bits: int) -> Scaled:
        """Round floats ``x >= 0`` to the nearest ``bits``-bit mantissa."""
        x = np.asarray(x, dtype=np.float64)
        _, e = np.frexp(x)
        e = e.astype(np.int64) - bits
        m = np.floor(np.ldexp(x, -e) + 0.5).astype(np.int64)
        return cls.from_int(m, e, bits)

    # -- arithmetic -----------------------------------------------------------
    def mul(self, other: Scaled) -> Scaled:
        """Product, one rounding."""
        return Scaled.from_int(self.mant * other.mant, self.exp + other.exp, self.bits)

    def times_pow2(self, n: int) -> Scaled:
        return Scaled(self.mant, np.where(self.mant == 0, 0, self.exp + n), self.bits)

    def recip(self) -> Scaled:
        """``1 / self``: ``floor(2**(2 bits) / mant)`` by a divider, then one
        rounding. Zero maps to zero (the callers guard their zero cases)."""
        m = np.where(self.mant == 0, 1, self.mant)
        q = (np.int64(1) << (2 * self.bits)) // m
        r = Scaled.from_int(q, -2 * self.bits - self.exp, self.bits)
        return r.where(self.mant != 0, Scaled.zeros(self.mant.shape, self.bits))

    def div(self, other: Scaled) -> Scaled:
        """``self / other``: ``floor(mant_a * 2**bits / mant_b)``, then one
        rounding. Division by zero gives zero."""
        m = np.where(other.mant == 0, 1, other.mant)
        q = (self.mant << self.bits) // m
        r = Scaled.from_int(q, self.exp - other.exp - self.bits, self.bits)
        return r.where(other.mant != 0, Scaled.zeros(self.mant.shape, self.bits))

    def sqrt(self) -> Scaled:
        """``floor`` square root of the mantissa brought to an even exponent
        and ``2 bits`` significant bits, then one rounding."""
        odd = self.exp & 1
        k = self.bits + (self.bits & 1)  # even extra shift
        m = (self.mant << odd) << k
        e = self.exp - odd - k
        return Scaled.from_int(isqrt(m), e >> 1, self.bits)

    def one_minus_quarter(self) -> Scaled:
        """``1 - self/4`` for ``self <= 4``, through a ``bits+2``-fraction-bit
        word (exact for the mantissa bits that land above the LSB)."""
        f = self.bits + 2
        q = self.times_pow2(-2).to_fixed(f)
        return Scaled.from_int(np.maximum((np.int64(1) << f) - q, 0), -f, self.bits)

    # -- conversion -----------------------------------------------------------
    def to_fixed(self, frac_bits: int, rounding: Rounding = Rounding.HALF_UP) -> np.ndarray:
        """Round to an integer with ``frac_bits`` fraction bits."""
        s = self.exp + frac_bits
        left = np.clip(s, 0, 62)
        right = np.clip(-s, 0, 62)
        return np.where(s >= 0, self.mant << left, shift_round(self.mant, right, rounding))

    def scale_fixed(self, v, rounding: Rounding = Rounding.HALF_UP) -> np.ndarray:
        """``v * self`` for signed fixed-point ``v``, result in ``v``'s format.

        ``self`` broadcasts against ``v`` (pass ``self[..., None]`` for per-row
        scalars applied to lane vectors). The exponent is at most zero for
        every use in the pipeline (values below ``2**bits``); an exponent
        above zero counts as zero, so the logic needs no left shifter.
        """
        v = np.asarray(v, dtype=np.int64)
        return shift_round(v * self.mant, np.clip(-self.exp, 0, 62), rounding)

    def to_float(self) -> np.ndarray:
        return np.ldexp(self.mant.astype(np.float64), self.exp.astype(np.int64))

    # -- array plumbing -------------------------------------------------------
    @classmethod
    def zeros(cls, shape, bits: int) -> Scaled:
        z = np.zeros(shape, dtype=np.int64)
        return cls(z, z.copy(), bits)

    def where(self, cond, other: Scaled) -> Scaled:
        return Scaled(
            np.where(cond, self.mant, other.mant), np.where(cond, self.exp, other.exp), self.bits
        )

    def __getitem__(self, idx) -> Scaled:
        return Scaled(self.mant[idx], self.exp[idx], self.bits)

    def minimum_one(self) -> Scaled:
        """``min(self, 1)``."""
        one_exp = -(self.bits - 1)
        above = (self.mant != 0) & (
            (self.exp > one_exp) | ((self.exp == one_exp) & (self.mant > (1 << (self.bits - 1))))
        )
        return Scaled(
            np.where(above, np.int64(1) << (self.bits - 1), self.mant),
            np.where(above, one_exp, self.exp),
            self.bits,
        )
