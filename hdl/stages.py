"""Pipeline stages cut into combinational logic by an estimate of its delay.

The setup and the row unit form each record with one deep block of
combinational logic (divisions, square roots, the arc start's series), and
the cycle model gives each a latency of many cycles (``setup_cycles``,
``row_latency``). :class:`Stages` spends that latency on registers: while
it is active, every :func:`arcshade.hdl.fixed.node` is placed in a stage,
the first whose logic the node's delay, added to that of its inputs, keeps
within a budget; its inputs from earlier stages are read through delay
registers. The block becomes a pipeline that takes an input every cycle and
gives its result ``depth`` cycles later, with the same integers.

The delay of an expression is estimated from its operators and widths
(:func:`logic_ns`), in nanoseconds of an ECP5 with its routing: a LUT level,
a carry chain, an 18 x 18 multiplier. It only has to rank paths; nextpnr
measures the result (``docs/synthesis.md``).

The registers have no enable and no reset: a stage holds whatever entered
it a cycle before, so the block is exact for inputs that change in any
cycle, and whoever reads its outputs reads them ``depth`` cycles after the
inputs they belong to.

Where the inputs whose results matter come at least ``interval`` cycles
apart (a row every ``row_interval`` cycles), no two of them are ever in
stages less than ``interval`` apart at once, so the multipliers of such
stages can be one: :class:`Stages` gives the products of each run of
``interval`` stages one set of multipliers, each fed by the stage that
holds such an input (``valid``, carried along the stages), and each
product reads the multiplier's result. The results of the other inputs
are then wrong, and nobody reads them.
"""

from __future__ import annotations

import math
from collections import defaultdict

from amaranth.hdl import Const, Module, Mux, Signal, Value, unsigned
from amaranth.hdl._ast import Concat, Operator, Part, Slice, SwitchValue
from amaranth.hdl._xfrm import ValueTransformer

__all__ = ["Stages", "active", "aligned", "pipelined", "in_last_stage", "logic_ns",
           "multiplier_tiles", "MIN_STAGE_NS"]

#: a LUT level with the routing into it
LUT_NS = 1.5
#: a carry chain's entry, and each bit it runs through
CARRY_NS, CARRY_BIT_NS = 1.5, 0.08
#: an 18 x 18 multiplier with the routing to and from it
MULT_NS = 6.0
#: the operand width one multiplier takes
MULT_BITS = 18

#: the least estimated delay a stage is given: about the period of a bare
#: registered multiplier on the device, which no stage could beat
MIN_STAGE_NS = 6.0

#: how far the products of a block that shares its multipliers may crowd
#: a stage, tried in turn: so many times their even share of the stages
SPREAD = (1.25, 1.6)

_active: list[Stages] = []


def active() -> Stages | None:
    """The innermost active :class:`Stages`, or None."""
    return _active[-1] if _active else None


def _carry(width: int) -> float:
    return CARRY_NS + CARRY_BIT_NS * width


def _levels(width: int, fan_in: int) -> int:
    return max(1, math.ceil(math.log(max(width, 2), fan_in)))


def _signed_width(v: Value) -> int:
    # the width of a value as a signed operand, as the multipliers take it
    return len(v) + (0 if v.shape().signed else 1)


def multiplier_tiles(product: Operator) -> int:
    """The 18 x 18 multipliers a product maps to, as yosys's ``mul2dsp``
    splits it for the ECP5 (0 for a product that maps to logic: by a power
    of two, or by one bit)."""
    if product.operator != "*" or any(
            isinstance(o, Const) and o.value >= 0 and o.value & (o.value - 1) == 0
            for o in product.operands):
        return 0  # yosys makes a product by a power of two a shift
    return _slot_tiles([[o] for o in product.operands])


def _slot_tiles(slots) -> int:
    """The 18 x 18 multipliers of a product whose two operands each take
    one of the values of their slot (``[[a, ...], [b, ...]]``, through a
    multiplexer where there are several)."""
    signed_ = [any(o.shape().signed for o in slot) for slot in slots]
    # a multiplexer's shape holds every value; an unsigned operand of a
    # signed product has a sign bit more
    a, b = (max(len(o) + (sg and not o.shape().signed) for o in slot) + (any(signed_) and not sg)
            for slot, sg in zip(slots, signed_, strict=True))
    return _pieces(a) * _pieces(b) if min(a, b) >= 2 else 0


