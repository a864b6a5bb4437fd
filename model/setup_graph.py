"""The triangle setup's arc arithmetic as an operation graph.

:class:`ArcGraph` builds, into a :class:`~arcshade.model.opgraph.Graph`,
the nodes of each :class:`~arcshade.model.golden.FixedArith` operation of
the same name, lane vectors as lists of three nodes; :func:`edge_graph`
builds one edge's setup from its normals, its height in rows and its first
row's offset. :func:`~arcshade.model.opgraph.evaluate` of it gives the
golden model's integers (``tests/test_setup_graph.py``), and
:mod:`arcshade.model.schedule` schedules it on shared units.
"""

from __future__ import annotations

import functools

import numpy as np

from .config import (
    OFFSET_RECIP_BITS,
    ConfigError,
    Form,
    Interpolation,
    Mode,
    PipelineConfig,
    SetupFormula,
)
from .geometry import EDGE_ENDS
from .opgraph import Graph, Node, ScaledNode, clip, divmod_floor, maximum, minimum, mux
from .opgraph import div as divide
from .recurrence import FixedOps

__all__ = ["ArcGraph", "SetupGraph", "edge_graph", "edge_inputs", "triangle_graph", "record_lanes",
           "chord_limit", "setup_schedule", "setup_latency", "LANES"]

LANES = 3
#: integer bits that lane words carry above the state format
LANE_HEADROOM = 2


def _sum(values):
    total = values[0]
    for v in values[1:]:
        total = total + v
    return total


