"""A static schedule of an operation graph on shared units.

:func:`schedule` places every live node of a
:class:`~arcshade.model.opgraph.Graph` in a clock cycle of one run of the
graph (one triangle's setup, say), and binds the expensive ones to a few
shared units:

* **multipliers** (``Units.multipliers`` of them): pipelined, one product
  started per cycle each. Operands are registered in the start cycle, the
  18 x 18 partial products a cycle later, and (for more than one) their sum
  a cycle after that; the product is read from the cycle after its register.
* **dividers** and **roots** (``Units.dividers``, ``Units.roots``):
  restoring digit recurrences unrolled into a pipeline, a quotient or root
  bit a stage, one operation started per cycle each; the result is read
  from the cycle after its last bit.
* **shifters**: a variable shift is a node's own, in stages of
  :data:`LEVELS_PER_CYCLE` multiplexer levels, then its rounding.

The rest (adders, comparisons, multiplexers, leading-one detectors) is each
node's own logic, *chained*: a node goes in the cycle of its latest operand
while the estimated delay of the chain stays within ``budget_ns``, else at
the start of the next cycle, reading registers. Every node's value is
registered at the end of its cycle, so that any later cycle can read it.

The delays are estimates of an ECP5 with its routing (a LUT level, a carry
chain); nextpnr measures the result. They only have to rank paths and keep
each cycle's logic within about one multiplier's period.

A run takes :attr:`Schedule.length` cycles after its inputs are latched.
Without an ``interval``, one run follows another once it is done
(:attr:`Schedule.interval` is ``length + 1``). With one (a *modulo*
schedule), a run may start every ``interval`` cycles while earlier runs
are still going: each unit is reserved modulo the interval, so that runs
started on the interval's grid never meet on a unit. The cycle model reads
both figures (``docs/rtl.md``).
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass, field

from .fixed import Rounding
from .opgraph import Graph, Node

__all__ = ["Units", "Slot", "Schedule", "ScheduleError", "schedule", "delay_ns", "mul_class",
           "mul_tiles", "mul_latency", "operands", "ordered", "chunks", "unit_kind",
           "shift_stages", "iterations", "split_adder", "split_half", "split_rounding",
           "least_interval", "unit_uses", "FEWEST", "LEVELS_PER_CYCLE", "BUDGET_NS"]

#: a LUT level with the routing into it
LUT_NS = 1.5
#: a carry chain's entry, and each bit it runs through
CARRY_NS, CARRY_BIT_NS = 1.5, 0.08
#: the estimated logic one cycle may hold: about a registered 18 x 18
#: multiplier's period on the device (143 MHz at speed grade 6)
BUDGET_NS = 6.0
#: multiplexer levels of a variable shift in one cycle
LEVELS_PER_CYCLE = 4
#: operand bits of one DSP tile
TILE_BITS = 18


class ScheduleError(ValueError):
    """A graph that the units cannot run: a node slower than a cycle, or a
    kind of unit it needs and is given none of."""


@dataclass(frozen=True)
class Units:
    """The shared units a schedule may use: of each multiplier class
    (:func:`mul_class`) the graph uses, dividers, roots. ``None``: as few
    as a modulo schedule's interval needs (one without an interval)."""

    multipliers: int | None = 1
    dividers: int | None = 1
    roots: int | None = 1

    def count(self, kind: str) -> int | None:
        if kind.startswith("mul"):
            return self.multipliers
        return {"div": self.dividers, "isqrt": self.roots}[kind]


#: as few units as the interval needs, of every kind
FEWEST = Units(None, None, None)


@dataclass(frozen=True)
class Slot:
    """Where a node is in the schedule.

    start : the cycle its operands are read (``-1`` for inputs and
        constants, there before the run)
    cycle : the cycle its value is formed; read in that cycle as logic,
        from its register after it
    arrival_ns : the estimated delay into ``cycle`` at which it is formed
    unit : ``(kind, index)`` of a shared unit (:func:`unit_kind`), or None
    busy : the cycles its unit is taken (its start: every unit is pipelined)
    """

    start: int
    cycle: int
    arrival_ns: float
    unit: tuple | None = None
    busy: tuple = ()


