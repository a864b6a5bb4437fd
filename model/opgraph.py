"""Arithmetic as a graph of integer operations: one description that the
golden model evaluates and the RTL schedules.

A :class:`Graph` is built by ordinary Python arithmetic on its
:class:`Node` handles (``a + b``, ``a * b``, ``a.shr(8)``, ``div(a, b)``).
Every node carries the exact range of the integers it can hold, derived
from the ranges of the graph's inputs (interval arithmetic, sound for every
operation here), so its width in logic is known without being written down.

Two consumers read the same graph:

* :func:`evaluate` runs it array-at-a-time on ``int64`` numpy arrays: the
  golden model's integers;
* :mod:`arcshade.model.schedule` binds its operations onto a few shared units
  (multipliers, an iterative divider) under a static schedule, and
  :class:`arcshade.hdl.scheduled_unit.ScheduledUnit` builds that schedule
  as logic, which the tests hold equal to :func:`evaluate` bit for bit.

Operations (the ``kind`` says what hardware a node needs):

========== ======== ===================================================
op         kind     value
========== ======== ===================================================
input      input    a graph input, with a declared range
const      const    an integer
add, sub   alu      ``a + b``, ``a - b``
neg        alu      ``-a``
lt, eq     alu      ``a < b``, ``a == b`` as 0 or 1
mux        alu      ``a if c else b`` (``c`` is 0 or 1)
min, max   alu      elementwise
bitlen     alu      bits of ``a >= 0`` (a leading-one detector)
shr        alu      ``a * 2**-k`` rounded, constant ``k``; ``wire`` when
                    truncating
shl        wire     ``a * 2**k``, constant ``k``
bit        wire     bit ``k`` of ``a``'s two's complement
bound      wire     ``a`` in a word that holds ``lo .. hi``, where the
                    designer knows it stays although the ranges of its
                    operands cannot show it (a lane's tangent scaled by
                    ``sin phi / |T|``); a value outside wraps, as in
                    logic, and ``evaluate(check=True)`` refuses it
low        wire     the low ``k`` bits of ``a`` (where the caller knows
                    the value fits: it names the width, which a range
                    cannot, as in ``v << s`` with ``s`` large only when
                    ``v`` is small)
shr_var    shift    ``a * 2**-s`` rounded, ``0 <= s <= 62``
shl_var    shift    the low ``width`` bits of ``a * 2**s``, ``a >= 0``
mul        mul      ``a * b``
div        iter     ``a // b`` for ``a >= 0``, ``b >= 1``
rem        iter     ``a % b`` for ``a >= 0``, ``b >= 1`` (on a divider)
isqrt      iter     ``floor(sqrt(a))`` for ``a >= 0``
========== ======== ===================================================
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .fixed import INT64_BITS, Rounding, WidthError, bit_length, isqrt, shift_round

__all__ = ["Graph", "Node", "GraphError", "evaluate", "div", "rem", "divmod_floor", "isqrt_of",
           "mux", "minimum", "clip",
           "maximum", "bitlen", "KINDS"]

#: the hardware each operation needs (see the module's table)
KINDS = {
    "input": "input", "const": "const",
    "add": "alu", "sub": "alu", "neg": "alu", "lt": "alu", "eq": "alu", "mux": "alu",
    "min": "alu", "max": "alu", "bitlen": "alu", "shr": "alu",
    "shl": "wire", "bit": "wire", "low": "wire", "bound": "wire",
    "shr_var": "shift", "shl_var": "shift",
    "mul": "mul",
    "div": "iter", "rem": "iter", "isqrt": "iter",
}


class GraphError(ValueError):
    """An operation outside its domain (a divisor that may be zero, a shift
    that may be negative) or a word wider than int64 holds."""


def _sr(v: int, s: int, rounding: Rounding) -> int:
    """:func:`~arcshade.model.fixed.shift_round` of one Python int."""
    if s <= 0 or rounding is Rounding.TRUNCATE:
        return v >> max(s, 0)
    if rounding is Rounding.HALF_UP:
        return (v + (1 << (s - 1))) >> s
    q, r, half = v >> s, v & ((1 << s) - 1), 1 << (s - 1)
    return q + (r > half or (r == half and q & 1))


def _width(lo: int, hi: int) -> tuple[bool, int]:
    """``(signed, bits)`` of the narrowest word holding ``lo .. hi``."""
    if lo < 0:
        return True, max(hi.bit_length(), (-lo - 1).bit_length()) + 1
    return False, max(hi.bit_length(), 1)


@dataclass(eq=False)
class Node:
    """One operation's result in a :class:`Graph`: ``op`` of ``args`` with
    constant ``params``, holding integers in ``lo .. hi``."""

    graph: Graph
    index: int
    op: str
    args: tuple
    params: tuple
    lo: int
    hi: int
    name: str = ""

    # -- what it is -------------------------------------------------------
    @property
    def kind(self) -> str:
        return KINDS[self.op]

    @property
    def signed(self) -> bool:
        return _width(self.lo, self.hi)[0]

    @property
    def width(self) -> int:
        """Bits of its word, sign included."""
        return _width(self.lo, self.hi)[1]

    def __repr__(self) -> str:
        return f"<{self.name or self.op}#{self.index} [{self.lo}, {self.hi}]>"

    # -- arithmetic -------------------------------------------------------
    def _other(self, v) -> Node:
        return v if isinstance(v, Node) else self.graph.const(v)

    def __add__(self, v):
        return self.graph.op("add", self, self._other(v))

    __radd__ = __add__

    def __sub__(self, v):
        return self.graph.op("sub", self, self._other(v))

    def __rsub__(self, v):
        return self.graph.op("sub", self._other(v), self)

    def __neg__(self):
        return self.graph.op("neg", self)

    def __mul__(self, v):
        v = self._other(v)
        for a, b in ((self, v), (v, self)):  # a product by a power of two is wiring
            if b.op == "const" and b.lo > 0 and b.lo & (b.lo - 1) == 0:
                return a << (b.lo.bit_length() - 1)
            if b.op == "const" and b.lo == 0:
                return self.graph.const(0)
        return self.graph.op("mul", self, v)

    __rmul__ = __mul__

    def __lshift__(self, k):
        if int(k) == 0:
            return self
        return self.graph.op("shl", self, params=(int(k),))

    def __rshift__(self, k):
        return self.shr(k, Rounding.TRUNCATE)

    def shr(self, k, rounding: Rounding = Rounding.HALF_UP) -> Node:
        """``self * 2**-k`` rounded (``k`` a constant or a node)."""
        rounding = Rounding(rounding)
        if isinstance(k, Node):
            return self.graph.op("shr_var", self, k, params=(rounding,))
        if int(k) == 0:
            return self
        return self.graph.op("shr", self, params=(int(k), rounding))

    def shl_var(self, s: Node, width: int) -> Node:
        """The low ``width`` bits of ``self * 2**s``."""
        return self.graph.op("shl_var", self, s, params=(int(width),))

    def bit(self, k: int) -> Node:
        return self.graph.op("bit", self, params=(int(k),))

    def within(self, lo: int, hi: int, name: str) -> Node:
        """``self``, known by design to stay in ``lo .. hi`` (``name`` says
        what it is, for :func:`evaluate`'s message where it does not)."""
        if lo <= self.lo and self.hi <= hi:
            return self
        n = self.graph.op("bound", self, params=(int(lo), int(hi)))
        n.name = n.name or name
        return n

    def low(self, k: int) -> Node:
        """The low ``k`` bits, where the caller knows the value fits them."""
        if self.lo >= 0 and self.hi < (1 << k):
            return self
        return self.graph.op("low", self, params=(int(k),))

    def lt(self, v) -> Node:
        return self.graph.op("lt", self, self._other(v))

    def gt(self, v) -> Node:
        return self.graph.op("lt", self._other(v), self)

    def eq(self, v) -> Node:
        return self.graph.op("eq", self, self._other(v))


def mux(c: Node, a, b) -> Node:
    """``a`` where ``c`` is 1, else ``b``."""
    g = c.graph
    return g.op("mux", c, c._other(a), c._other(b))


def minimum(a: Node, b) -> Node:
    return a.graph.op("min", a, a._other(b))


def maximum(a: Node, b) -> Node:
    return a.graph.op("max", a, a._other(b))


def bitlen(a: Node) -> Node:
    return a.graph.op("bitlen", a)


def div(a: Node, b) -> Node:
    """``a // b`` (floor) for ``a >= 0`` and ``b >= 1``."""
    return a.graph.op("div", a, a._other(b))


def rem(a: Node, b) -> Node:
    """``a % b`` for ``a >= 0`` and ``b >= 1``."""
    return a.graph.op("rem", a, a._other(b))


def divmod_floor(a: Node, b) -> tuple[Node, Node]:
    """``(a // b, a % b)`` with Python's floor rounding for signed ``a`` and
    ``b >= 1``: a negative ``a`` divides ``-a - 1``, whose quotient and
    remainder give ``a``'s as ``-q - 1`` and ``b - 1 - r``."""
    b = a._other(b)
    if a.lo >= 0:
        return div(a, b), rem(a, b)
    neg = a.lt(0)
    # where a < 0 its branch is -a - 1 >= 0: no negative value is selected
    m = mux(neg, -a - 1, a).within(0, max(-a.lo - 1, a.hi), "floor division's dividend")
    q, r = div(m, b), rem(m, b)
    return mux(neg, -q - 1, q), mux(neg, b - 1 - r, r)


def isqrt_of(a: Node) -> Node:
    return a.graph.op("isqrt", a)


# -- each operation's range and values -------------------------------------
def _corners(f, a: Node, b: Node) -> tuple[int, int]:
    vals = [f(x, y) for x in (a.lo, a.hi) for y in (b.lo, b.hi)]
    return min(vals), max(vals)


def _bounds(op: str, args, params) -> tuple[int, int]:
    a = args[0] if args else None
    b = args[1] if len(args) > 1 else None
    if op == "add":
        return a.lo + b.lo, a.hi + b.hi
    if op == "sub":
        return a.lo - b.hi, a.hi - b.lo
    if op == "neg":
        return -a.hi, -a.lo
    if op == "mul":
        if a is b:  # a square
            low = 0 if a.lo <= 0 <= a.hi else min(a.lo * a.lo, a.hi * a.hi)
            return low, max(a.lo * a.lo, a.hi * a.hi)
        return _corners(lambda x, y: x * y, a, b)
    if op in ("lt", "eq", "bit"):
        return 0, 1
    if op == "mux":
        if args[0].lo < 0 or args[0].hi > 1:
            raise GraphError(f"mux: its condition {args[0]!r} is not 0 or 1")
        (lo1, hi1), (lo0, hi0) = (_branch(args[0], args[k], k == 1) for k in (1, 2))
        return min(lo1, lo0), max(hi1, hi0)
    if op == "min":
        return min(a.lo, b.lo), min(a.hi, b.hi)
    if op == "max":
        return max(a.lo, b.lo), max(a.hi, b.hi)
    if op == "bitlen":
        _nonnegative(op, a)
        return a.lo.bit_length(), a.hi.bit_length()
    if op == "shr":
        k, rnd = params
        return _sr(a.lo, k, rnd), _sr(a.hi, k, rnd)
    if op == "shl":
        return a.lo << params[0], a.hi << params[0]
    if op == "low":
        return 0, (1 << params[0]) - 1
    if op == "bound":
        return params[0], params[1]
    if op in ("shr_var", "shl_var"):
        if b.lo < 0 or b.hi > 62:
            raise GraphError(f"{op}: its shift {b!r} may leave 0 .. 62")
        if op == "shr_var":
            return _corners(lambda x, s: _sr(x, s, params[0]), a, b)
        _nonnegative(op, a)
        return 0, min(a.hi << b.hi, (1 << params[0]) - 1)
    if op == "div":
        _nonnegative(op, a)
        if b.lo < 1:
            raise GraphError(f"div: its divisor {b!r} may be below 1")
        return a.lo // b.hi, a.hi // b.lo
    if op == "rem":
        _nonnegative(op, a)
        if b.lo < 1:
            raise GraphError(f"rem: its divisor {b!r} may be below 1")
        return 0, min(b.hi - 1, a.hi)
    if op == "isqrt":
        _nonnegative(op, a)
        return math.isqrt(a.lo), math.isqrt(a.hi)
    raise GraphError(f"no operation {op!r}")


def _branch(c: Node, v: Node, taken: bool) -> tuple[int, int]:
    """The range of a multiplexer's input ``v`` where it is selected (``c``
    is 1 for ``taken``, else 0): narrower than ``v``'s own where ``c``
    compares ``v`` itself with a constant, as in ``mux(m == 0, 1, m)``,
    whose result is at least 1."""
    lo, hi = v.lo, v.hi
    if c.op not in ("eq", "lt") or v not in c.args:
        return lo, hi
    x, y = c.args
    if c.op == "eq" and x is v and y.op == "const" and not taken:
        return lo + (y.lo == lo), hi - (y.lo == hi)
    if c.op == "lt" and x is v and y.op == "const":  # v < K
        return (lo, min(hi, y.lo - 1)) if taken else (max(lo, y.lo), hi)
    if c.op == "lt" and y is v and x.op == "const":  # K < v
        return (max(lo, x.lo + 1), hi) if taken else (lo, min(hi, x.lo))
    return lo, hi


def _nonnegative(op: str, a: Node) -> None:
    if a.lo < 0:
        raise GraphError(f"{op}: its operand {a!r} may be negative")


def _values(op: str, args, params):
    a = args[0] if args else None
    b = args[1] if len(args) > 1 else None
    if op == "add":
        return a + b
    if op == "sub":
        return a - b
    if op == "neg":
        return -a
    if op == "mul":
        return a * b
    if op == "lt":
        return (a < b).astype(np.int64)
    if op == "eq":
        return (a == b).astype(np.int64)
    if op == "bit":
        return (a >> params[0]) & 1
    if op == "mux":
        return np.where(a != 0, b, args[2])
    if op == "min":
        return np.minimum(a, b)
    if op == "max":
        return np.maximum(a, b)
    if op == "bitlen":
        return bit_length(a)
    if op == "shr":
        return shift_round(a, params[0], params[1])
    if op == "shl":
        return a << params[0]
    if op == "low":
        return a & ((1 << params[0]) - 1)
    if op == "bound":
        return a
    if op == "shr_var":
        return shift_round(a, b, params[0])
    if op == "shl_var":
        return (a << b) & ((1 << params[0]) - 1)
    if op == "div":
        return a // np.maximum(b, 1)
    if op == "rem":
        return a % np.maximum(b, 1)
    if op == "isqrt":
        return isqrt(a)
    raise GraphError(f"no operation {op!r}")


@dataclass
class Graph:
    """Operations in the order they were built (a topological order), each
    formed once: building the same operation of the same nodes again gives
    the node already there.

    Attributes
    ----------
    nodes : list of :class:`Node`, ``nodes[i].index == i``
    inputs : ``{name: Node}``; outputs : ``{name: Node}``
    """

    nodes: list = field(default_factory=list)
    inputs: dict = field(default_factory=dict)
    outputs: dict = field(default_factory=dict)
    _formed: dict = field(default_factory=dict, repr=False)

    def _add(self, op, args, params, lo, hi, name="") -> Node:
        signed_, bits = _width(lo, hi)
        if bits - signed_ > INT64_BITS:
            raise WidthError(f"{op} of {', '.join(map(repr, args))} needs {bits} bits, "
                             "more than an int64 holds; narrow the word lengths")
        n = Node(self, len(self.nodes), op, tuple(args), tuple(params), lo, hi, name)
        self.nodes.append(n)
        return n

    def input(self, name: str, lo: int, hi: int) -> Node:
        """A graph input holding integers in ``lo .. hi``."""
        if name in self.inputs:
            raise GraphError(f"input {name!r} declared twice")
        if lo > hi:
            raise GraphError(f"input {name!r}: empty range {lo} .. {hi}")
        n = self._add("input", (), (name,), int(lo), int(hi), name)
        self.inputs[name] = n
        return n

    def const(self, v: int) -> Node:
        v = int(v)
        key = ("const", (), (v,))
        if key not in self._formed:
            self._formed[key] = self._add("const", (), (v,), v, v)
        return self._formed[key]

    def op(self, op: str, *args: Node, params=()) -> Node:
        """The node of ``op`` on ``args``: a constant where they all are,
        else formed (once)."""
        if any(a.graph is not self for a in args):
            raise GraphError(f"{op}: operands from another graph")
        if args and all(a.op == "const" for a in args):
            value = _values(op, [np.int64(a.lo) for a in args], params)
            return self.const(int(value))
        if op in ("lt", "eq"):  # a comparison the ranges decide
            a, b = args
            if op == "lt" and (a.hi < b.lo or a.lo >= b.hi):
                return self.const(int(a.hi < b.lo))
            if op == "eq" and (a.hi < b.lo or b.hi < a.lo):
                return self.const(0)
        if op == "mux" and args[0].op == "const":
            return args[1] if args[0].lo else args[2]
        if op in ("min", "max"):  # an extreme the ranges decide
            a, b = args
            if a.lo >= b.hi or a.hi <= b.lo:
                low, high = (b, a) if a.lo >= b.hi else (a, b)
                return high if op == "max" else low
        key = (op, tuple(a.index for a in args), tuple(params))
        if key not in self._formed:
            lo, hi = _bounds(op, args, params)
            self._formed[key] = self._add(op, args, params, lo, hi)
        return self._formed[key]

    def output(self, name: str, value: Node) -> Node:
        if name in self.outputs:
            raise GraphError(f"output {name!r} declared twice")
        value = value if isinstance(value, Node) else self.const(value)
        self.outputs[name] = value
        return value

    def live(self) -> list:
        """The nodes the outputs read, in order."""
        seen = set()
        todo = list(self.outputs.values())
        while todo:
            n = todo.pop()
            if n.index not in seen:
                seen.add(n.index)
                todo.extend(n.args)
        return [n for n in self.nodes if n.index in seen]


def _wrap(v, lo: int, hi: int):
    """``v`` in the two's-complement word of ``lo .. hi``."""
    signed_, bits = _width(lo, hi)
    low = v & ((1 << bits) - 1) if bits < 64 else v
    if signed_ and bits < 64:
        low = np.where(low >= 1 << (bits - 1), low - (1 << bits), low)
    return low


def evaluate(graph: Graph, inputs: dict, check: bool = False) -> dict:
    """The graph's outputs for arrays of its inputs.

    Parameters
    ----------
    graph : Graph
    inputs : ``{name: int64 array}``, one per graph input, broadcastable
    check : also verify that every node's values lie in its range (a test
        of the range analysis, and of the designer's bounds; costs a
        comparison per node)

    Returns
    -------
    ``{name: int64 array}`` per output, of the inputs' broadcast shape
    """
    missing = set(graph.inputs) - set(inputs)
    if missing:
        raise GraphError(f"inputs missing: {', '.join(sorted(missing))}")
    shape = np.broadcast_shapes(*(np.shape(v) for v in inputs.values())) if inputs else ()
    vals: dict[int, np.ndarray] = {}
    for n in graph.live():
        if n.op == "input":
            v = np.broadcast_to(np.asarray(inputs[n.params[0]], dtype=np.int64), shape)
            if np.any((v < n.lo) | (v > n.hi)):
                raise GraphError(f"input {n.params[0]!r} outside its range {n.lo} .. {n.hi}")
        elif n.op == "const":
            v = np.full(shape, n.lo, dtype=np.int64)
        else:
            v = np.asarray(_values(n.op, [vals[a.index] for a in n.args], n.params),
                           dtype=np.int64)
            if n.op == "bound":
                if check and np.any((v < n.lo) | (v > n.hi)):
                    raise AssertionError(f"{n.name}: values {v.min()} .. {v.max()} outside "
                                         f"the {n.lo} .. {n.hi} its word holds")
                v = _wrap(v, n.lo, n.hi)
            elif check and np.any((v < n.lo) | (v > n.hi)):
                raise AssertionError(f"{n!r}: values {v.min()} .. {v.max()} outside its range")
        vals[n.index] = v
    return {name: vals[n.index] for name, n in graph.outputs.items()}


# -- scaled words -----------------------------------------------------------
def clip(v: Node, lo: int, hi: int) -> Node:
    """``v`` clamped to ``lo .. hi``."""
    return minimum(maximum(v, lo), hi)


@dataclass(frozen=True)
class ScaledNode:
    """:class:`~arcshade.model.fixed.Scaled` in a graph: ``mant * 2**exp``
    with a ``bits``-bit normalised mantissa (or zero). Each operation builds
    the nodes of the model's operation of the same name, and
    :func:`evaluate` gives the model's integers (tested)."""

    mant: Node
    exp: Node
    bits: int

    @classmethod
    def from_int(cls, v: Node, scale, bits: int) -> ScaledNode:
        """Normalise ``v >= 0`` standing for ``v * 2**scale``: a leading-one
        detector, a shift either way and one rounding (half up)."""
        sh = bitlen(v) - bits
        right = maximum(sh, 0)
        left = maximum(-sh, 0)
        m = mux(sh.gt(0), v.shr(right, Rounding.HALF_UP), v.shl_var(left, bits + 1)).low(bits + 1)
        carry = m.bit(bits)  # rounding up carried into bit `bits`: renormalise once
        m = mux(carry, m >> 1, m).low(bits)
        e = sh + carry + scale
        return cls(m, mux(m.eq(0), 0, e), bits)

    def where_nonzero(self, cond: Node) -> ScaledNode:
        """``self`` where ``cond`` is 1, zero elsewhere."""
        return ScaledNode(mux(cond, self.mant, 0), mux(cond, self.exp, 0), self.bits)

    def mul(self, other: ScaledNode) -> ScaledNode:
        return ScaledNode.from_int(self.mant * other.mant, self.exp + other.exp, self.bits)

    def times_pow2(self, n: int) -> ScaledNode:
        return ScaledNode(self.mant, mux(self.mant.eq(0), 0, self.exp + n), self.bits)

    def recip(self) -> ScaledNode:
        b = self.bits
        zero = self.mant.eq(0)
        q = div(self.mant.graph.const(1 << (2 * b)), mux(zero, 1, self.mant))
        return ScaledNode.from_int(q, -2 * b - self.exp, b).where_nonzero(1 - zero)

    def div(self, other: ScaledNode) -> ScaledNode:
        b = self.bits
        zero = other.mant.eq(0)
        q = div(self.mant << b, mux(zero, 1, other.mant))
        return ScaledNode.from_int(q, self.exp - other.exp - b, b).where_nonzero(1 - zero)

    def sqrt(self) -> ScaledNode:
        b = self.bits
        odd = self.exp.bit(0)
        k = b + (b & 1)
        m = mux(odd, self.mant << 1, self.mant) << k
        return ScaledNode.from_int(isqrt_of(m), (self.exp - odd - k) >> 1, b)

    def to_fixed(self, frac: int, width: int,
                 rounding: Rounding = Rounding.HALF_UP) -> Node:
        """Rounded to ``frac`` fraction bits; the value fits ``width`` bits
        (the caller's bound)."""
        s = self.exp + frac
        up = self.mant.shl_var(clip(s, 0, 62), width)
        down = self.mant.shr(clip(-s, 0, 62), rounding)
        return mux(s.lt(0), down, up)

    def one_minus_quarter(self) -> ScaledNode:
        f = self.bits + 2
        # a value of at least 8 (exp >= 4 - bits) gives 0; below that the
        # quarter fits f + 3 bits
        over = mux(self.mant.eq(0), 0, 1 - self.exp.lt(4 - self.bits))
        q = self.times_pow2(-2).to_fixed(f, f + 3)
        r = mux(over, 0, maximum((1 << f) - q, 0))
        return ScaledNode.from_int(r, -f, self.bits)

    def is_above_one(self) -> Node:
        """``self > 1`` (0 or 1)."""
        one_exp = -(self.bits - 1)
        half = 1 << (self.bits - 1)
        above = mux(self.exp.gt(one_exp), 1, mux(self.exp.eq(one_exp), self.mant.gt(half), 0))
        return mux(self.mant.eq(0), 0, above)

    def minimum_one(self) -> ScaledNode:
        above = self.is_above_one()
        return ScaledNode(mux(above, 1 << (self.bits - 1), self.mant),
                          mux(above, -(self.bits - 1), self.exp), self.bits)

    def scale_fixed(self, v: Node, rounding: Rounding = Rounding.HALF_UP) -> Node:
        """``v * self`` for signed ``v``, in ``v``'s format (exponents above
        zero count as zero, as in the model)."""
        return (v * self.mant).shr(clip(-self.exp, 0, 62), rounding)