class ArcGraph:
    """Builder of :class:`~arcshade.model.golden.FixedArith`'s arc
    operations in graph ``g`` for ``cfg``."""

    def __init__(self, g: Graph, cfg: PipelineConfig):
        f = cfg.formats
        self.g = g
        self.cfg = cfg
        self.fs = f.state_frac
        self.bits = f.coef_bits
        self.p = f.offset_frac
        self.rnd = f.rounding
        self.one_s = 1 << self.fs
        self.c6 = int(f.state.quantise(1.0 / 6.0))
        self.c45 = int(f.state.quantise(2.0 / 45.0))
        # lane words: normals, tangents and differences are at most 2 in
        # magnitude (a few LSB more after rounding), so the state format
        # with LANE_HEADROOM integer bits more holds every value
        top = 1 << (f.state.width + LANE_HEADROOM - 1)
        self.lane_range = (-top, top - 1)

    def lane(self, v: Node, name: str) -> Node:
        """A state-format lane value (normal, tangent, first difference)."""
        return v.within(*self.lane_range, name=name)

    # -- words ---------------------------------------------------------------
    def mul(self, a: Node, b) -> Node:
        return (a * b).shr(self.fs, self.rnd)

    def dot(self, a, b) -> Node:
        return _sum([a[i] * b[i] for i in range(LANES)]).shr(self.fs, self.rnd)

    def chord_x(self, a, b) -> Node:
        d = [b[i] - a[i] for i in range(LANES)]
        return _sum([v * v for v in d]).shr(self.fs + 1, self.rnd)

    def scaled(self, v: Node, scale: int) -> ScaledNode:
        return ScaledNode.from_int(v, scale, self.bits)

    # -- lengths and offsets -------------------------------------------------
    def short_offset(self, d: Node, inv: ScaledNode) -> Node:
        # an offset below one step, in offset_frac bits (a short arc's offset
        # over its length is below one too)
        top = 1 << (self.p + 2)
        return mux(inv.is_above_one(), inv.scale_fixed(d, self.rnd), d).within(
            0, top - 1, "offset")

    # -- coefficients --------------------------------------------------------
    def arc_coefficient(self, x: Node, inv_len: ScaledNode) -> ScaledNode:
        if self.cfg.method.setup is SetupFormula.CORRECTED:
            t = self.mul(x, self.c45) + self.c6
            t = self.mul(x, t) + self.one_s
            x = self.mul(x, t)
        return self.scaled(x, -self.fs).mul(inv_len).mul(inv_len).times_pow2(1)

    @staticmethod
    def sin2(k: ScaledNode) -> ScaledNode:
        return k.mul(k.one_minus_quarter())

    def recurrence_coefficients(self, k: ScaledNode):
        kp = k
        for _ in range(self.cfg.method.lookahead.bit_length() - 1):
            kp = self.sin2(kp).times_pow2(2)
        if self.cfg.method.form is Form.DIRECT:
            two = 2 << self.fs
            w = self.fs + 5  # k <= 4
            return (two - k.to_fixed(self.fs, w, self.rnd), two - kp.to_fixed(self.fs, w,
                                                                               self.rnd))
        return k, kp

    def linear_start(self, na, nb, d: Node, inv: ScaledNode):
        """First value and step of straight lines, as
        :meth:`~arcshade.model.golden.FixedArith.linear_start`."""
        step = [self.lane(inv.scale_fixed(self.lane(nb[i] - na[i], "difference"), self.rnd),
                          "step") for i in range(len(na))]
        return [self.lane(na[i] + (d * step[i]).shr(self.p, self.rnd), "value")
                for i in range(len(na))], step

    # -- arc start -------------------------------------------------------------
    def arc_start(self, na, nb, d: Node, k: ScaledNode, c: Node | None = None):
        fs, p, rnd = self.fs, self.p, self.rnd
        if c is None:
            c = self.dot(na, nb)
        # |T| = sin psi <= 1 (and a few LSB): the state format holds it, and
        # its squares' sum stays within int64 at any word length
        st = self.cfg.formats.state
        tang = [(nb[i] - (c * na[i]).shr(fs, rnd)).within(st.min_int, st.max_int, "tangent")
                for i in range(LANES)]
        inv_t = self.scaled(_sum([v * v for v in tang]), -2 * fs).recip().sqrt()
        a = self.sin2(k).sqrt().mul(inv_t)
        ts = [self.lane(a.scale_fixed(tang[i], rnd), "tangent step") for i in range(LANES)]
        one_p = 1 << p
        g0 = self.scaled(d * d, -2 * p).mul(k).times_pow2(-1)
        g1 = self.scaled(d * 2 + one_p, -p).mul(k).times_pow2(-1)
        g2 = self.scaled(d * (d + one_p), -2 * p).mul(k).times_pow2(-1)
        def scaled_lane(s, v, name):
            return self.lane(s.scale_fixed(v, rnd), name)

        n0 = [self.lane(na[i] - scaled_lane(g0, na[i], "g0 N") + (d * ts[i]).shr(p, rnd),
                        "first value") for i in range(LANES)]
        d1 = [self.lane(ts[i] - scaled_lane(g2, ts[i], "g2 T") - scaled_lane(g1, na[i], "g1 N"),
                        "first step") for i in range(LANES)]
        return n0, d1

    # -- the recurrence's first values ----------------------------------------
    def step(self, n, d, coef):
        """One step of the recurrence on lanes, as
        :meth:`~arcshade.model.recurrence.FixedOps.diff_step` (``coef`` from
        :meth:`prepare`) or ``direct_step``."""
        rnd = self.rnd
        if self.cfg.method.form is Form.DIRECT:
            new = [self.lane((coef["c2"] * n[i]).shr(self.fs, rnd) - d[i], "direct step")
                   for i in range(len(n))]
            return new, list(n)
        g = self.cfg.formats.diff_guard_bits
        nd = [self.dlane(d[i] - (n[i] * coef["mant"]).shr(coef["shift"], rnd))
              for i in range(len(n))]
        return [self.lane(n[i] + nd[i].shr(g, rnd), "value") for i in range(len(n))], nd

    def dlane(self, v: Node) -> Node:
        """A difference-form ``D`` lane, with its guard bits."""
        f = self.cfg.formats
        top = 1 << (f.state.width + f.diff_guard_bits + 1 + LANE_HEADROOM - 1)
        return v.within(-top, top - 1, "difference")

    def prologue(self, n0, d1, c1):
        """``N(0) .. N(2p-1)`` by the one-step recurrence, and each phase's
        starting second word (difference ``N(p+j) - N(j)`` with its guard
        bits, or ``N(j)``), as :func:`~arcshade.model.recurrence.arc_prologue`
        and :func:`~arcshade.model.recurrence.phase_states`."""
        p = self.cfg.method.lookahead
        diff = self.cfg.method.form is Form.DIFFERENCE
        g = self.cfg.formats.diff_guard_bits
        coef = self.prepare(c1)
        first = [list(n0)]
        n = [self.lane(n0[i] + d1[i], "value") for i in range(len(n0))]
        d = [d1[i] << g for i in range(len(n0))] if diff else list(n0)
        for t in range(1, 2 * p):
            first.append(n)
            if t < 2 * p - 1:
                n, d = self.step(n, d, coef)
        phase = [[(first[p + j][i] - first[j][i]) << g for i in range(len(n0))] if diff
                 else first[j] for j in range(p)]
        return first, phase

    def prepare(self, coef) -> dict:
        """The loop's constants of a coefficient, as
        :meth:`~arcshade.model.recurrence.FixedOps.prepare` forms them:
        ``{"mant", "shift"}``, or ``{"c2"}`` for the direct form."""
        if self.cfg.method.form is Form.DIRECT:
            return {"c2": coef}
        g = self.cfg.formats.diff_guard_bits
        shift = (-coef.exp - g)
        return {"mant": coef.mant, "shift": clip(shift, 0, 62)}


