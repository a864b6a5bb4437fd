"""The device's multiplier on its own: the reference for the pipeline's fmax."""

from __future__ import annotations

from amaranth.hdl import Module, Signal, signed
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

__all__ = ["MultiplierProbe"]


class MultiplierProbe(wiring.Component):
    """A bare signed ``width x width`` multiply with registered inputs and a
    registered output: the fastest a design that multiplies each cycle (with
    no pipelining inside the multiplier) can run on the device.

    Members
    -------
    a, b : ``In(signed(width))``
    p : ``Out(signed(2 * width))`` -- ``a * b``, two cycles later
    """

    def __init__(self, width: int = 18):
        self.width = width
        super().__init__({"a": In(signed(width)), "b": In(signed(width)),
                          "p": Out(signed(2 * width))})

    def elaborate(self, platform):
        m = Module()
        a = Signal(signed(self.width))
        b = Signal(signed(self.width))
        m.d.sync += [a.eq(self.a), b.eq(self.b), self.p.eq(a * b)]
        return m
