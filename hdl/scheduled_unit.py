"""A scheduled operation graph as logic: shared units under a static
schedule."""

from __future__ import annotations

import re

from amaranth.hdl import Cat, Const, Module, Mux, Shape, Signal, Value, signed, unsigned
from amaranth.lib import data, stream, wiring
from amaranth.lib.fifo import SyncFIFO
from amaranth.lib.wiring import In, Out
from arcshade.model.fixed import Rounding
from arcshade.model.opgraph import Node
from arcshade.model.schedule import (
    LEVELS_PER_CYCLE,
    Schedule,
    chunks,
    iterations,
    operands,
    ordered,
    shift_stages,
    split_adder,
    split_half,
    split_rounding,
)

from .fixed import resize, shift_round
from .scaled import bit_length

__all__ = ["ScheduledUnit", "node_shape", "MEMORY_BITS"]

#: the widest memory word: the Amaranth simulator compiles a write of a
#: word much wider (3 000 bits) into an expression too deep for Python, so
#: wider entries are kept in several memories side by side (as block RAMs,
#: 36 bits wide, would hold them anyway)
MEMORY_BITS = 1024


def node_shape(n: Node) -> Shape:
    """The word of a node: as wide as its range needs."""
    return signed(n.width) if n.signed else unsigned(n.width)


def _extend(v: Value, width: int, to_signed: bool) -> Value:
    """``v`` as a ``width``-bit word, signed or not (the value unchanged)."""
    v = Value.cast(v)
    if to_signed and not v.shape().signed:
        v = Cat(v, Const(0, 1)).as_signed()
    out = Signal(signed(width) if to_signed else unsigned(width))
    return out.eq(v), out


class _OneEntry(wiring.Component):
    """A queue of one entry with :class:`~amaranth.lib.fifo.SyncFIFO`'s
    ports (its memory would have no address bits)."""

    def __init__(self, width: int):
        super().__init__({"w_en": In(1), "w_data": In(width), "r_en": In(1),
                          "r_rdy": Out(1), "r_data": Out(width)})

    def elaborate(self, platform):
        m = Module()
        data_ = Signal.like(self.r_data, reset_less=True)
        with m.If(self.w_en):
            m.d.sync += [data_.eq(self.w_data), self.r_rdy.eq(1)]
        with m.Elif(self.r_en):
            m.d.sync += self.r_rdy.eq(0)
        m.d.comb += self.r_data.eq(data_)
        return m


class _Queue(wiring.Component):
    """:class:`~amaranth.lib.fifo.SyncFIFO`'s ports on memories of at most
    :data:`MEMORY_BITS` bits a word side by side (as the flow maps them to
    block RAM, and as the simulator compiles them), or on one register for
    one entry."""

    def __init__(self, width: int, depth: int):
        self.width, self.depth = width, depth
        super().__init__({"w_en": In(1), "w_data": In(width), "r_en": In(1),
                          "r_rdy": Out(1), "r_data": Out(width)})

    def elaborate(self, platform):
        m = Module()
        if self.depth == 1:
            m.submodules.entry = part = _OneEntry(self.width)
            parts = [(part, 0, self.width)]
        else:
            parts = []
            for k, lo in enumerate(range(0, self.width, MEMORY_BITS)):
                w = min(MEMORY_BITS, self.width - lo)
                part = SyncFIFO(width=w, depth=self.depth)
                m.submodules[f"part{k}"] = part
                parts.append((part, lo, w))
        for part, lo, w in parts:
            m.d.comb += [part.w_en.eq(self.w_en), part.w_data.eq(self.w_data[lo : lo + w]),
                         part.r_en.eq(self.r_en), self.r_data[lo : lo + w].eq(part.r_data)]
        m.d.comb += self.r_rdy.eq(parts[0][0].r_rdy)
        return m