def _pieces(width: int) -> int:
    # mul2dsp cuts an operand into 18-bit pieces; a last piece of one bit
    # becomes logic
    return width // MULT_BITS + (width % MULT_BITS >= 2)


def _wide_first(product: Operator) -> tuple[Value, Value]:
    # a product's operands, the wider (as a signed operand) first
    a, b = product.operands
    return (a, b) if _signed_width(a) >= _signed_width(b) else (b, a)


def _operator_ns(v: Operator) -> float:
    # (a product's tiles here are a rougher count than multiplier_tiles:
    # kept as it was, so that the budgets and the cuts stay where they are)
    op = v.operator
    widths = [len(o) for o in v.operands]
    w = max(widths)
    if op in ("u", "s"):
        return 0.0
    if op in ("+", "-", "<", "<=", ">", ">="):
        return _carry(w)
    if op == "*":
        a, b = widths
        if min(a, b) <= 2:
            return _carry(max(a, b))
        tiles = math.ceil(a / (MULT_BITS - 1)) * math.ceil(b / (MULT_BITS - 1))
        # several tiles sum their partial products in an adder tree
        return MULT_NS + _carry(a + b) * math.ceil(math.log2(tiles)) if tiles > 1 else MULT_NS
    if op in ("==", "!="):
        return LUT_NS * _levels(w, 2)
    if op in ("b", "r|", "r&", "r^"):
        return LUT_NS * _levels(w, 4)
    if op in ("<<", ">>"):
        shift = v.operands[1]
        return 0.0 if isinstance(shift, Const) else LUT_NS * len(shift)
    if op in ("&", "|", "^", "~"):
        return LUT_NS / 2
    return _carry(w)  # division and the rest: at least a carry chain


def _operands(v: Value) -> list:
    """The values an expression node reads (none for a signal or constant)."""
    if isinstance(v, (Const, Signal)):
        return []
    if isinstance(v, Slice):
        return [v.value]
    if isinstance(v, Concat):
        return list(v.parts)
    if isinstance(v, Part):
        return [v.value, v.offset]
    if isinstance(v, SwitchValue):
        return [v.test, *(c for _, c in v.cases if c is not None)]
    if isinstance(v, Operator):
        return list(v.operands)
    raise TypeError(f"no delay estimate for {type(v).__name__}")


def _own_ns(v: Value, shared: bool) -> float:
    """The delay an expression node adds to that of its operands."""
    if isinstance(v, Part):
        return LUT_NS * len(v.offset)
    if isinstance(v, SwitchValue):
        return LUT_NS * _levels(len(v.cases), 2)
    if isinstance(v, Operator):
        # a shared multiplier's operands pass a multiplexer
        mux = LUT_NS if shared and multiplier_tiles(v) else 0.0
        return _operator_ns(v) + mux
    return 0.0  # slices and concatenations are wiring


def logic_ns(value, arrival, shared: bool = False) -> float:
    """The estimated delay of ``value`` from its signals, whose own arrival
    (ns into the stage) ``arrival(signal)`` gives; with ``shared``, of
    multipliers that take their operands through a multiplexer."""
    v = Value.cast(value)
    if isinstance(v, Signal):
        return arrival(v)
    if isinstance(v, Const):
        return 0.0
    return (max((logic_ns(o, arrival, shared) for o in _operands(v)), default=0.0)
            + _own_ns(v, shared))


def _path_ns(value, shared: bool, leaves: dict, above: float = 0.0) -> float:
    """:func:`logic_ns` taken apart: fills ``leaves`` with the longest delay
    from each signal ``value`` reads (by id) to its result, ``above`` added,
    and returns the delay with every signal arriving at 0. The delay with
    arrivals is then :func:`_arrival_ns` (``logic_ns`` but for rounding:
    it sums the same delays in another order)."""
    v = Value.cast(value)
    if isinstance(v, Signal):
        leaves[id(v)] = max(leaves.get(id(v), 0.0), above)
        return above
    if isinstance(v, Const):
        return above
    above += _own_ns(v, shared)
    return max((_path_ns(o, shared, leaves, above) for o in _operands(v)), default=above)


