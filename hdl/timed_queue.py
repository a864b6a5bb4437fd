"""A queue whose entries become visible a fixed number of cycles after they
are written: the latency and capacity of a pipeline stage, as one part."""

from __future__ import annotations

from amaranth.hdl import Array, Module, Mux, Signal, unsigned
from amaranth.lib import stream, wiring
from amaranth.lib.wiring import In, Out

__all__ = ["TimedQueue"]

#: width of the cycle counter (runs of up to 2**31 cycles)
TIME_BITS = 32


class TimedQueue(wiring.Component):
    """A FIFO of ``depth`` entries, each readable ``delay`` cycles after the
    cycle it was written in.

    It stands for a stage of fixed latency and bounded capacity: the setup
    unit (latency ``setup_cycles - 3`` behind its input register and edge
    cycles, or ``setup_cycles - 1`` when it forms the edges at once;
    ``setup_queue`` triangles in flight) and the row unit's span-start
    queue (latency ``row_latency - 1``, ``row_fifo`` entries).

    Parameters
    ----------
    layout : the payload shape
    depth : entries
    delay : cycles from write to read, ``>= 1``
    free_on_read : ``i.ready`` counts an entry read in the same cycle as
        free (a new entry may be written in the cycle an old one leaves)

    Members
    -------
    i : ``In(stream.Signature(layout))``
    o : ``Out(stream.Signature(layout))``
    level : ``Out(range(depth + 1))`` -- entries held, less one read in this
        cycle: a stage in front of the queue that writes some cycles after
        it accepts counts its pending entry against ``depth - level``
    """

    def __init__(self, layout, depth: int, delay: int, free_on_read: bool):
        if depth < 1 or delay < 1:
            raise ValueError("a TimedQueue needs depth >= 1 and delay >= 1")
        self.layout = layout
        self.depth = depth
        self.delay = delay
        self.free_on_read = free_on_read
        super().__init__({
            "i": In(stream.Signature(layout)),
            "o": Out(stream.Signature(layout)),
            "level": Out(range(depth + 1)),
        })

    def elaborate(self, platform):
        m = Module()
        depth = self.depth
        now = Signal(unsigned(TIME_BITS))
        m.d.sync += now.eq(now + 1)
        data = Array(Signal(self.layout, name=f"entry_{k}") for k in range(depth))
        due = Array(Signal(unsigned(TIME_BITS), name=f"due_{k}") for k in range(depth))
        head = Signal(range(depth))
        tail = Signal(range(depth))
        count = Signal(range(depth + 1))

        read = Signal()
        write = Signal()
        m.d.comb += [
            self.o.valid.eq((count != 0) & (now >= due[head])),
            self.o.payload.eq(data[head]),
            read.eq(self.o.valid & self.o.ready),
        ]
        m.d.comb += self.level.eq(count - read)
        if self.free_on_read:
            m.d.comb += self.i.ready.eq(self.level < depth)
        else:
            m.d.comb += self.i.ready.eq(count < depth)
        m.d.comb += write.eq(self.i.valid & self.i.ready)

        def following(ptr):
            return Mux(ptr == depth - 1, 0, ptr + 1)

        with m.If(write):
            m.d.sync += [data[tail].eq(self.i.payload), due[tail].eq(now + self.delay),
                         tail.eq(following(tail))]
        with m.If(read):
            m.d.sync += head.eq(following(head))
        m.d.sync += count.eq(count + write - read)
        return m
