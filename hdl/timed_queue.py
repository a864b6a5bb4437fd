"""A queue whose entries become visible a fixed number of cycles after they
are written: the latency and capacity of a pipeline stage, as one part."""

from __future__ import annotations

from amaranth.hdl import Array, Cat, Module, Mux, Signal, Value
from amaranth.lib import stream, wiring
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In, Out

__all__ = ["TimedQueue", "RAM_LEAD"]

#: how many cycles before an entry is due its payload must be written for
#: the queue to keep its entries in block RAM: a read port that reads the
#: head a cycle ahead, into its register, sees writes of the cycles before
RAM_LEAD = 2
#: the widest memory word: the Amaranth simulator compiles a write of a
#: word much wider (3 000 bits) into an expression too deep for Python, so
#: wider entries are kept in several memories side by side (as block RAMs,
#: 36 bits wide, would hold them anyway)
MEMORY_BITS = 1024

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

    Where the payload comes at least :data:`RAM_LEAD` cycles before it is
    due (``late <= delay - 2``), the entries are kept in a memory that an
    FPGA flow maps to block RAM, read a cycle ahead; otherwise in
    registers, read through a multiplexer. A setup record of the default
    configuration is 2 562 bits, so its four entries in registers would
    be 10 248 flip-flops and a 2 562-bit multiplexer.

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
        with m.If(read):
            m.d.sync += head.eq(following(head))
        m.d.sync += count.eq(count + write - read)

        # where, when and what an entry's payload is written
        if self.late:
            at, when, payload = slot[self.late - 1], wrote[self.late - 1], self.late_payload
        else:
            at, when, payload = tail, write, self.i.payload
        if self.late <= self.delay - RAM_LEAD:
            # the head of the next cycle, read in this one: the entry is due
            # then at the earliest, so its payload was written before this
            # cycle, and the port need not see this cycle's write
            next_head = Mux(read, following(head), head)
            bits, words = Value.cast(payload), []
            for k, lo in enumerate(range(0, len(bits), MEMORY_BITS)):
                part = bits[lo : lo + MEMORY_BITS]
                # entries need no initial value: only the `count` of them are
                # read. A read of the slot written in the same cycle is never
                # used (that entry is due two cycles later at the earliest), so
                # the block RAM may give anything there (`no_rw_check`): no
                # logic to give the old word, as the simulators do
                entries = Memory(shape=len(part), depth=depth, init=[],
                                 attrs={"ram_style": "block", "no_rw_check": 1})
                m.submodules[f"entries_{k}"] = entries
                port, ahead = entries.write_port(), entries.read_port()
                m.d.comb += [port.addr.eq(at), port.en.eq(when), port.data.eq(part),
                             ahead.addr.eq(next_head)]
                words.append(ahead.data)
            m.d.comb += self.o.payload.eq(Cat(*words))
        else:
            # entries need no reset: only the `count` of them are ever read
            data = Array(Signal(self.layout, name=f"entry_{k}", reset_less=True)
                         for k in range(depth))
            with m.If(when):
                m.d.sync += data[at].eq(payload)
            m.d.comb += self.o.payload.eq(data[head])
        return m