def _carry(width: int) -> float:
    return CARRY_NS + CARRY_BIT_NS * width


def _levels(width: int, fan_in: int) -> int:
    return max(1, math.ceil(math.log(max(width, 2), fan_in)))


def mul_class(n: Node) -> str:
    """The multiplier a product needs, named by its operands' 18-bit pieces
    and signedness, the operand of more pieces first: ``"mul2sx1u"``
    multiplies a signed two-piece operand by an unsigned one-piece one, two
    DSP tiles (each takes signed or unsigned operands). Products of one
    class share that class's units, whose operands are as wide as the
    widest."""
    (pa, sa), (pb, sb) = ((len(chunks(w, sg)), sg) for w, sg in operands(n))
    return f"mul{pa}{'s' if sa else 'u'}x{pb}{'s' if sb else 'u'}"


def operands(n: Node) -> list:
    """A product's operands as ``(width, signed)``, the one of more pieces
    first (the wider, of two alike the signed)."""
    return sorted(((a.width, a.signed) for a in n.args),
                  key=lambda ws: (len(chunks(*ws)), ws[1], ws[0]), reverse=True)


def ordered(n: Node) -> tuple:
    """A product's operand nodes in :func:`operands`' order."""
    x, y = n.args
    key = (len(chunks(x.width, x.signed)), x.signed, x.width)
    return (x, y) if key >= (len(chunks(y.width, y.signed)), y.signed, y.width) else (y, x)


def chunks(width: int, signed: bool) -> list:
    """An operand's pieces, each a DSP tile's 18-bit operand: ``[(offset,
    bits, signed), ...]``, low first. Unsigned words in 18-bit pieces;
    signed words in unsigned 17-bit pieces with a signed top of up to 18
    bits."""
    if not signed:
        return [(o, min(TILE_BITS, width - o), False) for o in range(0, width, TILE_BITS)]
    out, o = [], 0
    while width - o > TILE_BITS:
        out.append((o, TILE_BITS - 1, False))
        o += TILE_BITS - 1
    return [*out, (o, width - o, True)]


def mul_tiles(n: Node) -> int:
    """DSP tiles of a product's multiplier."""
    (wa, sa), (wb, sb) = operands(n)
    return len(chunks(wa, sa)) * len(chunks(wb, sb))


def mul_latency(n: Node) -> int:
    """Cycles from a product's start to the first that reads it: operands
    registered, partial products registered, then a registered level of
    adders per halving of their number."""
    return 2 + math.ceil(math.log2(mul_tiles(n)))


def delay_ns(n: Node) -> float:
    """The estimated delay of a node's own logic (chained kinds)."""
    w = max([n.width] + [a.width for a in n.args])
    op = n.op
    if n.kind in ("wire", "input", "const"):
        return 0.0
    if op in ("add", "sub", "neg", "lt"):
        return _carry(w)
    if op == "eq":
        return LUT_NS * _levels(w, 4)
    if op == "mux":
        return LUT_NS
    if op in ("min", "max"):
        return _carry(w) + LUT_NS
    if op == "bitlen":
        # a tree of log2(w) levels, two to a LUT, and its last multiplexer
        return LUT_NS * (math.ceil(math.log2(max(w, 2)) / 2) + 1)
    if op == "shr":  # (a >> (k - 1)) + 1, halved: an adder of the bits kept, and one
        if n.params[1] is Rounding.TRUNCATE:
            return 0.0
        return _carry(n.args[0].width - n.params[0] + 1) + (
            LUT_NS if n.params[1] is Rounding.CONVERGENT else 0.0)
    if op in ("shr_var", "shl_var"):
        return _round_ns(n)
    raise ScheduleError(f"no delay for {op}")


