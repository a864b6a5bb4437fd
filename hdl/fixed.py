"""Fixed-point helpers for Amaranth, on the golden model's own definitions.

The formats (:class:`~arcshade.model.fixed.FixedFormat`), rounding modes
(:class:`~arcshade.model.fixed.Rounding`) and overflow modes
(:class:`~arcshade.model.fixed.Overflow`) are the model's; these functions
build the Amaranth expressions that behave exactly like the model's integer
functions of the same names (``shift_round``, ``FixedFormat.fit``), so that
the RTL and the golden model cannot drift apart.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

from amaranth.hdl import (
    Cat,
    Const,
    Module,
    Mux,
    Shape,
    Signal,
    Value,
    signed,
    unsigned,
)
from arcshade.model.fixed import FixedFormat, Overflow, Rounding

__all__ = ["WORD_BITS", "node", "fixed_shape", "shift_round", "add_shift_round", "ShiftAmount",
           "shift_left", "resize", "fit", "FixedFormat", "Overflow", "Rounding"]


#: the widest word a node carries: the golden model computes in int64, so
#: every intermediate fits 64 bits for valid input, and wrapping at 64 bits is
#: exactly what the model's arithmetic does
WORD_BITS = 64


def node(m: Module, expr, shape=None, name=None) -> Signal:
    """``expr`` as a combinational signal: keeps expressions shallow.

    Unnamed, it is named after the function that forms it (``arc_start``,
    ``divmod_unsigned``), so that the cells yosys maps it to, and the steps
    of nextpnr's critical path through them, say which operation they are.
    """
    expr = Value.cast(expr)
    if shape is None:
        shape = expr.shape()
        if shape.width > WORD_BITS:
            shape = signed(WORD_BITS) if shape.signed else unsigned(WORD_BITS)
    if name is None:
        name = _caller_name()
    s = Signal(shape, name=name)
    m.d.comb += s.eq(expr)
    return s


#: functions that only wrap :func:`node`: a node is named after their caller
_WRAPPERS = frozenset({"node", "lane", "diff"})


def _caller_name() -> str:
    frame = sys._getframe(2)
    while frame.f_code.co_name in _WRAPPERS and frame.f_back is not None:
        frame = frame.f_back
    return frame.f_code.co_name.strip("<>")


def fixed_shape(fmt: FixedFormat) -> Shape:
    """The Amaranth shape of a format's integer words."""
    return signed(fmt.width) if fmt.signed else unsigned(fmt.width)


def shift_round(v: Value, shift, rounding: Rounding) -> Value:
    """``v * 2**-shift`` rounded, as :func:`arcshade.model.fixed.shift_round`.

    ``shift`` is a Python int (a constant shift: wiring plus one adder) or an
    unsigned :class:`~amaranth.hdl.Value` (a barrel shifter). Signed ``v``
    shifts arithmetically (floor), like the model's int64 ``>>``.
    """
    v = Value.cast(v)
    rounding = Rounding(rounding)
    if isinstance(shift, int):
        if shift == 0:
            return v
        if rounding is Rounding.TRUNCATE:
            return v >> shift
        # floor((v + 2**(s-1)) / 2**s) == floor((floor(v / 2**(s-1)) + 1) / 2)
        t = v >> (shift - 1)
        if rounding is Rounding.HALF_UP:
            return (t + 1) >> 1
        sticky = (v & Const((1 << (shift - 1)) - 1, shift)) != 0 if shift > 1 else Const(0)
        q = t >> 1
        return q + (t[0] & (sticky | q[0]))
    s = Value.cast(shift)
    if rounding is Rounding.TRUNCATE:
        return v >> s
    sm1 = (s - 1)[: len(s)]  # unused when s == 0
    t = v >> sm1
    if rounding is Rounding.HALF_UP:
        rounded = (t + 1) >> 1
    else:
        sticky = (t << sm1) != v
        q = t >> 1
        rounded = q + (t[0] & (sticky | q[0]))
    return Mux(s == 0, v, rounded)


@dataclass(frozen=True, eq=False)
class ShiftAmount:
    """A variable right shift ``s`` as the staged rounding shifts below use
    it: ``s - 1`` (0 when ``s`` is 0) and whether ``s`` is 0. :meth:`of`
    forms them from ``s`` in logic; a unit can instead hold them in
    registers, formed a cycle before they are used, so that the shifts'
    multiplexers start from a register."""

    minus_one: Value
    zero: Value

    @classmethod
    def of(cls, shift) -> ShiftAmount:
        if isinstance(shift, ShiftAmount):
            return shift
        s = Value.cast(shift)
        return cls(Mux(s == 0, 0, s - 1)[: len(s)], s == 0)


