"""Integer division in logic: restoring dividers sized by their operands.

yosys maps ``a // b`` and ``a % b`` each to a divider of its own, and each
stage of one subtracts at the full width of the widest operand. Here one
array of subtract-and-select stages gives quotient and remainder together,
each stage only as wide as the divisor plus one bit, and its one
subtraction gives the comparison too (the sign of the difference): a
36 / 21-bit division with its remainder, registered in and out, maps to
665 LUT4 and 306 CCU2C, where yosys's ``//`` and ``%`` take 5 521 and
3 179, and a 49 / 24-bit one to 1 066 and 488, where a comparator beside
each stage's subtractor took 2 185 and 440 (``docs/synthesis.md``).

All functions build combinational logic and give exactly the integers of
Python's (and numpy's) floor division and modulo.
"""

from __future__ import annotations

from amaranth.hdl import Cat, Const, Module, Mux, Value, signed, unsigned

from .fixed import node

__all__ = ["divmod_unsigned", "divmod_floor"]


def divmod_unsigned(m: Module, n, d) -> tuple[Value, Value]:
    """``(n // d, n % d)`` of unsigned ``n`` and ``d``, ``d != 0``.

    The quotient has ``len(n)`` bits and the remainder ``len(d)``. One stage
    per quotient bit, top first: the partial remainder, shifted in the next
    bit of ``n``, loses ``d`` where it is at least ``d``. Partial remainders
    narrower than ``d`` compare only with ``d``'s low bits and its high bits'
    being zero, so the first stages are narrow. ``d == 0`` gives all-ones
    quotient bits and the remainder ``n`` (cut to ``len(d)`` bits): callers
    guard it, as with ``//``.
    """
    n, d = Value.cast(n).as_unsigned(), Value.cast(d).as_unsigned()
    dw = len(d)
    rem = Const(0, 0)
    bits = []
    for i in reversed(range(len(n))):
        t = Cat(n[i], rem)  # at most dw + 1 bits: rem < d
        w = len(t)
        low = d[:w] if w < dw else d
        # one subtraction gives the comparison too: its sign is the borrow
        diff = node(m, t - low, signed(w + 1))  # its whole width: a node's cap would cut the sign
        # t < 2**w: where w < dw it can hold d only when d's high bits are zero
        ge = node(m, ~diff[-1] & (d[w:] == 0) if w < dw else ~diff[-1])
        rem = node(m, Mux(ge, diff, t)[: min(w, dw)], unsigned(min(w, dw)))
        bits.append(ge)
    q = node(m, Cat(*reversed(bits)), unsigned(len(n)))
    r = node(m, rem, unsigned(dw)) if len(rem) < dw else rem
    return q, r


def divmod_floor(m: Module, n, d) -> tuple[Value, Value]:
    """``(n // d, n % d)`` with Python's floor rounding, for signed or
    unsigned ``n`` and unsigned ``d != 0``: the quotient is signed, of
    ``len(n) + 1`` bits for unsigned ``n``, ``len(n)`` for signed; the
    remainder is unsigned, ``0 <= r < d``.

    A negative ``n`` divides through ``~n = -n - 1 >= 0``: from
    ``~n = q d + r``, ``n = (-q - 1) d + (d - 1 - r)``, and ``-q - 1 = ~q``.
    """
    n = Value.cast(n)
    d = Value.cast(d).as_unsigned()
    if not n.shape().signed:
        q, r = divmod_unsigned(m, n, d)
        return node(m, Cat(q, Const(0, 1)).as_signed()), r
    neg = n[-1]
    mag = node(m, Mux(neg, ~n, n)[: len(n) - 1], unsigned(len(n) - 1))
    q, r = divmod_unsigned(m, mag, d)
    quotient = node(m, Mux(neg, ~Cat(q, Const(0, 1)), Cat(q, Const(0, 1))).as_signed())
    remainder = node(m, Mux(neg, d - 1 - r, r)[: len(d)], unsigned(len(d)))
    return quotient, remainder