def _arrival_ns(own: float, leaves, arrival) -> float:
    """A node's delay from :func:`_path_ns`'s ``own`` and ``leaves`` (pairs
    of a signal's id and its delay to the result), its signals arriving at
    ``arrival(id)``."""
    return max([own] + [arrival(r) + ns for r, ns in leaves])


def _placement(stage: int, arrival, own: float, leaves, tiles: int, budget: float,
               tiles_per_stage: float, stage_tiles) -> tuple[int, float]:
    """Where a node goes, at the latest ``stage`` of its reads: ``(stage,
    ns into it)``. One function for :meth:`Stages.node` and the replay of
    :meth:`_Probe.depth_at`, so that the two place alike, to the bit."""
    ns = _arrival_ns(own, leaves, arrival)
    if ns > budget and any(arrival(r) > 0 for r, _ in leaves):
        # it ends too late in this stage: it starts the next one
        stage, ns = stage + 1, own
    while tiles and stage_tiles[stage] and stage_tiles[stage] + tiles > tiles_per_stage:
        # the stage's multipliers are taken: a later stage's share
        stage, ns = stage + 1, own
    return stage, ns


def _tiles(value) -> int:
    """The 18 x 18 multipliers of the products in an expression."""
    v = Value.cast(value)
    own = multiplier_tiles(v) if isinstance(v, Operator) else 0
    return own + sum(_tiles(o) for o in _operands(v))


def _signals(value, out: dict) -> dict:
    """The signals ``value`` reads, by id."""
    v = Value.cast(value)
    if isinstance(v, Signal):
        out[id(v)] = v
    for o in _operands(v):
        _signals(o, out)
    return out


def _leaves(values):
    """The values of nested dicts and lists of them."""
    if isinstance(values, dict):
        values = list(values.values())
    if isinstance(values, (list, tuple)):
        for v in values:
            yield from _leaves(v)
    else:
        yield values


def _map_signals(values, f):
    """``values`` (nested dicts and lists of signals and constants) with
    ``f`` applied to each signal: the same nesting, constants as they are."""
    if isinstance(values, dict):
        return {k: _map_signals(v, f) for k, v in values.items()}
    if isinstance(values, list):
        return [_map_signals(v, f) for v in values]
    return values if isinstance(values, Const) else f(values)


class _Substitute(ValueTransformer):
    """Reads of signals from stages before ``stage`` through their delay
    registers: of the bits read only (a field of a record, not the record)."""

    def __init__(self, stages: Stages, stage: int):
        self.stages = stages
        self.stage = stage

    def on_Signal(self, value):
        if self.stages._stage(value) == self.stage:
            return value
        return self.stages._copy(value, 0, len(value), self.stage)

    def on_Slice(self, value):
        inner = value.value
        if isinstance(inner, Signal) and self.stages._stage(inner) != self.stage:
            return self.stages._copy(inner, value.start, value.stop, self.stage)
        return super().on_Slice(value)


class _Products(ValueTransformer):
    """Each product an 18 x 18 multiplier takes, as a signal that
    :meth:`Stages.share` drives from a multiplier of ``stage``'s run."""

    def __init__(self, stages: Stages, stage: int, name: str):
        self.stages = stages
        self.stage = stage
        self.name = name

    def on_Operator(self, value):
        value = super().on_Operator(value)
        if not multiplier_tiles(value):
            return value
        product = Signal(value.shape(), name=f"{self.name}_product")
        self.stages._products.append((product, value, self.stage))
        self.stages._where[id(product)] = (product, self.stage, 0.0)
        return product