def edge_inputs(g: Graph, cfg: PipelineConfig, subpixel_bits: int, max_dy: int):
    """The inputs of one edge's setup: its top and bottom normals (state
    words: the record's normals with their guard bits), its height ``dy``
    in subpixels and the subpixels from its top to its first row centre."""
    f = cfg.formats
    lo = f.normal.min_int << f.guard_bits
    hi = f.normal.max_int << f.guard_bits
    na = [g.input(f"na{i}", lo, hi) for i in range(LANES)]
    nb = [g.input(f"nb{i}", lo, hi) for i in range(LANES)]
    dy = g.input("dy", 0, max_dy)
    offset = g.input("offset", 0, (1 << subpixel_bits) - 1)
    return na, nb, dy, offset


def edge_graph(cfg: PipelineConfig, subpixel_bits: int, max_dy: int) -> Graph:
    """One edge's setup, as :func:`~arcshade.model.pipeline.interpolate`'s
    first stage forms it for an arc (not a baseline's straight line):
    outputs ``n0.i``, ``d1.i`` (the first value and step), ``k.mant``,
    ``k.exp``, the loop's constants (``coef.*``, of ``k_p`` with
    lookahead), the first ``2p`` values ``init.t.i`` and the phases'
    starting words ``phase.j.i``: the edge record's recurrence."""
    if cfg.method.linear:
        raise ValueError("edge_graph: the baselines' straight lines have no arc setup")
    g = Graph()
    al = ArcGraph(g, cfg)
    na, nb, dy, offset = edge_inputs(g, cfg, subpixel_bits, max_dy)
    one = 1 << subpixel_bits
    inv = al.scaled(g.const(one), 0).div(al.scaled(dy, 0))
    d = al.short_offset(offset << (al.p - subpixel_bits), inv)
    k = al.arc_coefficient(al.chord_x(na, nb), inv.minimum_one())
    n0, d1 = al.arc_start(na, nb, d, k)
    c1, cp = al.recurrence_coefficients(k)
    for i in range(LANES):
        g.output(f"n0.{i}", n0[i])
        g.output(f"d1.{i}", d1[i])
    g.output("k.mant", k.mant)
    g.output("k.exp", k.exp)
    for name, v in al.prepare(cp if cfg.method.lookahead > 1 else c1).items():
        g.output(f"coef.{name}", v)
    first, phase = al.prologue(n0, d1, c1)
    for t, values in enumerate(first):
        for i in range(LANES):
            g.output(f"init.{t}.{i}", values[i])
    for j, values in enumerate(phase):
        for i in range(LANES):
            g.output(f"phase.{j}.{i}", values[i])
    return g


def prepared(coef, cfg: PipelineConfig) -> dict:
    """The golden model's loop constants of a coefficient, by the names
    :meth:`ArcGraph.prepare` gives them."""
    f = cfg.formats
    ops = FixedOps(f.state_frac, f.rounding, f.diff_guard_bits)
    if cfg.method.form is Form.DIRECT:
        return {"c2": np.asarray(coef)}
    c = ops.prepare(coef, Form.DIFFERENCE)
    return {"mant": c[:, 0], "shift": c[:, 1]}


# -- the whole triangle setup ------------------------------------------------
#: bits of a setup record's triangle index and row count (hdl/records.py's)
TRI_BITS = 20
ROW_BITS = 14


def _and(a: Node, b) -> Node:
    return mux(a, b, 0)


def _or(a: Node, b) -> Node:
    return mux(a, 1, b)


def _not(a: Node) -> Node:
    return a.eq(0)


def _centre(index: Node, s: int) -> Node:
    return (index << s) + ((1 << s) >> 1)