class ScheduledUnit(wiring.Component):
    """The logic of a :class:`~arcshade.model.schedule.Schedule`: one run of
    its graph at a time, on the units it binds.

    A run starts with the transfer on ``i``, which latches the inputs; its
    cycles ``0 .. length - 1`` follow, a shift register of the transfers
    enabling each cycle's registers; the outputs then enter a queue of
    ``queue`` entries, offered on ``o``, ``latency`` cycles after the input
    transfer (``length + 1`` at least, and by default). A run starts only
    where the queue will have room for it (the runs in flight and the
    entries queued never exceed it), from the cycle after an entry leaves.

    Without an interval a run starts once the one before has left its last
    cycle: runs are ``length + 1`` cycles apart at best. With one (a modulo
    schedule) a run may start on every ``interval``-th cycle from reset,
    the earlier runs still in flight, each on the cycles of the interval's
    grid that its units were reserved for.

    Parameters
    ----------
    sched : Schedule
    queue : entries of the output queue
    latency : cycles from an input transfer to its outputs' offer (the
        outputs wait in registers for the cycles beyond the schedule's)

    Members
    -------
    i : ``In(stream.Signature(StructLayout))``, a field per graph input
    o : ``Out(stream.Signature(StructLayout))``, a field per graph output
    on_grid : ``Signal`` -- 1 in the cycles where a run may start (on the
        interval's grid; every cycle without one): a producer that must
        keep to the grid whether or not it starts a run reads it
    """

    def __init__(self, sched: Schedule, queue: int = 1, latency: int | None = None):
        if queue < 1:
            raise ValueError(f"queue {queue}: the outputs need a place")
        least = max(sched.length, 1) + 1
        if latency is not None and latency < least:
            raise ValueError(f"latency {latency}: the schedule needs {least} cycles")
        self.sched = sched
        self.queue = queue
        #: cycles from an input transfer to its outputs' first offer
        self.latency = least if latency is None else latency
        g = sched.graph
        self.in_layout = data.StructLayout({k: node_shape(n) for k, n in g.inputs.items()})
        self.out_layout = data.StructLayout({k: node_shape(n) for k, n in g.outputs.items()})
        super().__init__({"i": In(stream.Signature(self.in_layout)),
                          "o": Out(stream.Signature(self.out_layout))})
        self.on_grid = Signal()

    def elaborate(self, platform):
        m = Module()
        sched = self.sched
        # the run's last cycle: the outputs enter the queue at its end
        length = self.latency - 1

        # -- control ---------------------------------------------------------
        # phase bit c: a run is in its cycle c (a shift register of the
        # input transfers, as long as the latest cycle anything reads)
        take = Signal()
        self._m, self._take, self._phase = m, take, []
        # a run in flight (one at a time without an interval): a register,
        # not an OR of the phase bits, so that the handshake stays shallow
        busy = Signal()
        last = self._at(length - 1)
        with m.If(take):
            m.d.sync += busy.eq(1)
        with m.Elif(last):
            m.d.sync += busy.eq(0)
        # the outputs' queue, and the runs it has room for: those in flight
        # and those queued never exceed its depth
        m.submodules.queue = queue = _Queue(self.out_layout.size, self.queue)
        credits = Signal(range(self.queue + 1), init=self.queue)
        # (the credit an output's leaving returns counts from the next cycle:
        # no path from o.ready to the input's handshake)
        leave = self.o.valid & self.o.ready
        room = credits != 0
        if sched.ii:  # runs start on the interval's grid, overlapping
            grid = Signal(range(sched.ii))
            m.d.sync += grid.eq(Mux(grid == sched.ii - 1, 0, grid + 1))
            m.d.comb += self.on_grid.eq(grid == 0)
        else:  # one run at a time
            m.d.comb += self.on_grid.eq(~busy)
        m.d.comb += self.i.ready.eq(self.on_grid & room)
        m.d.sync += credits.eq(credits - take + leave)
        # (ready never waits for valid: a stream's producer may rely on it)
        m.d.comb += [take.eq(self.i.valid & self.i.ready), self.o.valid.eq(queue.r_rdy),
                     queue.r_en.eq(self.o.ready), self.o.payload.eq(queue.r_data)]
        inputs = Signal(self.in_layout, reset_less=True)
        with m.If(take):
            m.d.sync += inputs.eq(self.i.payload)

        self._comb: dict[int, Value] = {}
        self._reg: dict[int, Value] = {}
        self._copies: dict[int, list] = {}
        self._wires: dict[tuple, Value] = {}
        live = sched.graph.live()
        for n in live:  # a shared unit's result: a register of its own
            if sched.slots[n.index].unit is not None:
                reg = self._signal(n, "_r", reset_less=True)
                self._comb[n.index] = self._reg[n.index] = reg
        for n in live:
            if n.op == "input":
                v = Value.cast(inputs[n.params[0]])
                self._comb[n.index] = self._reg[n.index] = v
            elif n.op == "const":
                self._comb[n.index] = self._reg[n.index] = Const(n.lo, node_shape(n))
            elif n.kind == "alu":
                self._alu(n)
            elif n.kind == "shift":
                self._shift(n)
        units: dict = {}
        for n in live:
            unit = sched.slots[n.index].unit
            if unit is not None:
                units.setdefault(unit, []).append(n)
        for (kind, _), nodes in units.items():
            nodes.sort(key=lambda n: sched.slots[n.index].start)
            if kind.startswith("mul"):
                self._multiplier(nodes)
            elif kind == "div":
                self._divider(nodes)
            else:
                self._root(nodes)
        # the outputs, queued from the run's last cycle
        out = Signal(self.out_layout)
        m.d.comb += [out[k].eq(self.view(n, length - 1)) for k, n in sched.graph.outputs.items()]
        m.d.comb += [queue.w_en.eq(self._at(length - 1)), queue.w_data.eq(out)]
        return m

    # -- reading values ------------------------------------------------------
    def view(self, n: Node, cycle: int) -> Value:
        """``n``'s value as cycle ``cycle`` reads it: its logic in its own
        cycle, its register after. In a modulo schedule the next run writes
        that register an interval later, so a value read later still comes
        from a copy, one per interval of its life."""
        slot = self.sched.slots[n.index]
        if n.kind == "wire":
            return self._wire_at(n, cycle)
        if n.kind == "const":
            return self._comb[n.index]
        if cycle == slot.cycle and n.kind != "input":
            return self._comb[n.index]
        # the cycle at whose end its register is written: a shared unit's
        # result register a cycle before its value is read
        written = slot.cycle - 1 if slot.unit is not None else slot.cycle
        if cycle <= written:
            raise ValueError(f"{n!r} read in cycle {cycle}, before it is written")
        age = (cycle - written - 1) // self.sched.ii if self.sched.ii else 0
        return self._copy(n, age, written)

    def _copy(self, n: Node, age: int, written: int) -> Value:
        """``n``'s register (``age`` 0), or its copy ``age`` intervals on."""
        copies = self._copies.setdefault(n.index, [self._reg[n.index]])
        while len(copies) <= age:
            k = len(copies)
            reg = self._signal(n, f"_c{k}", reset_less=True)
            with self._m.If(self._at(written + k * self.sched.ii)):
                self._m.d.sync += reg.eq(copies[-1])
            copies.append(reg)
        return copies[age]

    def _at(self, cycle: int) -> Value:
        """Whether a run is in its cycle ``cycle`` (``-1``: the transfer)."""
        if cycle < 0:
            return self._take
        while len(self._phase) <= cycle:
            bit = Signal(name=f"phase{len(self._phase)}")
            self._m.d.sync += bit.eq(self._phase[-1] if self._phase else self._take)
            self._phase.append(bit)
        return self._phase[cycle]

    def _signal(self, n: Node, suffix: str = "", reset_less: bool = False) -> Signal:
        name = re.sub(r"\W", "_", n.name or n.op)
        return Signal(node_shape(n), name=f"{name}{n.index}{suffix}", reset_less=reset_less)

    def _registered(self, n: Node, comb: Value) -> None:
        """``comb`` as ``n``'s value in its cycle, and its register after."""
        m = self._m
        c, r = self._signal(n), self._signal(n, "_r", reset_less=True)
        m.d.comb += c.eq(comb)
        with m.If(self._at(self.sched.slots[n.index].cycle)):
            m.d.sync += r.eq(c)
        self._comb[n.index], self._reg[n.index] = c, r

    # -- each node's own logic -----------------------------------------------
    def _expr(self, n: Node, args: list) -> Value:
        op, p = n.op, n.params
        a = args[0] if args else None
        b = args[1] if len(args) > 1 else None
        if op == "add":
            return a + b
        if op == "sub":
            return a - b
        if op == "neg":
            return -a
        if op == "lt":
            return a < b
        if op == "eq":
            return a == b
        if op == "mux":
            return Mux(a, b, args[2])
        if op == "min":
            return Mux(a < b, a, b)
        if op == "max":
            return Mux(a < b, b, a)
        if op == "bitlen":
            return bit_length(self._m, a)
        if op == "shr":
            return shift_round(a, p[0], p[1])
        if op == "shl":
            return a << p[0]
        if op == "bit":
            return a[min(p[0], len(a) - 1)] if a.shape().signed or p[0] < len(a) else Const(0)
        if op == "low":  # the model's a & mask: a negative word's sign fills the bits
            return resize(a, p[0]).as_unsigned()
        if op == "bound":  # the node's word: wider values wrap, as in the model
            return a
        raise ValueError(f"no logic for {op}")

    def _wire_at(self, n: Node, cycle: int) -> Value:
        """A wiring node is its operands' wiring, as ``cycle`` reads them."""
        key = (n.index, cycle)
        if key not in self._wires:
            w = self._signal(n, f"_at{cycle}")
            self._m.d.comb += w.eq(self._expr(n, [self.view(a, cycle) for a in n.args]))
            self._wires[key] = w
        return self._wires[key]

    def _alu(self, n: Node) -> None:
        slot = self.sched.slots[n.index]
        if split_adder(n, self.sched.budget_ns):
            self._split_adder(n)
            return
        self._registered(n, self._expr(n, [self.view(a, slot.cycle) for a in n.args]))

    def _split_adder(self, n: Node) -> None:
        """``a + b`` (or ``a - b``, as ``a + ~b + 1``) in the node's word,
        modulo its width (the value fits it): the low half and its carry in
        the start cycle, registered with the operands' high halves, the
        high half in the next."""
        m = self._m
        slot = self.sched.slots[n.index]
        w, h = n.width, split_half(n)
        a, b = (resize(self.view(x, slot.start), w).as_unsigned() for x in n.args)
        sub = n.op == "sub"
        if sub:
            b = ~b
        low = Signal(h + 1, name=f"{n.op}{n.index}_low", reset_less=True)
        a_hi = Signal(w - h, name=f"{n.op}{n.index}_ahi", reset_less=True)
        b_hi = Signal(w - h, name=f"{n.op}{n.index}_bhi", reset_less=True)
        with m.If(self._at(slot.start)):
            m.d.sync += [low.eq(a[:h] + b[:h] + sub), a_hi.eq(a[h:]), b_hi.eq(b[h:])]
        high = (a_hi + b_hi + low[h])[: w - h]
        out = Cat(low[:h], high)
        self._registered(n, out.as_signed() if n.signed else out)

    def _shift(self, n: Node) -> None:
        """Multiplexer stages of :data:`LEVELS_PER_CYCLE` bits of the
        amount, each registered, then the rounding. A right shift by ``s``
        shifts ``2 a`` and halves it rounded, so that ``s = 0`` needs no
        case of its own; convergent rounding carries a sticky bit."""
        m = self._m
        slot = self.sched.slots[n.index]
        a, s = n.args
        rnd = n.params[0] if n.op == "shr_var" else Rounding.TRUNCATE
        width = n.width + 2 if n.op == "shr_var" else n.params[0]
        x = self.view(a, slot.start)
        x = (x << 1) if n.op == "shr_var" else resize(x.as_unsigned(), width)
        sticky = Const(0, 1)
        amount_bits = max(s.hi.bit_length(), 1)
        for j, lo in enumerate(range(0, amount_bits, LEVELS_PER_CYCLE)):
            cycle = slot.start + j
            amount = self.view(s, cycle)
            chunk = amount[lo : min(lo + LEVELS_PER_CYCLE, amount_bits)]
            if n.op == "shr_var":
                moved = x >> (chunk << lo) if lo else x >> chunk
                if rnd is Rounding.CONVERGENT:
                    sticky = sticky | ((moved << (chunk << lo)) != x)
            else:
                moved = (x << (chunk << lo))[:width]
            xr = Signal(Value.cast(x).shape(), name=f"{n.op}{n.index}_s{j}", reset_less=True)
            sr = Signal(name=f"{n.op}{n.index}_sticky{j}", reset_less=True)
            with m.If(self._at(cycle)):
                m.d.sync += [xr.eq(moved), sr.eq(sticky)]
            x, sticky = xr, sr
        if n.op == "shl_var" or rnd is Rounding.TRUNCATE:
            self._registered(n, x >> 1 if n.op == "shr_var" else x)
            return
        # rounded: the halved word plus an increment, (x + 1) >> 1 for half up
        qw = n.width + 1
        q = resize(x >> 1, qw)
        inc = x[0] if rnd is Rounding.HALF_UP else x[0] & (sticky | q[0])
        if not split_rounding(n, self.sched.budget_ns):
            self._registered(n, q + inc)
            return
        # the increment in two halves: the low one and its carry in the
        # cycle after the multiplexers, the high one in the next
        h = split_half(n)
        low = Signal(h + 1, name=f"{n.op}{n.index}_low", reset_less=True)
        high = Signal(qw - h, name=f"{n.op}{n.index}_high", reset_less=True)
        with m.If(self._at(slot.start + shift_stages(n))):
            m.d.sync += [low.eq(q.as_unsigned()[:h] + inc), high.eq(q.as_unsigned()[h:])]
        out = Cat(low[:h], (high + low[h])[: qw - h])
        self._registered(n, out.as_signed() if n.signed else out)

    # -- shared units --------------------------------------------------------
    def _select(self, name: str, terms, shape) -> Signal:
        """A register of ``shape`` loaded, in each ``(cycle, value)`` of
        ``terms``, with that value: an AND-OR multiplexer on the phase."""
        m = self._m
        picked = []
        for cycle, value in terms:
            st, w = _extend(value, shape.width, shape.signed)
            m.d.comb += st
            picked.append(Mux(self._at(cycle), w, 0))
        reg = Signal(shape, name=name, reset_less=True)
        acc = picked[0]
        for p in picked[1:]:
            acc = acc | p
        m.d.sync += reg.eq(acc)
        return reg

    def _multiplier(self, nodes: list) -> None:
        """Registered operands, registered 18 x 18 partial products, then a
        registered adder level per halving; each product's register takes
        the last level's sum in its cycle."""
        m = self._m
        sched = self.sched
        (_, sa), (_, sb) = operands(nodes[0])
        wa = max(operands(n)[0][0] for n in nodes)
        wb = max(operands(n)[1][0] for n in nodes)
        name = f"{sched.slots[nodes[0].index].unit[0]}_{sched.slots[nodes[0].index].unit[1]}"
        shape_a = signed(wa) if sa else unsigned(wa)
        shape_b = signed(wb) if sb else unsigned(wb)
        sg = sa or sb
        starts = [sched.slots[n.index].start for n in nodes]
        opa = self._select(f"{name}_a", [(s, self.view(ordered(n)[0], s))
                                         for s, n in zip(starts, nodes, strict=True)], shape_a)
        opb = self._select(f"{name}_b", [(s, self.view(ordered(n)[1], s))
                                         for s, n in zip(starts, nodes, strict=True)], shape_b)
        wide = wa + wb
        terms = []
        for oa, ba, ca in chunks(wa, sa):
            for ob, bb, cb in chunks(wb, sb):
                pa = opa.as_unsigned()[oa : oa + ba]
                pb = opb.as_unsigned()[ob : ob + bb]
                prod = (pa.as_signed() if ca else pa) * (pb.as_signed() if cb else pb)
                terms.append((prod, oa + ob))
        if len(terms) == 1:
            level = [terms[0][0]]
        else:
            level = []
            for k, (prod, offset) in enumerate(terms):
                r = Signal(signed(wide + 1) if sg else unsigned(wide), name=f"{name}_pp{k}",
                           reset_less=True)
                m.d.sync += r.eq(prod << offset)
                level.append(r)
            depth = 0
            while len(level) > 2:
                depth += 1
                nxt = []
                for k in range(0, len(level), 2):
                    pair = level[k : k + 2]
                    r = Signal(level[0].shape(), name=f"{name}_sum{depth}_{k // 2}",
                               reset_less=True)
                    m.d.sync += r.eq(sum(pair) if len(pair) == 2 else pair[0])
                    nxt.append(r)
                level = nxt
        total = level[0] if len(level) == 1 else level[0] + level[1]
        for n in nodes:
            slot = sched.slots[n.index]
            with m.If(self._at(slot.cycle - 1)):
                m.d.sync += self._reg[n.index].eq(total)

    def _divider(self, nodes: list) -> None:
        """A restoring divider unrolled into a pipeline, a quotient bit a
        stage: ``R`` the partial remainder (below the divisor), ``Q`` the
        dividend's remaining bits at its top and the quotient's at its
        bottom, ``D`` the divisor, each registered at every stage. A
        quotient of ``k`` bits starts from ``R = a >> k``, which is below the
        divisor because ``a < b 2**k``, and leaves after stage ``k``."""
        m = self._m
        sched = self.sched
        dw = max(n.args[1].width for n in nodes)
        # (a remainder is below its divisor: dw bits hold it)
        qw = max(iterations(n) for n in nodes)
        name = "{}_{}".format(*sched.slots[nodes[0].index].unit)
        starts = [sched.slots[n.index].start for n in nodes]
        r = self._select(f"{name}_r0", [(s, self.view(n.args[0], s).as_unsigned() >> iterations(n))
                                        for s, n in zip(starts, nodes, strict=True)], unsigned(dw))
        q = self._select(f"{name}_q0", [
            (s, self.view(n.args[0], s).as_unsigned()[: iterations(n)] << (qw - iterations(n)))
            for s, n in zip(starts, nodes, strict=True)], unsigned(qw))
        d = self._select(f"{name}_d0", [(s, self.view(n.args[1], s))
                                        for s, n in zip(starts, nodes, strict=True)], unsigned(dw))
        out = []  # stage j's (quotient, remainder), in the cycle it is formed
        for j in range(1, qw + 1):
            t = Cat(q[-1], r)
            diff = Signal(signed(dw + 2), name=f"{name}_diff{j}")
            m.d.comb += diff.eq(t - d)
            ge = ~diff[-1]
            q_next = Signal(qw, name=f"{name}_qn{j}")
            r_next = Signal(dw, name=f"{name}_rn{j}")
            m.d.comb += [q_next.eq(Cat(ge, q[:-1])), r_next.eq(Mux(ge, diff[:dw], t[:dw]))]
            out.append((q_next, r_next))
            if j < qw:
                rr = Signal(dw, name=f"{name}_r{j}", reset_less=True)
                qq = Signal(qw, name=f"{name}_q{j}", reset_less=True)
                dd = Signal(dw, name=f"{name}_d{j}", reset_less=True)
                m.d.sync += [rr.eq(r_next), qq.eq(q_next), dd.eq(d)]
                r, q, d = rr, qq, dd
        for n in nodes:
            slot = sched.slots[n.index]
            k = iterations(n)
            q_k, r_k = out[k - 1]
            with m.If(self._at(slot.cycle - 1)):
                m.d.sync += self._reg[n.index].eq(r_k if n.op == "rem" else q_k[:k])

    def _root(self, nodes: list) -> None:
        """A restoring square root unrolled into a pipeline, a root bit a
        stage: ``V`` the radicand's remaining bit pairs at its top, ``R`` the
        remainder, ``X`` the root so far (``floor(sqrt(v))`` as
        :func:`arcshade.model.fixed.isqrt`)."""
        m = self._m
        sched = self.sched
        hw = max(iterations(n) for n in nodes)
        name = "{}_{}".format(*sched.slots[nodes[0].index].unit)
        starts = [sched.slots[n.index].start for n in nodes]
        v = self._select(f"{name}_v0", [
            (s, self.view(n.args[0], s).as_unsigned()[: 2 * iterations(n)]
             << (2 * (hw - iterations(n)))) for s, n in zip(starts, nodes, strict=True)],
            unsigned(2 * hw))
        r = Const(0, hw + 2)
        x = Const(0, hw)
        out = []
        for j in range(1, hw + 1):
            rem = Cat(v[-2:], r)[: hw + 2]
            trial = Cat(Const(1, 2), x)[: hw + 2]
            diff = Signal(signed(hw + 3), name=f"{name}_diff{j}")
            m.d.comb += diff.eq(rem - trial)
            ge = ~diff[-1]
            x_next = Signal(hw, name=f"{name}_xn{j}")
            m.d.comb += x_next.eq(Cat(ge, x)[:hw])
            out.append(x_next)
            if j < hw:
                vv = Signal(2 * hw, name=f"{name}_v{j}", reset_less=True)
                rr = Signal(hw + 2, name=f"{name}_r{j}", reset_less=True)
                xx = Signal(hw, name=f"{name}_x{j}", reset_less=True)
                m.d.sync += [vv.eq(v << 2), rr.eq(Mux(ge, diff, rem)), xx.eq(x_next)]
                v, r, x = vv, rr, xx
        for n in nodes:
            slot = sched.slots[n.index]
            h = iterations(n)
            with m.If(self._at(slot.cycle - 1)):
                m.d.sync += self._reg[n.index].eq(out[h - 1][:h])
