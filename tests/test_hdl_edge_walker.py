"""The raster's edge walkers against the raster: every row's interval, from
the setup's two divisions per edge and the row unit's additions."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from amaranth.hdl import Signal
from arcshade.hdl.edge_walker import row_flags, walker_layout, walker_next
from arcshade.hdl.fixed import fixed_shape
from arcshade.model.config import PipelineConfig
from arcshade.model.geometry import EDGE_ENDS
from arcshade.model.opgraph import Graph, mux
from arcshade.model.opgraph import evaluate as evaluate_graph
from arcshade.model.raster import first_row, rasterise
from arcshade.model.row_graph import span_bounds, walker_widths
from arcshade.model.setup_graph import SetupGraph
from hypothesis import given, settings
from hypothesis import strategies as st

from .conftest import rtl_examples
from .rtl_util import evaluate

pytestmark = pytest.mark.rtl

CFG = PipelineConfig()
#: rows walked per triangle: the walkers' carries over several rows
ROWS = 5
#: a screen narrower than the coordinate range: intervals that it clips
SCREEN = 40
LIMIT = (1 << (fixed_shape(CFG.formats.coord).width - 1)) - 1


def oriented(verts) -> np.ndarray:
    """A triangle's vertices in the raster's order: the inside on the left."""
    v = np.asarray(verts, dtype=np.int64)
    area = (v[1, 0] - v[0, 0]) * (v[2, 1] - v[0, 1]) - (v[1, 1] - v[0, 1]) * (v[2, 0] - v[0, 0])
    return v[[0, 2, 1]] if area < 0 else v


def walker_starts(cfg: PipelineConfig, tris) -> dict:
    """The setup's walkers (its graph, :meth:`SetupGraph.walker_start`) of
    each oriented triangle's three directed edges at its first row:
    ``{(edge, field): (T,) int64}``."""
    s = cfg.formats.subpixel_bits
    coord = cfg.formats.coord
    g = Graph()
    xs = [g.input(f"x{k}", coord.min_int, coord.max_int) for k in range(3)]
    ys = [g.input(f"y{k}", coord.min_int, coord.max_int) for k in range(3)]
    y_first = g.input("y_first", -(1 << 13), (1 << 13) - 1)
    sg = SetupGraph(g, cfg, SCREEN, 1 << 13)
    for e in range(3):
        start = sg.walker_start((xs[e], ys[e]), (xs[(e + 1) % 3], ys[(e + 1) % 3]), y_first)
        for k, v in start.items():
            g.output(f"{e}.{k}", v)
    inputs = {f"x{k}": np.array([v[k, 0] for v in tris]) for k in range(3)}
    inputs |= {f"y{k}": np.array([v[k, 1] for v in tris]) for k in range(3)}
    inputs["y_first"] = np.array([first_row(v[:, 1].min(), s) for v in tris])
    return {tuple(k.split(".")): v for k, v in evaluate_graph(g, inputs, check=True).items()}


def spans(cfg: PipelineConfig, bounds, sides, width: int):
    """The row graph's :func:`span_bounds` of walkers at ``bounds``
    (``(R, 3)``) with ``sides`` (``(R, 3, 2)``, left and right flags):
    ``lo, hi`` as ``(R,)`` arrays."""
    g = Graph()
    top = 1 << (walker_widths(cfg)[0] - 1)
    walkers = [{"bound": g.input(f"b{e}", -top, top - 1), "left": g.input(f"l{e}", 0, 1),
                "right": g.input(f"r{e}", 0, 1)} for e in range(3)]
    lo, hi = span_bounds(cfg, walkers, width)
    g.output("lo", lo)
    g.output("hi", hi)
    bounds, sides = np.asarray(bounds), np.asarray(sides)
    inputs = {f"b{e}": bounds[:, e] for e in range(3)}
    inputs |= {f"l{e}": sides[:, e, 0] for e in range(3)} | {f"r{e}": sides[:, e, 1]
                                                                for e in range(3)}
    out = evaluate_graph(g, inputs)
    return out["lo"], out["hi"]


def check_walked_rows(triangles, cfg: PipelineConfig = CFG):
    """Each triangle's first ``ROWS`` rows from the walkers (the setup's, at
    its first row, then stepped by the row unit's logic) and the row
    graph's span of them, against the raster: the same ``[lo, hi)``
    wherever the raster's row covers a pixel; and the
    row's flags (:func:`row_flags`): visible where the row is on the screen
    (``y >= 0``) and its interval, clipped to a screen ``SCREEN`` wide,
    holds a pixel, and short edge 1 where its centre is above the middle
    vertex's ``y``. One simulation for all triangles."""
    s = cfg.formats.subpixel_bits
    coord = fixed_shape(cfg.formats.coord)
    walkers = [Signal(walker_layout(cfg), name=f"w{e}") for e in range(3)]
    y_first = Signal(range(-(1 << 13), 1 << 13))
    mid_y = Signal(coord)

    def build(m):
        state = [(w.bound, w.rem) for w in walkers]
        out = []
        for r in range(ROWS):
            out += [b for b, _ in state]
            out += row_flags(m, cfg, walkers, [b for b, _ in state], y_first + r, mid_y, SCREEN)
            state = [walker_next(m, w, *now) for w, now in zip(walkers, state, strict=True)]
        return out

    inputs = {**{f"w{e}": walkers[e] for e in range(3)}, "y_first": y_first, "mid_y": mid_y}
    tris = [oriented(t) for t in triangles]
    starts = walker_starts(cfg, tris)
    layout = walker_layout(cfg)
    cases = []
    for i, v in enumerate(tris):
        case = {f"w{e}": layout.const({k: int(starts[(str(e), k)][i]) for k in layout.members})
                .as_value().value for e in range(3)}
        case |= {"y_first": int(first_row(v[:, 1].min(), s)), "mid_y": int(np.sort(v[:, 1])[1])}
        cases.append(case)
    results = evaluate(build, inputs, cases)
    one, half = 1 << s, (1 << s) >> 1
    for i, (v, case, got) in enumerate(zip(tris, cases, results, strict=True)):
        ras = rasterise(v[None], 1 << 13, 1 << 13, s)
        rows = min(ROWS, ras.lo.size)
        if rows:
            sides = [[(int(starts[(str(e), "left")][i]), int(starts[(str(e), "right")][i]))
                      for e in range(3)] for _ in range(rows)]
            los, his = spans(cfg, [got[5 * r: 5 * r + 3] for r in range(rows)], sides, 1 << 13)
        for r in range(rows):
            visible, short_is_1 = got[5 * r + 3: 5 * r + 5]
            if ras.hi[r] > max(ras.lo[r], 0) and ras.lo[r] < 1 << 13:  # the graph's rows
                assert (los[r], his[r]) == (ras.lo[r], ras.hi[r]), (v.tolist(), r)
            # the row's handshake: a screen row whose interval, clipped to
            # the screen, holds a pixel
            y = case["y_first"] + r
            x0, x1 = np.clip([ras.lo[r], ras.hi[r]], 0, SCREEN)
            assert visible == (y >= 0 and x1 > x0), (v.tolist(), r)
            assert short_is_1 == (y * one + half < case["mid_y"]), (v.tolist(), r)