class _Grouping:
    """Products (``[(signal, a * b, stage), ...]``) on multipliers shared
    by stages less than ``interval`` apart: ``groups`` maps a multiplier to
    its products' indices, ``feeds`` to the multipliers whose operands its
    result reaches within a stage."""

    def __init__(self, products, reads, interval: int):
        self.products = products
        self.interval = interval
        self.groups = {k: [k] for k in range(len(products))}
        self.feeds = {k: set() for k in self.groups}
        for k, read in enumerate(reads):
            for d in read:
                self.feeds[d].add(k)

    def cost(self, members) -> int:
        """The 18 x 18 multipliers of one multiplier for ``members``, its
        operands multiplexed (each product's wider operand first)."""
        return _slot_tiles(list(zip(*(_wide_first(self.products[k][1]) for k in members),
                                    strict=True)))

    def multipliers(self) -> int:
        return sum(self.cost(members) for members in self.groups.values())

    def stages(self, g) -> set:
        return {self.products[k][2] for k in self.groups[g]}

    def saving(self, g, h) -> int:
        """What merging ``g`` and ``h`` saves (0 where they may not merge:
        a stage in both, stages ``interval`` apart, or a loop)."""
        here, there = self.stages(g), self.stages(h)
        both = here | there
        if here & there or max(both) - min(both) >= self.interval or \
                self._reaches(g, h) or self._reaches(h, g):
            return 0
        members = self.groups[g] + self.groups[h]
        return self.cost(self.groups[g]) + self.cost(self.groups[h]) - self.cost(members)

    def merge(self, g, h) -> None:
        self.groups[g] += self.groups.pop(h)
        self.feeds[g] |= self.feeds.pop(h)
        for out in self.feeds.values():
            if h in out:
                out.discard(h)
                out.add(g)

    def _reaches(self, a, b) -> bool:
        seen, todo = set(), list(self.feeds[a])
        while todo:
            g = todo.pop()
            if g == b:
                return True
            if g not in seen:
                seen.add(g)
                todo.extend(self.feeds[g])
        return False

    def by_savings(self) -> None:
        while True:
            by_stage = defaultdict(set)
            for g in self.groups:
                for stage in self.stages(g):
                    by_stage[stage].add(g)
            merges = set()
            for g in self.groups:
                here = self.stages(g)
                for stage in range(max(here) - self.interval + 1, min(here) + self.interval):
                    merges |= {(-saving, g, h) for h in by_stage[stage]
                               if h > g and (saving := self.saving(g, h)) > 0}
            merged = set()
            for _, g, h in sorted(merges):
                if not merged & {g, h} and self.saving(g, h) > 0:
                    merged |= {g, h}
                    self.merge(g, h)
            if not merged:
                return

    def by_stages(self) -> None:
        order = sorted(self.groups, key=lambda k: (self.products[k][2],
                                                   -multiplier_tiles(self.products[k][1])))
        open_: list = []
        for k in order:
            stage = self.products[k][2]
            open_ = [g for g in open_ if min(self.stages(g)) > stage - self.interval]
            gains = [(self.saving(g, k), g) for g in open_]
            gain, g = max(gains, key=lambda x: (x[0], -x[1]), default=(0, None))
            if gain > 0:
                self.merge(g, k)
            else:
                open_.append(k)


