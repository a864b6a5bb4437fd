"""The row unit's arithmetic as an operation graph: one row's span start.

:func:`row_graph` builds, from a set-up triangle's fields, the row's index,
the three edge walkers' bounds at the row and the edges' normals there, the
record the row unit hands the span unit: the span (``x``, ``steps``,
``hidden``), its first ``2p`` values, phase words and loop constants, as
:func:`~arcshade.model.pipeline.interpolate` forms them for the row. The
row unit runs it on a modulo schedule at ``row_interval``
(:func:`row_schedule`); its edge recurrences and walkers, loop-carried,
stay in the row unit's control.
"""

from __future__ import annotations

import functools

from .config import OFFSET_RECIP_BITS, Interpolation, Mode, PipelineConfig
from .opgraph import Graph, Node, ScaledNode, clip, maximum, minimum, mux
from .setup_graph import (
    LANES,
    ROW_BITS,
    ArcGraph,
    _and,
    _centre,
    _not,
    _or,
    configured_latency,
    setup_schedule,
)

__all__ = ["row_graph", "row_inputs", "row_schedule", "row_latency", "span_bounds",
           "walker_widths", "FAR"]

#: the raster's "no bound yet": every walked row of a live triangle crosses a
#: left and a right edge, whose bounds on its span lie well inside this
FAR = 1 << 28



def walker_widths(cfg: PipelineConfig) -> tuple[int, int, int]:
    """Bits of an edge walker's bound (signed), divisor or remainder
    (unsigned), and step's quotient (signed): coordinates below ``2**c`` in
    magnitude give ``|dx|, |dy| < 2**(c+1)``, ``d < 2**(c+1+s)``, edge
    functions below ``2**(2c+3)`` at the rows of the triangle and so
    numerators below ``2**(2c+4)``, and steps of at most ``|dx| one`` (a
    horizontal edge's divisor is 1)."""
    s = cfg.formats.subpixel_bits
    c = cfg.formats.coord.width - 1
    return 2 * c + 5, c + 1 + s, c + 3 + s


#: the setup record's fields a row reads, per edge and per triangle
EDGE_FIELDS = ("ax", "ay", "dx", "dy", "recip", "walk.left", "walk.right")
TRIANGLE_FIELDS = ("tri", "first_row", "long_left", "k.mant", "k.exp", "inv_m.mant",
                   "inv_m.exp")


def row_inputs(cfg: PipelineConfig, width: int, height: int) -> dict:
    """The row graph's inputs and their ranges, ``{name: (lo, hi)}``: the
    setup record's fields as the setup's graph bounds them
    (``edges.e.ax``, ``k.mant``), the row ``r``, each walker's bound at the
    row ``bound.e`` (the walker's word), each edge's normal there
    ``edge_n.e.i`` (state words) and the row's flags ``short_is_1``."""
    setup = setup_schedule(cfg, width, height).graph.outputs
    names = list(TRIANGLE_FIELDS) + [f"edges.{e}.{f}" for e in range(3) for f in EDGE_FIELDS]
    ranges = {n: (setup[n].lo, setup[n].hi) for n in names}
    ranges["r"] = (0, (1 << ROW_BITS) - 1)
    # the row unit keeps each walker's bound in its word
    top = 1 << (walker_widths(cfg)[0] - 1)
    for e in range(3):
        ranges[f"bound.{e}"] = (-top, top - 1)
    st = cfg.formats.state
    for e in range(3):
        for i in range(LANES):
            ranges[f"edge_n.{e}.{i}"] = (st.min_int, st.max_int)
    ranges["short_is_1"] = (0, 1)
    return ranges


