"""The raster's edge walkers against the raster: every row's interval, from
the setup's two divisions per edge and the row unit's additions."""

from __future__ import annotations

import numpy as np
from amaranth.hdl import Signal
from arcshade.hdl.edge_walker import span_bounds, walker_layout, walker_next, walker_start
from arcshade.hdl.fixed import fixed_shape
from arcshade.model.config import PipelineConfig
from arcshade.model.raster import first_row, rasterise
from hypothesis import given, settings
from hypothesis import strategies as st

from .rtl_util import evaluate

CFG = PipelineConfig()
S = CFG.formats.subpixel_bits
#: rows walked per triangle: the walkers' carries over several rows
ROWS = 5
LIMIT = (1 << (fixed_shape(CFG.formats.coord).width - 1)) - 1


def oriented(verts) -> np.ndarray:
    """A triangle's vertices in the raster's order: the inside on the left."""
    v = np.asarray(verts, dtype=np.int64)
    area = (v[1, 0] - v[0, 0]) * (v[2, 1] - v[0, 1]) - (v[1, 1] - v[0, 1]) * (v[2, 0] - v[0, 0])
    return v[[0, 2, 1]] if area < 0 else v


def check_walked_rows(triangles):
    """Each triangle's first ``ROWS`` rows from the walkers (started at its
    first row, then stepped), against the raster: the same ``[lo, hi)``
    wherever either covers a pixel. One simulation for all triangles."""
    coord = fixed_shape(CFG.formats.coord)
    xs = [Signal(coord, name=f"x{k}") for k in range(3)]
    ys = [Signal(coord, name=f"y{k}") for k in range(3)]
    y_first = Signal(range(-(1 << 13), 1 << 13))

    def build(m):
        walkers = []
        for e in range(3):
            start = walker_start(m, CFG, (xs[e], ys[e]), (xs[(e + 1) % 3], ys[(e + 1) % 3]),
                                 y_first)
            w = Signal(walker_layout(CFG), name=f"w{e}")
            m.d.comb += [w[k].eq(v) for k, v in start.items()]
            walkers.append(w)
        state = [(w.bound, w.rem) for w in walkers]
        out = []
        for _ in range(ROWS):
            out += span_bounds(m, walkers, [b for b, _ in state])
            state = [walker_next(m, w, *now) for w, now in zip(walkers, state, strict=True)]
        return out

    inputs = {**{f"x{k}": xs[k] for k in range(3)}, **{f"y{k}": ys[k] for k in range(3)},
              "y_first": y_first}
    tris = [oriented(t) for t in triangles]
    cases = [{**{f"x{k}": int(v[k, 0]) for k in range(3)},
              **{f"y{k}": int(v[k, 1]) for k in range(3)},
              "y_first": int(first_row(v[:, 1].min(), S))} for v in tris]
    results = evaluate(build, inputs, cases)
    for v, got in zip(tris, results, strict=True):
        ras = rasterise(v[None], 1 << 13, 1 << 13, S)
        for r in range(min(ROWS, ras.lo.size)):
            lo, hi = got[2 * r], got[2 * r + 1]
            if ras.hi[r] > ras.lo[r] or hi > lo:
                assert (lo, hi) == (ras.lo[r], ras.hi[r]), (v.tolist(), r)


coordinate = st.integers(-LIMIT, LIMIT)
anywhere = st.lists(st.tuples(coordinate, coordinate), min_size=3, max_size=3)


@settings(max_examples=6, deadline=None)
@given(st.lists(anywhere, min_size=30, max_size=30))
def test_walkers_give_the_raster_interval_anywhere(triangles):
    """Vertices anywhere in the coordinate range: quotients up to the edge
    functions' width, negative numerators, steps of many pixels."""
    check_walked_rows(triangles)


near = st.integers(-40, 40)
small = st.tuples(st.tuples(near, near), st.tuples(near, st.integers(-3, 3)),
                  st.tuples(near, near), st.booleans())


@settings(max_examples=6, deadline=None)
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