class Stages:
    """Registers cut into the logic that :func:`~arcshade.hdl.fixed.node`
    forms while this is active (``with stages:``).

    Parameters
    ----------
    m : the module whose ``sync`` domain holds the registers
    budget_ns : the estimated delay one stage may hold (``math.inf``: no
        registers, the block as it was)
    interval : the fewest cycles between two inputs whose results are read
        (1: every cycle's); from 2, the stages of each run of ``interval``
        share their multipliers (:meth:`share`)
    valid : ``Signal(1)``, with ``interval`` from 2: high in the cycles of
        those inputs
    tiles_per_stage : with ``interval`` from 2, the multipliers a stage's
        products may take before a node with more starts a later stage:
        products spread over the stages that share them

    Attributes
    ----------
    depth : the latest stage any node is in: the pipeline's latency so far
    registers : bits of the delay registers placed
    longest_ns : the longest estimated path within a stage
    tiles : the 18 x 18 multipliers of the products placed, unshared
    multipliers : the 18 x 18 multipliers of the products that share, and
        of those products alone (:meth:`share`; with its ``outputs``, of the
        products they read)
    """

    def __init__(self, m: Module, budget_ns: float, interval: int = 1,
                 valid: Signal | None = None, tiles_per_stage: float = math.inf):
        if interval > 1 and valid is None:
            raise ValueError("stages that share multipliers need the inputs' valid signal")
        self.m = m
        self.budget = budget_ns
        self.interval = interval
        self.valid = valid
        self.tiles_per_stage = tiles_per_stage if interval > 1 else math.inf
        self.tiles = 0
        self._stage_tiles: dict[int, int] = defaultdict(int)
        self._inexact: set[int] = set()  # signals whose value shared multipliers form
        self.depth = 0
        self.registers = 0
        self.longest_ns = 0.0
        self.multipliers = (0, 0)
        self._where: dict[int, tuple[Signal, int, float]] = {}  # id -> (signal, stage, ns)
        self._copies: dict[tuple[int, int], Signal] = {}
        self._sources: dict[int, Value] = {}  # register id -> what it copies
        self._products: list[tuple[Signal, Operator, int]] = []
        self._exprs: dict[int, tuple[Value, int]] = {}  # node id -> (expression, stage)

    def __enter__(self):
        _active.append(self)
        return self

    def __exit__(self, *exc):
        _active.remove(self)

    def _stage(self, sig: Signal) -> int:
        entry = self._where.get(id(sig))
        return entry[1] if entry else 0

    def _copy(self, sig: Signal, start: int, stop: int, stage: int) -> Value:
        """Bits ``start:stop`` of ``sig`` as seen in ``stage``: through
        ``stage - own`` registers."""
        whole = (start, stop) == (0, len(sig))
        if stage == self._stage(sig):
            return sig if whole else sig[start:stop]
        key = (id(sig), start, stop, stage)
        if key not in self._copies:
            prev = self._copy(sig, start, stop, stage - 1)
            shape = sig.shape() if whole else unsigned(stop - start)
            # a data copy needs no reset: what reads it is qualified by the
            # valid bit, whose copies do reset
            reg = Signal(shape, name=f"{sig.name}_s{stage}", reset_less=sig is not self.valid)
            if id(sig) in self._inexact:
                self._inexact.add(id(reg))
            self.m.d.sync += reg.eq(prev)
            self._sources[id(reg)] = prev
            self.registers += stop - start
            self._copies[key] = reg
            self._where[id(reg)] = (reg, stage, 0.0)
        return self._copies[key]

    def node(self, m: Module, expr: Value, shape, name: str) -> Signal:
        """``expr`` as a signal in the first stage that holds it."""
        reads = list(_signals(expr, {}).values())
        start = max((self._stage(s) for s in reads), default=0)

        def arrival(r):
            entry = self._where.get(r)
            return entry[2] if entry and entry[1] == start else 0.0

        shared = self.interval > 1
        leaves: dict[int, float] = {}
        own = _path_ns(expr, shared, leaves)
        tiles = _tiles(expr)
        inexact = any(id(s) in self._inexact for s in reads)
        stage, ns = _placement(start, arrival, own, leaves.items(), tiles, self.budget,
                               self.tiles_per_stage, self._stage_tiles)
        if any(self._stage(s) != stage for s in reads):
            expr = _Substitute(self, stage).on_value(expr)
        if shared:
            expr = _Products(self, stage, name).on_value(expr)
            inexact = inexact or tiles > 0
        self.tiles += tiles
        self._stage_tiles[stage] += tiles
        sig = Signal(shape, name=name)
        if inexact:
            self._inexact.add(id(sig))
        m.d.comb += sig.eq(expr)
        self._where[id(sig)] = (sig, stage, ns)
        self._exprs[id(sig)] = (expr, stage)
        self.depth = max(self.depth, stage)
        self.longest_ns = max(self.longest_ns, ns)
        return sig

    def place(self, sig: Signal, stage: int | None = None) -> Signal:
        """Say that ``sig``, a register the caller drives from signals of
        ``stage`` (default: :attr:`depth`), is seen in that stage: nodes
        that read it read it there."""
        stage = self.depth if stage is None else stage
        self._where[id(sig)] = (sig, stage, 0.0)
        return sig

    def share(self, outputs=None) -> None:
        """Drive each product with a multiplier that products of stages
        less than ``interval`` apart share, one of each stage at most.
        With ``outputs`` (as :meth:`align` returns them), only the products
        they read share: one that nothing reads keeps a multiplier of its
        own, which synthesis removes.

        Two groupings are formed, each from a multiplier per product, and
        the one with fewer 18 x 18 multipliers is kept (counted as
        :func:`multiplier_tiles` counts them, on the multiplexed operands):

        * by savings: round by round, two multipliers whose stages fit in
          one run of ``interval`` merge, the largest saving first, until no
          merge saves any (near the best pairing at ``interval`` 2);
        * by stages: stage by stage, the largest product first, each joins
          the open multiplier it saves most on (which keeps runs of three
          or more stages together).

        Two never merge where one's result reaches the other's operands,
        however indirectly: two multipliers each fed by the other's result
        would be a combinational loop, whichever input their multiplexers
        select. A multiplier takes the operands of the stage that holds a
        valid input: of its first stage unless a later one does (so that it
        selects by registers alone, never by the handshake that makes an
        input valid)."""
        live = self._read_by(outputs) if outputs is not None else None
        products = []
        for product in self._products:
            if live is None or id(product[0]) in live:
                products.append(product)
            else:
                self._multiplier([(product[2], product[:2])])
        index = {id(p): k for k, (p, _, _) in enumerate(products)}
        memo: dict[int, set] = {}
        reads = [{index[d] for d in self._products_read(value, stage, index, memo)}
                 for _, value, stage in products]
        made = [_Grouping(products, reads, self.interval) for _ in range(2)]
        made[0].by_savings()
        made[1].by_stages()
        best = min(made, key=_Grouping.multipliers)
        shared = 0
        for members in best.groups.values():
            members.sort(key=lambda k: products[k][2])
            shared += multiplier_tiles(self._multiplier(
                [(products[k][2], products[k][:2]) for k in members]))
        self.multipliers = (shared, sum(multiplier_tiles(v) for _, v, _ in products))

    def _read_by(self, outputs) -> set:
        """The ids of the signals that ``outputs`` read, through logic and
        registers."""
        values = {id(p): v for p, v, _ in self._products}
        todo, seen = [], set()
        for value in _leaves(outputs):
            todo.extend(_signals(value, {}).values())
        while todo:
            sig = todo.pop()
            if id(sig) in seen:
                continue
            seen.add(id(sig))
            for source in (self._exprs.get(id(sig), (None,))[0], self._sources.get(id(sig)),
                           values.get(id(sig))):
                if source is not None:
                    todo.extend(_signals(source, {}).values())
        return seen

    def _products_read(self, value, stage: int, products, memo: dict) -> set:
        """The ids of the product signals (of ``products``, ids) that the
        operands of ``value`` read within ``stage``, through its logic (not
        through registers)."""
        def reads(v) -> set:
            v = Value.cast(v)
            if not isinstance(v, Signal):
                return set().union(*(reads(o) for o in _operands(v)))
            key = id(v)
            if key not in memo:
                entry = self._exprs.get(key)
                if key in products:
                    memo[key] = {key}
                elif entry is None or entry[1] != stage:
                    memo[key] = set()  # a register, or an input
                else:
                    memo[key] = reads(entry[0])
            return memo[key]

        return set().union(*(reads(o) for o in _operands(Value.cast(value))))

    def _multiplier(self, group) -> Operator:
        """One multiplier for products ``[(stage, (signal, a * b)), ...]``
        of distinct stages: its ``a * b`` expression."""
        (_, (_, first)), *later = group
        a, b = _wide_first(first)
        for stage, (_, value) in later:
            here = self._copy(self.valid, 0, 1, stage)
            a_s, b_s = _wide_first(value)
            a, b = Mux(here, a_s, a), Mux(here, b_s, b)
        product = a * b
        # each product's bits are the low bits of the wider one
        self.m.d.comb += [signal.eq(product) for _, (signal, _) in group]
        return product

    def signals(self, values):
        """``values`` (a value, or nested dicts and lists of them) with each
        expression but a constant made a node (which may deepen the
        pipeline)."""
        if isinstance(values, dict):
            return {k: self.signals(v) for k, v in values.items()}
        if isinstance(values, (list, tuple)):
            return [self.signals(v) for v in values]
        v = Value.cast(values)
        if isinstance(v, (Const, Signal)):
            return v
        return self.node(self.m, v, v.shape(), "aligned")

    def align(self, values, stage: int | None = None):
        """``values`` (as for :meth:`signals`) as seen in ``stage`` (default:
        :attr:`depth`, once they are signals): each through the registers
        that bring it there."""
        values = self.signals(values)
        stage = self.depth if stage is None else stage

        def at(v):
            if self._stage(v) > stage:
                raise ValueError(f"{v.name} is formed in stage {self._stage(v)}, after {stage}")
            return self._copy(v, 0, len(v), stage)

        return _map_signals(values, at)