def _first_row(y: Node, s: int) -> Node:
    """``ceil((y - half) / one)``: the first row centre at or below ``y``."""
    return (y - ((1 << s) >> 1) + (1 << s) - 1) >> s


def chord_limit(cfg: PipelineConfig) -> int:
    """The largest chord word ``x`` whose cosine ``1 - x 2**-Fs`` is not
    below ``subdivide_below``, by the model's own float comparison."""
    fs = cfg.formats.state_frac
    thr = cfg.method.subdivide_below
    x = int(np.floor((1.0 - thr) * 2.0**fs))
    while 1.0 - (x + 1) / 2.0**fs >= thr:
        x += 1
    while x >= 0 and 1.0 - x / 2.0**fs < thr:
        x -= 1
    return x


class SetupGraph(ArcGraph):
    """Builder of the whole triangle setup: the record of
    ``hdl/triangle_setup.setup_layout`` from a triangle record, for a
    screen of ``width`` x ``height``."""

    def __init__(self, g: Graph, cfg: PipelineConfig, width: int, height: int):
        super().__init__(g, cfg)
        self.width, self.height = width, height
        self.s = cfg.formats.subpixel_bits
        self.out: dict = {}
        self.coord_span = cfg.formats.coord.max_int - cfg.formats.coord.min_int

    def put(self, name: str, value) -> None:
        self.out[name] = value if isinstance(value, Node) else self.g.const(value)

    # -- the raster's walker ---------------------------------------------------
    def walker_start(self, a, b, y_first: Node) -> dict:
        """The walker of raster edge ``a -> b`` (``(x, y)`` nodes, the inside
        on its left) at row ``y_first``, as ``hdl/edge_walker.walker_start``:
        the bound of the row's span, the step a row, their remainders."""
        s = self.s
        half = (1 << s) >> 1
        (ax, ay), (bx, by) = a, b
        dx, dy = bx - ax, by - ay
        top_left = _or(dy.lt(0), _and(dy.eq(0), dx.gt(0)))
        thresh = mux(top_left, 0, 1)
        py = _centre(y_first, s)
        need = thresh - (dx * (py - ay) - dy * (half - ax))
        left, right = dy.lt(0), dy.gt(0)  # alpha = -dy one
        d = mux(left, -dy, dy).within(0, max(-dy.lo, dy.hi), "|dy|") << s
        divisor = mux(d.eq(0), 1, d)  # a horizontal edge divides by 1
        num = mux(left, need + d - 1, d - need)
        delta = mux(left, -dx, dx) << s
        bound, rem_ = divmod_floor(num, divisor)
        step, rem_step = divmod_floor(delta, divisor)
        return {"bound": bound, "rem": rem_, "step": step, "rem_step": rem_step,
                "divisor": divisor, "left": left, "right": right}

    def covers_screen(self, walkers) -> Node:
        """Whether the row the walkers are at shows a pixel of the screen,
        as ``hdl/edge_walker.covers_screen``."""
        w = self.width
        los, his, flat_out = [], [], self.g.const(0)
        for wk in walkers:
            bound = wk["bound"]
            clipped = minimum(maximum(bound, 0), w)
            los.append(mux(wk["left"], clipped, 0))
            his.append(mux(wk["right"], clipped, w))
            flat_out = _or(flat_out, _and(_and(_not(wk["left"]), _not(wk["right"])),
                                          bound.lt(0)))
        lo = maximum(maximum(los[0], los[1]), los[2])
        hi = minimum(minimum(his[0], his[1]), his[2])
        return _and(_not(flat_out), hi.gt(lo))

    # -- the parts of a record -------------------------------------------------
    def sorted_vertices(self, x, y, n):
        """The vertices sorted by ``(y, x)``, stably, by three
        compare-and-swaps."""
        items = [(x[k], y[k], n[k]) for k in range(3)]

        def cswap(p, q):
            (px, py, pn), (qx, qy, qn) = p, q
            sw = _or(py.gt(qy), _and(py.eq(qy), px.gt(qx)))

            def pick(u, v):
                return mux(sw, v, u), mux(sw, u, v)

            xs, ys = pick(px, qx), pick(py, qy)
            ns = [pick(pn[i], qn[i]) for i in range(LANES)]
            return (xs[0], ys[0], [v[0] for v in ns]), (xs[1], ys[1], [v[1] for v in ns])

        items[0], items[1] = cswap(items[0], items[1])
        items[1], items[2] = cswap(items[1], items[2])
        items[0], items[1] = cswap(items[0], items[1])
        return [it[0] for it in items], [it[1] for it in items], [it[2] for it in items]

    def edge(self, top, bot, reverse: Node, y_first: Node):
        """One edge's fields, as ``hdl/triangle_setup.edge_setup``, and its
        chord word."""
        cfg, s = self.cfg, self.s
        one = 1 << s
        (xa, ya, na), (xb, yb, nb) = top, bot
        dy = (yb - ya).within(0, self.coord_span, "sorted y difference")
        dx = xb - xa
        er = _first_row(ya, s)
        offset = (_centre(er, s) - ya) << (self.p - s)
        inv = self.scaled(self.g.const(one), 0).div(self.scaled(dy, 0))
        d = self.short_offset(offset, inv)
        chord = self.chord_x(na, nb)
        if cfg.method.linear:
            k = ScaledNode(self.g.const(0), self.g.const(0), self.bits)
            n0, d1 = self.linear_start(na, nb, d, inv.minimum_one())
        else:
            k = self.arc_coefficient(chord, inv.minimum_one())
            n0, d1 = self.arc_start(na, nb, d, k)
        c1, cp = self.recurrence_coefficients(k)
        init, phase = self.prologue(n0, d1, c1)
        recip = divide(self.g.const(1 << OFFSET_RECIP_BITS), mux(dy.gt(0), dy, 1) << s)
        a = (mux(reverse, xb, xa), mux(reverse, yb, ya))
        b = (mux(reverse, xa, xb), mux(reverse, ya, yb))
        fields = {"ax": xa, "ay": ya, "dx": dx, "dy": dy, "first_row": er, "recip": recip,
                  "walk": self.walker_start(a, b, y_first), "init": init, "phase": phase,
                  "coef": self.prepare(cp if cfg.method.lookahead > 1 else c1)}
        return fields, chord

    def triangle(self, x, y, n) -> None:
        """Everything of the record but its edges, from the sorted vertices,
        as ``hdl/triangle_setup.triangle_fields``."""
        cfg, s = self.cfg, self.s
        half = (1 << s) >> 1
        # the vertices are sorted by y: these differences are not negative
        dx01 = x[1] - x[0]
        dy01 = (y[1] - y[0]).within(0, self.coord_span, "sorted y difference")
        dy02 = (y[2] - y[0]).within(0, self.coord_span, "sorted y difference")
        cross = dx01 * dy02 - dy01 * (x[2] - x[0])
        live = _not(cross.eq(0))
        y_first = _first_row(y[0], s)
        y_last = (y[2] - half) >> s
        y_last = minimum(y_last, self.height - 1)
        rows = mux(_and(live, _not(y_last.lt(y_first))), y_last - y_first + 1, 0)
        for k in range(3):
            self.put(f"v.{k}.x", x[k])
            self.put(f"v.{k}.y", y[k])
        self.put("flip", cross.lt(0))
        self.put("long_left", cross.gt(0))
        self.put("first_row", y_first)
        self.put("rows", rows.low(ROW_BITS))
        self.put("mid_y", y[1])
        k_out = inv_m_out = None
        if cfg.method.mode is Mode.PER_TRIANGLE and not cfg.method.linear:
            w = self.scaled(dy01, 0).div(self.scaled(dy02, 0))
            # a point of the chord between two unit normals: |nc| <= 1, and the
            # state format holds it (its squares' sum within int64 at any width)
            st = cfg.formats.state
            nc = [(n[0][i] + w.scale_fixed(self.lane(n[2][i] - n[0][i], "difference"),
                                           self.rnd)).within(st.min_int, st.max_int, "chord point")
                  for i in range(LANES)]
            inv_norm = self.scaled(_sum([v * v for v in nc]), -2 * self.fs).recip().sqrt()
            nc = [inv_norm.scale_fixed(nc[i], self.rnd).within(st.min_int, st.max_int,
                                                               "unit chord point")
                  for i in range(LANES)]
            x3 = self.chord_x(n[1], nc)
            abs_cross = mux(cross.lt(0), -cross, cross).within(0, max(-cross.lo, cross.hi),
                                                                 "|cross|")
            inv_m_out = self.scaled(dy02 << s, 0).div(self.scaled(abs_cross, 0))
            k_out = self.arc_coefficient(x3, inv_m_out.minimum_one())
        for name, v in (("k", k_out), ("inv_m", inv_m_out)):
            self.put(f"{name}.mant", v.mant if v else 0)
            self.put(f"{name}.exp", v.exp if v else 0)
        return y_first, cross

    def build(self, tri: Node, x, y, n) -> dict:
        x, y, n = self.sorted_vertices(x, y, n)
        self.put("tri", tri)
        y_first, cross = self.triangle(x, y, n)
        flip = cross.lt(0)
        walkers, chords = [], []
        for e, (t, b) in enumerate(EDGE_ENDS.tolist()):
            # the raster walks edge 0 bottom to top unless flipped, the
            # others only when flipped
            reverse = _not(flip) if e == 0 else flip
            fields, chord = self.edge((x[t], y[t], n[t]), (x[b], y[b], n[b]), reverse, y_first)
            chords.append(chord)
            walkers.append(fields["walk"])
            for path, v in _flatten(fields, f"edges.{e}"):
                self.put(path, v)
        limit = chord_limit(self.cfg)
        sub = self.g.const(0)
        for chord in chords:
            sub = _or(sub, chord.gt(limit))
        self.put("subdivide", sub)
        visible = _and(_not(y_first.lt(0)), self.covers_screen(walkers))
        self.put("first_visible", visible)
        self.put("first_short_is_1", _centre(y_first, self.s).lt(y[1]))
        return self.out