def split_adder(n: Node, budget_ns: float) -> bool:
    """An adder too wide for a cycle's carry chain: its low half in one
    cycle, registered with its carry, the high half in the next."""
    return n.op in ("add", "sub") and delay_ns(n) > budget_ns


def split_half(n: Node) -> int:
    """The bits of a split adder's first cycle."""
    return n.width // 2


def _split_ns(n: Node) -> float:
    return _carry(n.width - split_half(n) + 1)


def shift_stages(n: Node) -> int:
    """Cycles of a variable shift's multiplexers (before its rounding)."""
    return max(1, math.ceil(n.args[1].hi.bit_length() / LEVELS_PER_CYCLE))


def _round_ns(n: Node, width: int | None = None) -> float:
    # what follows the multiplexers: a rounding increment (shr_var) of
    # `width` bits (all of them by default), or nothing
    if n.op == "shl_var" or n.params[0] is Rounding.TRUNCATE:
        return 0.0
    bits = n.width + 1 if width is None else width
    return _carry(bits) + (LUT_NS if n.params[0] is Rounding.CONVERGENT else 0.0)


def split_rounding(n: Node, budget_ns: float) -> bool:
    """A variable shift's rounding too wide for a cycle: its increment in
    two halves, a cycle each (as :func:`split_adder`)."""
    return n.kind == "shift" and _round_ns(n) > budget_ns


def _shift_timing(n: Node, budget_ns: float) -> tuple[int, float]:
    """A variable shift's cycles from its start to its value, and the
    value's arrival in that cycle."""
    if split_rounding(n, budget_ns):
        return shift_stages(n) + 1, _round_ns(n, n.width + 1 - split_half(n))
    return shift_stages(n), _round_ns(n)