def aligned(values):
    """``values`` as the active :class:`Stages` sees them in its last stage
    (:meth:`Stages.align`), or as they are when none is active."""
    stages = active()
    return values if stages is None else stages.align(values)


def in_last_stage(*signals) -> None:
    """:meth:`Stages.place` of each signal in the active :class:`Stages`'s
    last stage, if one is active."""
    stages = active()
    if stages is not None:
        for s in signals:
            stages.place(s)


class _Probe(Stages):
    """A build without registers that records where each node's inputs come
    from, so that :meth:`depth_at` gives the depth a cut of the same logic
    at another budget would reach, as :class:`Stages` would place it,
    without building it (:func:`pipelined` searches its budget so).

    ``shared``: the delays as a cut with ``interval`` from 2 estimates them.
    """

    def __init__(self, shared: bool):
        super().__init__(_scratch(), math.inf)
        self._shared = shared
        # ("node", id, ((read id, ns to the result), ...), ns from 0, tiles),
        # ("place", id, stage or None), ("view", id, id of what it aligns, stage or None)
        self._trace: list[tuple] = []

    def node(self, m: Module, expr: Value, shape, name: str) -> Signal:
        expr = Value.cast(expr)
        leaves: dict[int, float] = {}
        own = _path_ns(expr, self._shared, leaves)
        sig = super().node(m, expr, shape, name)
        self._trace.append(("node", id(sig), tuple(leaves.items()), own, _tiles(expr)))
        return sig

    def place(self, sig: Signal, stage: int | None = None) -> Signal:
        self._trace.append(("place", id(sig), stage))
        return super().place(sig, stage)

    def align(self, values, stage: int | None = None):
        # a cut reads aligned values through registers of their own, so
        # each gets a signal of its own here (wired to the value: no
        # registers, and the same arrival, as without the probe)
        def view(v):
            w = Signal(v.shape(), name=f"{v.name}_aligned")
            self.m.d.comb += w.eq(v)
            self._where[id(w)] = (w, *self._where.get(id(v), (v, 0, 0.0))[1:])
            self._trace.append(("view", id(w), id(v), stage))
            return w

        return _map_signals(self.signals(values), view)

    def depth_at(self, budget_ns: float, tiles_per_stage: float = math.inf) -> int:
        """The :attr:`~Stages.depth` of :class:`Stages` at ``budget_ns``
        and ``tiles_per_stage`` on the recorded logic: :meth:`Stages.node`'s
        placement, replayed on the record."""
        if not self._shared:
            tiles_per_stage = math.inf  # as Stages takes it at interval 1
        where: dict[int, tuple[int, float]] = {}  # id -> (stage, ns into it)
        stage_tiles: dict[int, int] = defaultdict(int)
        depth = 0
        for event in self._trace:
            if event[0] == "node":
                _, sid, leaves, own, tiles = event
                start = max((where.get(r, (0, 0.0))[0] for r, _ in leaves), default=0)

                def arrival(r, start=start):
                    entry = where.get(r, (0, 0.0))
                    return entry[1] if entry[0] == start else 0.0

                stage, ns = _placement(start, arrival, own, leaves, tiles, budget_ns,
                                       tiles_per_stage, stage_tiles)
                stage_tiles[stage] += tiles
                where[sid] = (stage, ns)
                depth = max(depth, stage)
            elif event[0] == "place":
                _, sid, stage = event
                where[sid] = (depth if stage is None else stage, 0.0)
            else:  # an aligned value: itself in its own stage, else a register
                _, sid, source, stage = event
                stage = depth if stage is None else stage
                entry = where.get(source, (0, 0.0))
                if entry[0] > stage:  # as Stages.align refuses it
                    raise ValueError(f"a value formed in stage {entry[0]} is aligned to "
                                     f"stage {stage}, before it")
                where[sid] = entry if entry[0] == stage else (stage, 0.0)
        return depth


