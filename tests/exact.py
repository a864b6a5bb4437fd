"""Exact references shared by the tests: rational arithmetic written from
each operation's documented definition, independent of the model's numpy."""

from __future__ import annotations

import math
from fractions import Fraction

from arcshade.model.fixed import Rounding

__all__ = ["ref_round", "ref_word"]

HALF = Fraction(1, 2)


def ref_round(x: Fraction, rounding: Rounding) -> int:
    """Exact rounding of a rational to an integer."""
    if rounding is Rounding.TRUNCATE:
        return math.floor(x)  # floor, towards minus infinity
    if rounding is Rounding.HALF_UP:
        return math.floor(x + HALF)  # ties towards plus infinity
    return round(x)  # Fraction.__round__ is round-half-even


def ref_word(x: float, frac_bits: int, width: int, rounding: Rounding) -> int:
    """A float to a signed ``width``-bit word of ``frac_bits`` fraction
    bits, rounded exactly and saturated to ``[-2**(width-1), 2**(width-1) - 1]``."""
    q = ref_round(Fraction(x) * 2**frac_bits, rounding)
    return max(-(1 << (width - 1)), min((1 << (width - 1)) - 1, q))