coordinate = st.integers(-LIMIT, LIMIT)
anywhere = st.lists(st.tuples(coordinate, coordinate), min_size=3, max_size=3)


@settings(max_examples=rtl_examples(6), deadline=None)
@given(st.lists(anywhere, min_size=30, max_size=30))
def test_walkers_give_the_raster_interval_anywhere(triangles):
    """Vertices anywhere in the coordinate range: quotients up to the edge
    functions' width, negative numerators, steps of many pixels."""
    check_walked_rows(triangles)


near = st.integers(-40, 40)
small = st.tuples(st.tuples(near, near), st.tuples(near, st.integers(-3, 3)),
                  st.tuples(near, near), st.booleans())


@settings(max_examples=rtl_examples(6), deadline=None)
@given(st.lists(small, min_size=30, max_size=30))
def test_walkers_on_small_flat_and_nearly_flat_triangles(shapes):
    """Small triangles with a horizontal edge (a divisor of 1), edges a
    subpixel from horizontal (remainders that carry on most rows) and edges
    through pixel centres (the top-left rule's ties)."""
    triangles = []
    for a, d1, d2, flat in shapes:
        v0 = (a[0] * 8, a[1] * 8)
        v1 = (v0[0] + d1[0] * 8, v0[1] + (0 if flat else d1[1]))
        v2 = (v0[0] + d2[0] * 8 + 3, v0[1] + abs(d2[1]) * 8 + 24)
        triangles.append([v0, v1, v2])
    check_walked_rows(triangles)