def span_bounds(cfg: PipelineConfig, walkers, width: int) -> tuple[Node, Node]:
    """A visible row's covered interval ``[lo, hi)``, unclipped, from the
    three walkers (dicts of nodes ``bound``, ``left``, ``right``): the
    greatest left bound and the least right bound (``hi <= lo``: empty);
    a horizontal edge below the row's centre empties it.

    A visible row's ``lo`` is at least its left edge's bound (the greatest
    of the left bounds), which lies within a pixel of the edge's ends, and
    below the screen's ``width`` (or no pixel shows); ``hi`` the same on
    the right: the words are the coordinates'."""
    g = walkers[0]["bound"].graph
    los, his, flat_out = [], [], g.const(0)
    for w in walkers:
        bound, left, right = w["bound"], w["left"], w["right"]
        los.append(mux(left, bound, -FAR))
        his.append(mux(right, bound, FAR))
        flat_out = _or(flat_out, _and(_and(_not(left), _not(right)), bound.lt(0)))
    lo = maximum(maximum(los[0], los[1]), los[2])
    hi = minimum(minimum(his[0], his[1]), his[2])
    hi = mux(flat_out, minimum(lo, hi), hi)
    coord, s = cfg.formats.coord, cfg.formats.subpixel_bits
    least, most = (coord.min_int >> s) - 2, (coord.max_int >> s) + 2
    return lo.within(least, width, "a visible row's lo"), hi.within(0, most, "a visible row's hi")


class RowGraph(ArcGraph):
    """Builder of one row's span start, as ``hdl/row_unit.RowUnit`` issues
    rows: only rows with a visible pixel reach it."""

    def __init__(self, g: Graph, cfg: PipelineConfig, width: int, height: int):
        super().__init__(g, cfg)
        self.width = width
        self.s = cfg.formats.subpixel_bits
        self.x = {n: g.input(n, lo, hi) for n, (lo, hi) in row_inputs(cfg, width, height).items()}

    def edge(self, side_is_long: Node, short_is_1: Node, name: str) -> Node:
        """Field ``name`` of the long edge, or of the row's short edge."""
        e0, e1, e2 = (self.x[f"edges.{e}.{name}"] for e in range(3))
        return mux(side_is_long, e0, mux(short_is_1, e1, e2))

    def offset(self, side_is_long: Node, short_is_1: Node, px: Node, py: Node,
               negate: bool) -> Node:
        """The subpixel offset, in ``offset_frac`` bits, of the edge on one
        side from pixel centre ``px``: its edge function there times the
        edge's reciprocal from the setup's divider, as
        :meth:`~arcshade.model.golden.FixedArith.row_offsets`."""
        def f(name):
            return self.edge(side_is_long, short_is_1, name)

        g = f("dy") * (px - f("ax")) - f("dx") * (py - f("ay"))
        if negate:
            g = -g
        # g = dy (px - x_e), x_e the edge's crossing of the row: the span's
        # end pixel centre lies within a pixel of the crossing of the edge
        # that bounds it (a visible row's side edge, whose rows hold the
        # row), and dy is within the coordinates' span
        one = 1 << self.s
        top = 2 * one * (self.cfg.formats.coord.max_int - self.cfg.formats.coord.min_int)
        g = g.within(-top, top, "an edge function at the span's end")
        return (g * f("recip")) >> (OFFSET_RECIP_BITS - self.p)

    def build(self) -> dict:
        cfg, s, x = self.cfg, self.s, self.x
        f = cfg.formats
        short_is_1 = x["short_is_1"]
        long_left = x["long_left"]
        y = x["first_row"] + x["r"]
        py = _centre(y, s)
        walkers = [{"bound": x[f"bound.{e}"], "left": x[f"edges.{e}.walk.left"],
                    "right": x[f"edges.{e}.walk.right"]} for e in range(3)]
        lo, hi = span_bounds(cfg, walkers, self.width)
        x0, x1 = clip(lo, 0, self.width), clip(hi, 0, self.width)

        def short_of(values):
            return [mux(short_is_1, values[1][i], values[2][i]) for i in range(LANES)]

        edge_n = [[x[f"edge_n.{e}.{i}"] for i in range(LANES)] for e in range(3)]
        e_short = short_of(edge_n)
        n_left = [mux(long_left, edge_n[0][i], e_short[i]) for i in range(LANES)]
        n_right = [mux(long_left, e_short[i], edge_n[0][i]) for i in range(LANES)]
        d_l = self.offset(long_left, short_is_1, _centre(lo, s), py, negate=False)
        if cfg.method.mode is Mode.PER_TRIANGLE:
            k = ScaledNode(x["k.mant"], x["k.exp"], self.bits)
            inv = None
            d_s = self.short_offset(d_l, ScaledNode(x["inv_m.mant"], x["inv_m.exp"], self.bits))
        else:
            d_r = self.offset(_not(long_left), short_is_1, _centre(hi - 1, s), py, negate=True)
            length = ((hi - 1 - lo) << self.p) + d_l + d_r
            inv = self.scaled(maximum(length, 0), -self.p).recip()
            d_s = self.short_offset(d_l, inv)
        if cfg.method.linear:  # the baselines: a straight line, no coefficient
            k = ScaledNode(self.g.const(0), self.g.const(0), self.bits)
            n0, d1 = self.linear_start(n_left, n_right, d_s, inv.minimum_one())
            if cfg.method.interpolation is Interpolation.GOURAUD:  # the intensity alone
                n0, d1 = n0[:1], d1[:1]
        else:
            if cfg.method.mode is Mode.PER_SCANLINE:
                k = self.arc_coefficient(self.chord_x(n_left, n_right), inv.minimum_one())
            n0, d1 = self.arc_start(n_left, n_right, d_s, k)
        if cfg.projects_lanes:  # the span steps N.V, not N
            words = cfg.effects.lane_words(f.normal).tolist()
            n0, d1 = self.project(n0, words), self.project(d1, words)
        c1, cp = self.recurrence_coefficients(k)
        init, phase = self.prologue(n0, d1, c1)
        out = {"tri": x["tri"], "y": y, "x": lo, "steps": x1 - lo, "hidden": x0 - lo}
        for t, values in enumerate(init):
            for i, v in enumerate(values):
                out[f"init.{t}.{i}"] = v
        for j, values in enumerate(phase):
            for i, v in enumerate(values):
                out[f"phase.{j}.{i}"] = v
        for name, v in self.prepare(cp if cfg.method.lookahead > 1 else c1).items():
            out[f"coef.{name}"] = v
        return out

    def project(self, v, words) -> list:
        """State lanes onto constant directions ``words`` (``sfix(1,
        normal_frac)`` ints), as
        :meth:`~arcshade.model.golden.FixedArith.project`."""
        nf = self.cfg.formats.normal_frac
        out = []
        for w in words:
            total = v[0] * int(w[0])
            for i in range(1, LANES):
                total = total + v[i] * int(w[i])
            out.append(self.lane(total.shr(nf, self.rnd), "lane"))
        return out