def _scratch() -> Module:
    m = Module()
    m._MustUse__silence = True  # a trial build, never elaborated
    return m


#: the budget :func:`pipelined` found, by its caller's key: elaborating the
#: same block again builds it once
_budgets: dict = {}
#: the same beyond this process, or None: a mapping with ``get`` and item
#: assignment, from the key's text to ``(budget, per_stage)``.
#: :mod:`arcshade.sim.build_cache` keeps one in the build cache, so that a new
#: process builds a block once instead of searching for its budget again
kept_budgets = None


def _cut(build, stages: int, budget: float, interval: int, valid, per_stage: float):
    """A build of ``build`` cut by :class:`Stages`: ``(module, outputs,
    cut)``, or None where it needs more than ``stages`` stages."""
    m = _scratch()
    with Stages(m, budget, interval, valid, per_stage) as cut:
        out = cut.signals(build(m))
        if cut.depth > stages:
            return None
        return m, cut.align(out, stages), cut


def pipelined(build, stages: int, key=None, interval: int = 1, valid: Signal | None = None):
    """``build(m)`` (which forms its logic with :func:`~arcshade.hdl.fixed.node`
    into ``m`` and returns its outputs: values, or nested dicts and lists of
    them) cut into ``stages + 1`` stages at most, as evenly as the estimate
    allows and no finer than :data:`MIN_STAGE_NS`: ``(module, outputs,
    cut)``. The outputs are read exactly ``stages`` cycles after the inputs
    they belong to (padded with registers where the logic needs fewer);
    ``cut`` is the :class:`Stages` that placed the registers. ``build`` is
    called more than once (trial builds); whatever it forms beside its
    outputs belongs to the build of the module it was given.

    The budget comes from a first build without registers (its longest
    path, over the stages), and grows by a tenth until the cut fits, as
    that build's record replays it (:class:`_Probe`: one build of the cut
    then, not one per budget tried); with
    ``key`` (hashable: what the logic is built from, with a ``repr`` that
    says all of it), it is remembered, in :data:`kept_budgets` too.

    With ``interval`` from 2 and ``valid``, the cut's multipliers are shared
    (:meth:`Stages.share`): its results are right for inputs in cycles with
    ``valid`` high, at least ``interval`` apart. Where it fits in the same
    budget, a cut that spreads the products over the stages (at most
    :data:`SPREAD` times their even share in a stage) is taken instead: the
    stages that share a multiplier then have products to share it."""
    made = None
    text = f"{key!r} stages={stages} interval={interval}"
    found = None
    if key is not None:
        found = _budgets.get(key)
        if found is None and kept_budgets is not None:
            found = kept_budgets.get(text)
            if found is not None:
                _budgets[key] = found
    budget, per_stage = found or (None, None)
    if budget is not None:
        made = _cut(build, stages, budget, interval, valid, per_stage)
    if made is None:
        with _Probe(shared=interval > 1) as probe:
            out = build(probe.m)
            longest, tiles = probe.longest_ns, probe.tiles
            probe.signals(out)  # as a cut makes its outputs nodes
        budget = max(MIN_STAGE_NS, longest / (stages + 1)) if stages else math.inf
        per_stage = math.inf
        # the search on the probe's record: one build instead of one per try
        while probe.depth_at(budget) > stages:
            budget *= 1.1
        for spread in SPREAD if interval > 1 and stages and tiles else ():
            spread *= tiles / (stages + 1)
            if probe.depth_at(budget, spread) <= stages:
                per_stage = spread
                break
        made = _cut(build, stages, budget, interval, valid, per_stage)
        if made is None:  # never: the replay places as Stages does (tests/test_hdl_stages.py)
            per_stage = math.inf
            while (made := _cut(build, stages, budget, interval, valid, per_stage)) is None:
                budget *= 1.1
    if key is not None and (budget, per_stage) != found:
        # searched for: remember it (a budget read back is not written again)
        _budgets[key] = (budget, per_stage)
        if kept_budgets is not None:
            kept_budgets[text] = (budget, per_stage)
    m, out, cut = made
    cut.share(out)
    m._MustUse__silence = False
    return m, out, cut