def iterations(n: Node) -> int:
    """Stages of a divider's or root's recurrence: one per quotient (or
    root) bit."""
    if n.op == "rem":
        a, b = n.args
        return max(1, (a.hi // b.lo).bit_length())
    return max(1, n.hi.bit_length())


#: delay of a shared unit's operand multiplexer, in its start cycle
MUX_NS = LUT_NS


def unit_kind(n: Node) -> str:
    """The kind of shared unit a node runs on (``mul...``, ``div`` for
    quotients and remainders, ``isqrt``)."""
    if n.kind == "mul":
        return mul_class(n)
    return "div" if n.op == "rem" else n.op


@dataclass
class Schedule:
    """The placement of a graph's live nodes.

    Attributes
    ----------
    graph, units, budget_ns
    slots : ``{node index: Slot}``
    length : cycles from the first (inputs latched before it) to the last
        that forms an output
    interval : cycles from one run's inputs to the next's: the run, and the
        cycle that latches the inputs
    """

    graph: Graph
    units: Units
    budget_ns: float
    #: cycles between runs of a modulo schedule, or None
    ii: int | None = None
    slots: dict = field(default_factory=dict)
    #: ``{unit kind: units}`` the schedule may use
    counts: dict = field(default_factory=dict)

    @property
    def length(self) -> int:
        return max((self.slots[n.index].cycle for n in self.graph.outputs.values()),
                   default=-1) + 1

    @property
    def interval(self) -> int:
        return self.ii if self.ii else self.length + 1

    @property
    def multiplier_tiles(self) -> int:
        """The DSP tiles of the schedule's multipliers: each class's units
        times its tiles."""
        tiles = {}
        for n in self.graph.live():
            if n.kind == "mul":
                tiles[mul_class(n)] = mul_tiles(n)
        return sum(self.counts[k] * t for k, t in tiles.items())

    def slot_of(self, cycle: int) -> int:
        """The reservation a unit's use in ``cycle`` takes: the cycle, or
        its place in the interval of a modulo schedule."""
        return cycle % self.ii if self.ii else cycle

    def bound(self, kind: str) -> dict:
        """``{unit index: [node, ...]}`` of one kind, in start order."""
        out: dict = {}
        for n in self.graph.live():
            s = self.slots[n.index]
            if s.unit and s.unit[0] == kind:
                out.setdefault(s.unit[1], []).append(n)
        for nodes in out.values():
            nodes.sort(key=lambda n: self.slots[n.index].start)
        return out

    def read_ns(self, arg: Node, cycle: int) -> float:
        """When ``arg``'s value is there in ``cycle``: its arrival in its own
        cycle, 0 (a register) after it."""
        s = self.slots[arg.index]
        if cycle < s.cycle:
            raise ScheduleError(f"{arg!r} is read in cycle {cycle}, before it is formed")
        return s.arrival_ns if cycle == s.cycle else 0.0

    def check(self) -> None:
        """Verify the schedule: operands formed before they are read, every
        cycle's chained logic within the budget, each shared unit's cycles
        taken by one node at a time, and no more units than allowed."""
        taken: dict = {}
        for n in self.graph.live():
            s = self.slots[n.index]
            if n.kind in ("input", "const"):
                continue
            reads = max((self.read_ns(a, s.start) for a in n.args), default=0.0)
            if split_adder(n, self.budget_ns):
                if reads > 0 or s.cycle != s.start + 1 or s.arrival_ns != _split_ns(n):
                    raise ScheduleError(f"{n!r}: a split adder misplaced")
            elif n.kind in ("wire", "alu"):
                if s.start != s.cycle:
                    raise ScheduleError(f"{n!r}: chained logic spans cycles")
                want = reads + delay_ns(n)
                if abs(want - s.arrival_ns) > 1e-9:
                    raise ScheduleError(f"{n!r}: arrival {s.arrival_ns} ns, logic says {want}")
            elif n.kind == "shift":
                if reads > 0 or (s.cycle - s.start, s.arrival_ns) != _shift_timing(
                        n, self.budget_ns):
                    raise ScheduleError(f"{n!r}: shift stages misplaced")
            else:
                if reads + MUX_NS > self.budget_ns:
                    raise ScheduleError(f"{n!r}: operands too late for its unit")
                latency = mul_latency(n) if n.kind == "mul" else iterations(n) + 1
                if s.cycle != s.start + latency:
                    raise ScheduleError(f"{n!r}: result cycle does not match its unit")
                kind = unit_kind(n)
                if s.busy != (s.start,):  # the unit takes its operands in its start cycle
                    raise ScheduleError(f"{n!r}: its unit's reservation is not its start")
                if s.unit is None or s.unit[0] != kind or s.unit[1] >= self.counts[kind]:
                    raise ScheduleError(f"{n!r}: bound to {s.unit}, not one of the units")
                for c in s.busy:
                    if taken.setdefault((s.unit, self.slot_of(c)), n.index) != n.index:
                        raise ScheduleError(f"{n!r}: {s.unit} taken in cycle {c}")
            if s.arrival_ns > self.budget_ns:
                raise ScheduleError(f"{n!r}: {s.arrival_ns:.1f} ns in one cycle, over "
                                    f"{self.budget_ns}")


def _priorities(graph: Graph, live) -> dict:
    """Each node's longest latency to an output (cycles, roughly): the
    list scheduler serves the longest first."""
    est = {}
    for n in live:
        if n.kind == "mul":
            est[n.index] = mul_latency(n)
        elif n.kind == "iter":
            est[n.index] = iterations(n) + 1
        elif n.kind == "shift":
            est[n.index] = shift_stages(n)
        else:
            est[n.index] = delay_ns(n) / BUDGET_NS
    prio = dict.fromkeys(est, 0.0)
    for n in reversed(live):
        here = prio[n.index] + est[n.index]
        for a in n.args:
            prio[a.index] = max(prio[a.index], here)
    return prio


def unit_uses(graph: Graph) -> dict:
    """``{unit kind: operations}`` of the graph's live nodes."""
    uses: dict = {}
    for n in graph.live():
        if n.kind in ("mul", "iter"):
            uses[unit_kind(n)] = uses.get(unit_kind(n), 0) + 1
    return uses


def least_interval(graph: Graph, units: Units) -> int:
    """The shortest interval a modulo schedule of ``graph`` on ``units``
    can have: each unit takes one operation a cycle (a kind given as
    ``None`` does not bound it)."""
    return max([-(-count // units.count(kind)) for kind, count in unit_uses(graph).items()
                if units.count(kind)] + [1])


def schedule(graph: Graph, units: Units = Units(), budget_ns: float = BUDGET_NS,
             interval: int | None = None) -> Schedule:
    """A list schedule of ``graph`` on ``units``: ready nodes in order of
    their longest path to an output, each in the first cycle whose operands
    and unit allow it; with ``interval``, a modulo schedule for a run every
    ``interval`` cycles."""
    if interval is not None and interval < 1:
        raise ScheduleError(f"interval {interval}: runs need at least a cycle each")
    sched = Schedule(graph, units, budget_ns, interval)
    live = graph.live()
    for kind, count in unit_uses(graph).items():
        given = units.count(kind)
        need = -(-count // interval) if interval else 1
        if given is not None and interval and count > given * interval:
            raise ScheduleError(
                f"{count} operations on {kind} units every {interval} cycles need "
                f"{need} of them; the units have {given}")
        sched.counts[kind] = need if given is None else given
    prio = _priorities(graph, live)
    users: dict = {n.index: [] for n in live}
    waiting = {}
    for n in live:
        waiting[n.index] = len({a.index for a in n.args})
        for a in {a.index: a for a in n.args}.values():
            users[a.index].append(n)
    ready = [(-prio[n.index], n.index, n) for n in live if waiting[n.index] == 0]
    heapq.heapify(ready)
    taken: dict = {}  # (kind, unit) -> set of busy cycles
    while ready:
        _, _, n = heapq.heappop(ready)
        sched.slots[n.index] = _place(sched, n, taken)
        for u in users[n.index]:
            waiting[u.index] -= 1
            if waiting[u.index] == 0:
                heapq.heappush(ready, (-prio[u.index], u.index, u))
    sched.check()
    return sched


def _place(sched: Schedule, n: Node, taken: dict) -> Slot:
    budget = sched.budget_ns
    if n.kind in ("input", "const"):
        return Slot(-1, -1, 0.0)
    first = max(sched.slots[a.index].cycle for a in n.args)
    first = max(first, 0)

    def reads(c):
        return max(sched.read_ns(a, c) for a in n.args)

    if split_adder(n, budget):  # from registers, half a cycle, the carry, the other half
        c = first if reads(first) == 0 else first + 1
        return Slot(c, c + 1, _split_ns(n))
    if n.kind in ("wire", "alu"):
        own = delay_ns(n)
        if own > budget:
            raise ScheduleError(f"{n!r}: its logic alone ({own:.1f} ns) is over a cycle's "
                                f"{budget} ns; split it")
        c = first if reads(first) + own <= budget else first + 1
        return Slot(c, c, reads(c) + own)
    if n.kind == "shift":
        c = first if reads(first) == 0 else first + 1
        cycles, arrival = _shift_timing(n, budget)
        return Slot(c, c + cycles, arrival)
    # a shared unit: the first cycle from `first` with operands in time and
    # a unit free for all the cycles it needs
    kind = unit_kind(n)
    count = sched.counts[kind]
    if count == 0:
        raise ScheduleError(f"{n!r} needs a {kind} unit, and the units have none")
    c = first if reads(first) + MUX_NS <= budget else first + 1
    while True:
        cycle = c + (mul_latency(n) if n.kind == "mul" else iterations(n) + 1)
        for u in range(count):
            if sched.slot_of(c) not in taken.setdefault((kind, u), set()):
                taken[(kind, u)].add(sched.slot_of(c))
                return Slot(c, cycle, 0.0, (kind, u), (c,))
        c += 1
