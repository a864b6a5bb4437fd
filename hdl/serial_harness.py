"""A pin-frugal wrapper for synthesis and timing of a stream component.

The pipeline's payloads are hundreds of bits wide, more than the package has
pins. For place and route the component sits inside :class:`SerialHarness`:
the input payload is a shift register loaded one bit per cycle, the output
payload is registered and folded to one bit by a registered XOR tree, and
every control pin is registered. All of the component's logic stays
observable (nothing is optimised away), and no pad lies on a timed path, so
the fmax that place and route reports is the component's own.
"""

from __future__ import annotations

from amaranth.hdl import Module, Signal
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

__all__ = ["SerialHarness"]


class SerialHarness(wiring.Component):
    """Parameters
    ----------
    dut : a component with streams ``i`` (in) and ``o`` (out)

    Members
    -------
    si : ``In(1)`` -- serial payload bit, shifted in every cycle
    valid : ``In(1)`` -- registered, then the component's ``i.valid``
    ready : ``In(1)`` -- registered, then the component's ``o.ready``
    accepted : ``Out(1)`` -- the component's ``i.ready``, registered
    so : ``Out(1)`` -- XOR of the last output payload, registered
    """

    def __init__(self, dut):
        self.dut = dut
        super().__init__({"si": In(1), "valid": In(1), "ready": In(1), "accepted": Out(1),
                          "so": Out(1)})

    def elaborate(self, platform):
        m = Module()
        m.submodules.dut = dut = self.dut
        width = len(dut.i.payload.as_value())
        shift = Signal(width)
        m.d.sync += shift.eq((shift << 1) | self.si)
        m.d.comb += dut.i.payload.eq(shift)
        m.d.sync += [
            dut.i.valid.eq(self.valid),
            dut.o.ready.eq(self.ready),
            self.accepted.eq(dut.i.ready),
        ]
        held = Signal(len(dut.o.payload.as_value()))
        with m.If(dut.o.valid & dut.o.ready):
            m.d.sync += held.eq(dut.o.payload.as_value())
        # a registered XOR tree, eight inputs per level
        level = [held[k] for k in range(len(held))]
        while len(level) > 1:
            nxt = []
            for k in range(0, len(level), 8):
                r = Signal()
                group = level[k:k + 8]
                acc = group[0]
                for b in group[1:]:
                    acc = acc ^ b
                m.d.sync += r.eq(acc)
                nxt.append(r)
            level = nxt
        m.d.sync += self.so.eq(level[0])
        return m
