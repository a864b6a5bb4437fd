"""The triangle setup's arc arithmetic as an operation graph.

:class:`ArcGraph` builds, into a :class:`~arcshade.model.opgraph.Graph`,
the nodes of each :class:`~arcshade.model.golden.FixedArith` operation of
the same name, lane vectors as lists of three nodes; :func:`edge_graph`
builds one edge's setup from its normals, its height in rows and its first
row's offset. :func:`~arcshade.model.opgraph.evaluate` of it gives the
golden model's integers (``tests/test_setup_graph.py``), and
:mod:`arcshade.hdl.schedule` schedules it on shared units.
"""

from __future__ import annotations

import numpy as np

from .config import Form, PipelineConfig, SetupFormula
from .opgraph import Graph, Node, ScaledNode, mux
from .recurrence import FixedOps

__all__ = ["ArcGraph", "edge_graph", "edge_inputs", "LANES"]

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
        return {"mant": coef.mant, "shift": _clip(shift, 0, 62)}


def _clip(v: Node, lo: int, hi: int) -> Node:
    from .opgraph import maximum, minimum

    return minimum(maximum(v, lo), hi)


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
