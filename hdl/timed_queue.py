"""A queue whose entries become visible a fixed number of cycles after they
are written: the latency and capacity of a pipeline stage, as one part."""

from __future__ import annotations

from amaranth.hdl import Array, Module, Mux, Signal
from amaranth.lib import stream, wiring
from amaranth.lib.wiring import In, Out

__all__ = ["TimedQueue"]

class TimedQueue(wiring.Component):
    """A FIFO of ``depth`` entries, each readable ``delay`` cycles after the
    cycle it was written in.

    It stands for a stage of fixed latency and bounded capacity: the setup
    unit (latency ``setup_cycles``, ``setup_queue`` triangles in flight) and
    the row unit's span-start queue (latency ``row_latency - 1``,
    ``row_fifo`` entries). The stage's logic may form an entry's payload
    some cycles after the entry is written (``late``): the entry is counted,
    and timed, from its write, as if its payload had come with it.

    Parameters
    ----------
    layout : the payload shape
    depth : entries
    delay : cycles from write to read, ``>= 1``
    free_on_read : ``i.ready`` counts an entry read in the same cycle as
        free (a new entry may be written in the cycle an old one leaves)
    late : cycles after its write that an entry's payload is taken from
        ``late_payload``, ``< delay`` (0: from ``i.payload``, with the write)

    Members
    -------
    i : ``In(stream.Signature(layout))``
    o : ``Out(stream.Signature(layout))``
    late_payload : ``In(layout)``, with ``late`` -- the payload of the entry
        written ``late`` cycles before
    """

    def __init__(self, layout, depth: int, delay: int, free_on_read: bool, late: int = 0):
        refusal = ("a TimedQueue needs depth >= 1 and delay >= 1" if depth < 1 or delay < 1
                   else f"a TimedQueue's payload may come at most delay - 1 = {delay - 1} "
                   f"cycles after its write, not {late}" if not 0 <= late < delay else None)
        if refusal is not None:
            self._MustUse__silence = True  # refused: there is nothing to elaborate
            raise ValueError(refusal)
        self.layout = layout
        self.depth = depth
        self.delay = delay
        self.free_on_read = free_on_read
        self.late = late
        members = {
            "i": In(stream.Signature(layout)),
            "o": Out(stream.Signature(layout)),
        }
        if late:
            members["late_payload"] = In(layout)
        super().__init__(members)

    def elaborate(self, platform):
        m = Module()
        depth = self.depth
        # entries need no reset: only the `count` of them are ever read
        data = Array(Signal(self.layout, name=f"entry_{k}", reset_less=True)
                     for k in range(depth))
        head = Signal(range(depth))
        tail = Signal(range(depth))
        count = Signal(range(depth + 1))
        # every entry waits the same `delay`, so the entries that are due are
        # the oldest ones, and counting them is enough: `o.valid` is then a
        # register's test, not a comparison of times (the row unit's
        # handshake starts from it)
        due = Signal(range(depth + 1))

        read = Signal()
        write = Signal()
        m.d.comb += [
            self.o.valid.eq(due != 0),
            self.o.payload.eq(data[head]),
            read.eq(self.o.valid & self.o.ready),
        ]
        if self.free_on_read:
            m.d.comb += self.i.ready.eq(count - read < depth)
        else:
            m.d.comb += self.i.ready.eq(count < depth)
        m.d.comb += write.eq(self.i.valid & self.i.ready)

        # wrote[k]: an entry was written k + 1 cycles ago, in slot[k]; the
        # chain is long enough for both (late < delay)
        wrote = [Signal(name=f"wrote_{k}") for k in range(self.delay - 1)]
        slot = [Signal(range(depth), name=f"slot_{k}", reset_less=True)
                for k in range(self.late)]
        m.d.sync += [w.eq(w_prev) for w, w_prev in zip(wrote, [write, *wrote], strict=False)]
        m.d.sync += [s.eq(s_prev) for s, s_prev in zip(slot, [tail, *slot], strict=False)]
        # the entry written `delay` cycles before the next one becomes due then
        matures = wrote[self.delay - 2] if self.delay >= 2 else write
        m.d.sync += due.eq(due + matures - read)

        def following(ptr):
            return Mux(ptr == depth - 1, 0, ptr + 1)

        with m.If(write):
            m.d.sync += tail.eq(following(tail))
        if self.late:
            with m.If(wrote[self.late - 1]):
                m.d.sync += data[slot[self.late - 1]].eq(self.late_payload)
        else:
            with m.If(write):
                m.d.sync += data[tail].eq(self.i.payload)
        with m.If(read):
            m.d.sync += head.eq(following(head))
        m.d.sync += count.eq(count + write - read)
        return m