@pytest.mark.parametrize("subpixel_bits", [1, 4, 7])
def test_walkers_at_the_corners_of_the_coordinate_range(subpixel_bits):
    """Every triangle of extreme vertices (each coordinate ``-2**c``, ``0``
    or ``2**c - 1``): the largest differences, edge
    functions and numerators the walkers' widths must hold, at the smallest,
    default and largest subpixel precision."""
    cfg = CFG.replace(formats={"subpixel_bits": subpixel_bits})
    c = fixed_shape(cfg.formats.coord).width - 1
    values = (-(1 << c), 0, (1 << c) - 1)
    corners = list(itertools.product(values, values))
    triangles = [t for t in itertools.combinations(corners, 3)
                 if len({p[1] for p in t}) > 1 or len({p[0] for p in t}) > 1]
    check_walked_rows(triangles, cfg)


def test_walker_next_is_the_division_of_the_next_numerator():
    """One row's step, for every divisor below 32 and every pair of
    remainders: ``(bound, rem)`` after the step is ``divmod(n + delta, d)``
    of ``n = bound d + rem`` and ``delta = step d + rem_step``, with bounds
    and steps at both ends of their widths (the carry at ``rem + rem_step
    == d`` included)."""
    bound_bits, divisor_bits, step_bits = walker_widths(CFG)
    wl = walker_layout(CFG)
    walker = Signal(wl)
    bound = Signal(wl["bound"].shape)
    rem = Signal(wl["rem"].shape)

    def build(m):
        return list(walker_next(m, walker, bound, rem))

    rng = np.random.default_rng(4)
    top_step = (1 << (step_bits - 1)) - 1
    top_bound = (1 << (bound_bits - 1)) - top_step - 2
    cases, expected = [], []
    for d in range(1, 32):
        for r, rs in itertools.product(range(d), range(d)):
            b = int(rng.choice([-top_bound, top_bound, int(rng.integers(-top_bound, top_bound))]))
            sq = int(rng.choice([-top_step, top_step, int(rng.integers(-top_step, top_step))]))
            word = wl.const({"step": sq, "rem_step": rs, "divisor": d}).as_value().value
            cases.append({"walker": word, "bound": b, "rem": r})
            expected.append(list(divmod(b * d + r + sq * d + rs, d)))
    inputs = {"walker": walker, "bound": bound, "rem": rem}
    assert evaluate(build, inputs, cases) == expected


@settings(max_examples=rtl_examples(4), deadline=None)
@given(st.lists(anywhere, min_size=40, max_size=40))
def test_the_setup_walks_the_rasters_directed_edges(triangles):
    """The setup's sorted vertices, winding flag and edge reversal (its
    graph, :class:`SetupGraph`) give each edge the direction the raster
    walks it: the three directed edges of the setup are those of the
    raster's oriented triangle, for either winding and any vertex order."""
    coord = CFG.formats.coord
    g = Graph()
    xs = [g.input(f"x{k}", coord.min_int, coord.max_int) for k in range(3)]
    ys = [g.input(f"y{k}", coord.min_int, coord.max_int) for k in range(3)]
    sg = SetupGraph(g, CFG, SCREEN, 1 << 13)
    zero = [g.const(0)] * 3
    x, y, _ = sg.sorted_vertices(xs, ys, [zero] * 3)
    _, cross = sg.triangle(x, y, [zero] * 3)
    flip = cross.lt(0)
    for e, (t, b) in enumerate(EDGE_ENDS.tolist()):
        rev = flip.eq(0) if e == 0 else flip
        for k, v in enumerate((mux(rev, x[b], x[t]), mux(rev, y[b], y[t]),
                               mux(rev, x[t], x[b]), mux(rev, y[t], y[b]))):
            g.output(f"{e}.{k}", v)
    v = np.asarray(triangles, dtype=np.int64)
    got = evaluate_graph(g, {**{f"x{k}": v[:, k, 0] for k in range(3)},
                             **{f"y{k}": v[:, k, 1] for k in range(3)}})
    for i, t in enumerate(v):
        o = oriented(t)
        area = (o[1, 0] - o[0, 0]) * (o[2, 1] - o[0, 1]) - (o[1, 1] - o[0, 1]) * (o[2, 0] - o[0, 0])
        if area == 0:  # a degenerate triangle has no inside to orient by
            continue
        want = {(tuple(o[k]), tuple(o[(k + 1) % 3])) for k in range(3)}
        assert {((got[f"{e}.0"][i], got[f"{e}.1"][i]), (got[f"{e}.2"][i], got[f"{e}.3"][i]))
                for e in range(3)} == want