def row_graph(cfg: PipelineConfig, width: int, height: int) -> Graph:
    """One visible row's span start as a graph: the inputs of
    :func:`row_inputs`; outputs ``tri``, ``y``, ``x``, ``steps``,
    ``hidden``, ``init.t.i``, ``phase.j.i`` and ``coef.*`` (the fields of
    ``hdl/records.span_start_layout``)."""
    g = Graph()
    for name, v in RowGraph(g, cfg, width, height).build().items():
        g.output(name, v if isinstance(v, Node) else g.const(v))
    return g


@functools.cache
def row_schedule(cfg: PipelineConfig, width: int, height: int):
    """The modulo schedule of :func:`row_graph` on which the RTL's row unit
    forms span starts: a row every ``row_interval`` cycles, on as few units
    as that needs (:data:`~arcshade.model.schedule.FEWEST`)."""
    from .schedule import FEWEST, schedule

    return schedule(row_graph(cfg, width, height), FEWEST, interval=cfg.timing.row_interval)


def row_latency(cfg: PipelineConfig, width: int, height: int) -> int:
    """Cycles from a row's issue to its span's first step at the earliest
    (the span unit takes a span start the cycle it is offered and steps
    from the next): ``timing.row_latency`` where it is set (at least what
    the schedule needs), else the schedule's own latency and that cycle."""
    return configured_latency("row_latency", cfg.timing.row_latency,
                              row_schedule(cfg, width, height).length + 2, "the row unit's")