def _flatten(values, prefix: str):
    if isinstance(values, dict):
        for k, v in values.items():
            yield from _flatten(v, f"{prefix}.{k}")
    elif isinstance(values, (list, tuple)):
        for k, v in enumerate(values):
            yield from _flatten(v, f"{prefix}.{k}")
    else:
        yield prefix, values


def record_lanes(cfg: PipelineConfig) -> int:
    """Lanes of a vertex in a triangle record: the normal's three, or the
    Gouraud baseline's one intensity."""
    return 1 if cfg.method.interpolation is Interpolation.GOURAUD else LANES


def triangle_graph(cfg: PipelineConfig, width: int, height: int) -> Graph:
    """The triangle setup of one triangle record as a graph: inputs ``tri``,
    ``v.k.x``, ``v.k.y`` (coordinate words) and ``n.k.i`` (normal words,
    ``i`` below :func:`record_lanes`); an output per field of the setup
    record, named by its path (``edges.0.walk.bound``)."""
    g = Graph()
    f = cfg.formats
    coord = f.coord
    tri = g.input("tri", 0, (1 << TRI_BITS) - 1)
    x = [g.input(f"v.{k}.x", coord.min_int, coord.max_int) for k in range(3)]
    y = [g.input(f"v.{k}.y", coord.min_int, coord.max_int) for k in range(3)]
    lanes = record_lanes(cfg)
    n = [[g.input(f"n.{k}.{i}", f.normal.min_int, f.normal.max_int) << f.guard_bits
          if i < lanes else g.const(0) for i in range(LANES)] for k in range(3)]
    for path, v in SetupGraph(g, cfg, width, height).build(tri, x, y, n).items():
        g.output(path, v)
    return g


@functools.cache
def setup_schedule(cfg: PipelineConfig, width: int, height: int):
    """The modulo schedule of :func:`triangle_graph` on which the RTL's
    setup runs: a triangle every ``setup_interval`` cycles, on as few units
    as that needs (:data:`~arcshade.model.schedule.FEWEST`)."""
    from .schedule import FEWEST, schedule

    return schedule(triangle_graph(cfg, width, height), FEWEST,
                    interval=cfg.timing.setup_interval)


def setup_latency(cfg: PipelineConfig, width: int, height: int) -> int:
    """Cycles from a triangle's acceptance to its setup record's offer:
    ``timing.setup_cycles`` where it is set (at least what the schedule
    needs), else the schedule's own latency."""
    return configured_latency("setup_cycles", cfg.timing.setup_cycles,
                              setup_schedule(cfg, width, height).length + 1, "the setup's")


def configured_latency(key: str, given: int, need: int, whose: str) -> int:
    """A unit's latency: ``timing.<key>`` where it is set (``given``, at
    least the ``need`` of its schedule, else refused), else ``need``."""
    if given and given < need:
        raise ConfigError(f"timing.{key} = {given}: {whose} schedule needs {need} "
                          "cycles for this configuration (0: as many as it needs)")
    return given or need