def add_shift_round(a: Value, v: Value, shift: int, rounding: Rounding) -> Value:
    """``a + shift_round(v, shift, rounding)`` for a constant ``shift``, in
    one adder where the rounding allows: half-up rounding's ``+ 1`` rides
    in the low bit of ``2a + 1``, since ``a + floor((u + 1) / 2) ==
    floor((2a + 1 + u) / 2)`` for ``u = floor(v / 2**(shift - 1))``."""
    a, v = Value.cast(a), Value.cast(v)
    rounding = Rounding(rounding)
    if shift == 0 or rounding is not Rounding.HALF_UP:
        return a + shift_round(v, shift, rounding)
    twice = Cat(Const(1, 1), a)  # 2a + 1
    return ((twice.as_signed() if a.shape().signed else twice) + (v >> (shift - 1))) >> 1


def shift_round_coarse(v: Value, shift):
    """The first half of a variable :func:`shift_round`, for a pipeline
    stage: ``v`` shifted right by the multiple of 8 below ``shift - 1``, and
    whether it dropped a set bit; :func:`shift_round_fine` finishes it. Two
    8-way multiplexers instead of one 64-way barrel shifter; the same word
    for every rounding (floor shifts compose, and the sticky bit carries
    what convergent rounding needs)."""
    v = Value.cast(v)
    a = Cat(Const(0, 3), ShiftAmount.of(shift).minus_one[3:])
    t = v >> a
    return t, (t << a) != v


def shift_round_fine(t: Value, sticky: Value, shift, rounding: Rounding) -> Value:
    """``shift_round(v, shift, rounding)`` from ``shift_round_coarse(v, shift)``."""
    return shift_round_last(*shift_round_middle(t, sticky, shift, rounding), shift, rounding)


def shift_round_middle(t: Value, sticky: Value, shift, rounding: Rounding):
    """:func:`shift_round_fine` in two pipeline stages: the first, the
    coarse word shifted by the rest of ``shift - 1`` (an 8-way multiplexer)
    and, for convergent rounding, whether any bit below it was set (0 for
    the others, which do not need it); :func:`shift_round_last` rounds."""
    t1 = Value.cast(t)
    b = ShiftAmount.of(shift).minus_one[:3]
    word = t1 >> b
    if Rounding(rounding) is Rounding.CONVERGENT:
        return word, sticky | ((word << b) != t1)
    return word, Const(0)


def shift_round_last(t: Value, low: Value, shift, rounding: Rounding) -> Value:
    """...and the second: the last halving, rounded (one adder). With
    ``shift == 0`` nothing was shifted, and ``t`` is the word itself."""
    t = Value.cast(t)
    rounding = Rounding(rounding)
    if rounding is Rounding.TRUNCATE:
        rounded = t >> 1
    elif rounding is Rounding.HALF_UP:
        rounded = (t + 1) >> 1
    else:
        q = t >> 1
        rounded = q + (t[0] & (low | q[0]))
    return Mux(ShiftAmount.of(shift).zero, t, rounded)


def resize(v: Value, width: int) -> Value:
    """``v`` as ``width`` bits of its own signedness: sign- or zero-extended,
    or its low bits (wrapping, as the model's int64 arithmetic does)."""
    v = Value.cast(v)
    is_signed = v.shape().signed
    if len(v) >= width:
        low = v.as_unsigned()[:width]
    else:
        fill = v[-1].replicate(width - len(v)) if is_signed else Const(0, width - len(v))
        low = Cat(v, fill)
    return low.as_signed() if is_signed else low


def shift_left(v: Value, amount: Value, width: int) -> Value:
    """``v << amount`` kept to ``width`` bits (wrapping), for unsigned
    ``amount``: a barrel shifter whose stages never grow wider than
    ``width``, where ``v << amount`` would be ``2**len(amount) - 1`` bits
    wider than ``v``."""
    x = resize(v, width).as_unsigned()
    amount = Value.cast(amount)
    for i in range(len(amount)):
        step = 1 << i
        moved = Cat(Const(0, step), x)[:width] if step < width else Const(0, width)
        x = Mux(amount[i], moved, x)
    return x.as_signed() if Value.cast(v).shape().signed else x


def fit(v: Value, fmt: FixedFormat, overflow: Overflow = Overflow.SATURATE) -> Value:
    """``v`` brought into ``fmt``'s range, as ``FixedFormat.fit``: the low
    ``fmt.width`` bits (wrap) or the nearest end of the range (saturate)."""
    v = Value.cast(v)
    if Overflow(overflow) is Overflow.SATURATE:
        v = Mux(v > fmt.max_int, fmt.max_int, Mux(v < fmt.min_int, fmt.min_int, v))
    low = v.as_unsigned()[: fmt.width]
    return low.as_signed() if fmt.signed else low
