"""Triangle setup: a triangle record to everything its rows need."""

from __future__ import annotations

import numpy as np
from amaranth.hdl import Array, Const, Module, Mux, Signal, Value, signed, unsigned
from amaranth.lib import data
from arcshade.model.config import OFFSET_RECIP_BITS, Form, Interpolation, Mode, PipelineConfig
from arcshade.model.geometry import EDGE_ENDS
from arcshade.model.raster import centre

from .arc import ArcLogic
from .divider import divmod_unsigned
from .edge_walker import row_flags, walker_layout, walker_start
from .fixed import fixed_shape, node
from .records import LANES, TRI_BITS, coef_layout, diff_format, lanes_of, state_format
from .scaled import EXP_BITS, SValue
from .stages import aligned, in_last_stage

__all__ = [
    "EDGE_CYCLES",
    "triangle_layout",
    "setup_layout",
    "edge_layout",
    "sort_vertices",
    "edge_setup",
    "needs_subdivision",
    "triangle_fields",
    "triangle_setup",
    "shared_triangle_setup",
]

#: the rows of a triangle: signed row indices
ROW_BITS = 14


def vertex_layout(cfg: PipelineConfig) -> data.StructLayout:
    coord = fixed_shape(cfg.formats.coord)
    return data.StructLayout({"x": coord, "y": coord})


def record_lanes(cfg: PipelineConfig) -> int:
    """Lanes of a vertex in a triangle record: the normal's three, or the
    Gouraud baseline's one intensity."""
    return 1 if cfg.method.interpolation is Interpolation.GOURAUD else LANES


def triangle_layout(cfg: PipelineConfig) -> data.StructLayout:
    """A triangle record: its index, three vertices (``sfix(12,
    subpixel_bits)``) and three normals (``sfix(1, normal_frac)``, the front
    end's rounding of unit normals), or for the Gouraud baseline three
    intensities in the same format."""
    return data.StructLayout({
        "tri": unsigned(TRI_BITS),
        "v": data.ArrayLayout(vertex_layout(cfg), 3),
        "n": data.ArrayLayout(lanes_of(cfg.formats.normal, record_lanes(cfg)), 3),
    })


def scaled_layout(cfg: PipelineConfig) -> data.StructLayout:
    return data.StructLayout({"mant": unsigned(cfg.formats.coef_bits),
                              "exp": signed(EXP_BITS)})


def edge_layout(cfg: PipelineConfig) -> data.StructLayout:
    """One edge, top to bottom: geometry, the reciprocal for row offsets,
    the raster's walker along it, and its recurrence (first ``2p`` values,
    phase states, coefficient)."""
    p = cfg.method.lookahead
    st = state_format(cfg)
    ph = diff_format(cfg) if cfg.method.form is Form.DIFFERENCE else st
    coord = fixed_shape(cfg.formats.coord)
    return data.StructLayout({
        "ax": coord, "ay": coord,
        "dx": signed(coord.width + 1), "dy": signed(coord.width + 1),
        "first_row": signed(ROW_BITS),
        "recip": unsigned(OFFSET_RECIP_BITS + 1),
        "walk": walker_layout(cfg),
        "init": data.ArrayLayout(lanes_of(st), 2 * p),
        "phase": data.ArrayLayout(lanes_of(ph), p),
        "coef": coef_layout(cfg),
    })


def setup_layout(cfg: PipelineConfig) -> data.StructLayout:
    """What the row unit needs of a triangle."""
    coord = fixed_shape(cfg.formats.coord)
    return data.StructLayout({
        "tri": unsigned(TRI_BITS),
        "v": data.ArrayLayout(data.StructLayout({"x": coord, "y": coord}), 3),  # sorted
        "flip": unsigned(1),  # sorted vertices wind negatively
        "subdivide": unsigned(1),  # cos psi below method.subdivide_below
        "long_left": unsigned(1),
        "first_row": signed(ROW_BITS),
        "rows": unsigned(ROW_BITS),
        "mid_y": coord,  # V1.y: rows above it use edge 1, the rest edge 2
        # row 0's flags (edge_walker.row_flags): the row unit's handshake
        # reads them at once, as a register, when it takes the triangle
        "first_visible": unsigned(1),
        "first_short_is_1": unsigned(1),
        "edges": data.ArrayLayout(edge_layout(cfg), 3),
        "k": scaled_layout(cfg),  # per-triangle mode: the polygon's k
        "inv_m": scaled_layout(cfg),  # and 1 / (longest scanline)
    })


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


def first_row(y, s):
    """``ceil((y - half) / one)``: the first row centre at or below ``y``."""
    return (Value.cast(y) - (1 << s >> 1) + (1 << s) - 1) >> s


def sort_vertices(m: Module, cfg: PipelineConfig, rec):
    """The vertices of triangle record ``rec`` sorted by ``(y, x)``, stably
    (three compare-and-swaps): lists ``x``, ``y`` of three values and ``n``
    of three lane vectors (the normals with their guard bits)."""
    f = cfg.formats
    vx = [Value.cast(rec.v[k].x) for k in range(3)]
    vy = [Value.cast(rec.v[k].y) for k in range(3)]
    # a Gouraud record's intensity is the first lane; the others are zero,
    # so the edges' logic for them folds away
    nn = [[node(m, Value.cast(rec.n[k][i]).as_signed() << f.guard_bits)
           if i < record_lanes(cfg) else Value.cast(0) for i in range(LANES)]
          for k in range(3)]
    items = [(vx[k], vy[k], nn[k]) for k in range(3)]

    def cswap(a, b):
        (ax, ay, an), (bx, by, bn) = a, b
        sw = node(m, (ay > by) | ((ay == by) & (ax > bx)))

        def pick(u, v):
            return node(m, Mux(sw, v, u)), node(m, Mux(sw, u, v))

        x0, x1 = pick(ax, bx)
        y0, y1 = pick(ay, by)
        lanes = [pick(an[i], bn[i]) for i in range(LANES)]
        return (x0, y0, [p[0] for p in lanes]), (x1, y1, [p[1] for p in lanes])

    items[0], items[1] = cswap(items[0], items[1])
    items[1], items[2] = cswap(items[1], items[2])
    items[0], items[1] = cswap(items[0], items[1])
    return [it[0] for it in items], [it[1] for it in items], [it[2] for it in items]


def edge_setup(m: Module, cfg: PipelineConfig, top, bot, reverse, y_first) -> tuple[dict, Value]:
    """One edge from its top and bottom vertices (each ``(x, y, n)`` of
    sorted values, as :func:`sort_vertices` gives them): a dict of values
    for :func:`edge_layout`, and the edge's chord word (for the
    subdivision flag, :func:`needs_subdivision`). The raster walks the
    edge from bottom to top where ``reverse`` (:func:`raster_reversed`),
    from the triangle's first row ``y_first``."""
    f = cfg.formats
    s = f.subpixel_bits
    one = 1 << s
    al = ArcLogic(m, cfg)
    (xa, ya, na), (xb, yb, nb) = top, bot
    dy = node(m, yb - ya)
    dx = node(m, xb - xa)
    er = node(m, first_row(ya, s))
    offset = node(m, (centre(er, s) - ya) << (f.offset_frac - s))
    inv = al.scaled(one, 0).div(m, al.scaled(dy, 0))
    d = al.short_offset(offset, inv)
    chord = al.chord_x(na, nb)
    if cfg.method.linear:
        k = al.no_coefficient()
        n0, d1 = al.linear_start(na, nb, d, inv.minimum_one())
    else:
        k = al.arc_coefficient(chord, inv.minimum_one())
        n0, d1 = al.arc_start(na, nb, d, k)
    c1, cp = al.recurrence_coefficients(k)
    init, phase = al.prologue(n0, d1, c1)
    recip, _ = divmod_unsigned(m, Const(1 << OFFSET_RECIP_BITS, OFFSET_RECIP_BITS + 1),
                               Mux(dy > 0, dy * one, one))
    a = (node(m, Mux(reverse, xb, xa)), node(m, Mux(reverse, yb, ya)))
    b = (node(m, Mux(reverse, xa, xb)), node(m, Mux(reverse, ya, yb)))
    return {
        "ax": xa, "ay": ya, "dx": dx, "dy": dy, "first_row": er, "recip": recip,
        "walk": walker_start(m, cfg, a, b, y_first),
        "init": init, "phase": phase,
        "coef": al.prepare(cp if cfg.method.lookahead > 1 else c1),
    }, chord


def raster_reversed(edge, flip) -> Value:
    """The raster runs around a triangle with its inside on the left:
    ``V0 -> V1 -> V2`` of the sorted vertices, or ``V0 -> V2 -> V1`` where
    they wind negatively (``flip``). So it walks edge 0 (``V0 V2``) from
    bottom to top unless flipped, and edges 1 and 2 only when flipped."""
    return Value.cast(flip) ^ (Value.cast(edge) == 0)


def needs_subdivision(cfg: PipelineConfig, chord) -> Value:
    """An edge's chord word says its cosine is below ``subdivide_below``."""
    return Value.cast(chord) > chord_limit(cfg)


def triangle_fields(m: Module, cfg: PipelineConfig, x, y, n, height: int) -> dict:
    """Everything of a setup record but its edges and subdivision flag, from
    the sorted vertices: a dict of values for :func:`setup_layout`."""
    f = cfg.formats
    s = f.subpixel_bits
    one, half = 1 << s, (1 << s) >> 1
    al = ArcLogic(m, cfg)
    dx01, dy01 = node(m, x[1] - x[0]), node(m, y[1] - y[0])
    dy02 = node(m, y[2] - y[0])
    cross = node(m, dx01 * dy02 - dy01 * (x[2] - x[0]))
    # the raster's area: the same cross product of the sorted vertices
    live = cross != 0
    y_first = node(m, first_row(y[0], s))
    y_last = node(m, (y[2] - half) >> s)
    y_last = node(m, Mux(y_last > height - 1, height - 1, y_last))
    rows = node(m, Mux(live & (y_last >= y_first), y_last - y_first + 1, 0))
    out = {
        "v": [{"x": x[k], "y": y[k]} for k in range(3)],
        "flip": cross < 0, "long_left": cross > 0,
        "first_row": y_first, "rows": rows, "mid_y": y[1],
        "k": {"mant": 0, "exp": 0}, "inv_m": {"mant": 0, "exp": 0},
    }
    if cfg.method.mode is Mode.PER_TRIANGLE:
        # the longest scanline through V1: its far normal by nlerp on edge 0
        w = al.scaled(dy01, 0).div(m, al.scaled(dy02, 0))
        nc = [al.lane(n[0][i] + w.scale_fixed(al.lane(n[2][i] - n[0][i]), f.rounding, m))
              for i in range(LANES)]
        inv_norm = al.scaled(node(m, sum(v * v for v in nc)), -2 * f.state_frac).recip(m).sqrt(m)
        nc = [al.lane(inv_norm.scale_fixed(nc[i], f.rounding, m)) for i in range(LANES)]
        x3 = al.chord_x(n[1], nc)
        abs_cross = node(m, Mux(cross < 0, -cross, cross))
        inv_m = al.scaled(node(m, dy02 * one), 0).div(m, al.scaled(abs_cross, 0))
        k = al.arc_coefficient(x3, inv_m.minimum_one())
        out["k"] = {"mant": k.mant, "exp": k.exp}
        out["inv_m"] = {"mant": inv_m.mant, "exp": inv_m.exp}
    return out


def first_row_flags(m: Module, cfg: PipelineConfig, out: dict, width: int) -> dict:
    """The record ``out``'s (a dict for :func:`setup_layout`, its edges
    formed) flags of row 0, to add to it."""
    walkers = [edge["walk"] for edge in out["edges"]]
    visible, short_is_1 = row_flags(m, cfg, walkers, [w["bound"] for w in walkers],
                                    out["first_row"], out["mid_y"], width)
    return {"first_visible": visible, "first_short_is_1": short_is_1}


def triangle_setup(m: Module, cfg: PipelineConfig, rec, width: int, height: int) -> dict:
    """The setup logic of one triangle record (a view of
    :func:`triangle_layout`), all three edges at once, for a screen of
    ``width`` x ``height``: a dict of values for :func:`setup_layout`."""
    x, y, n = sort_vertices(m, cfg, rec)
    out = triangle_fields(m, cfg, x, y, n, height)
    edges = [edge_setup(m, cfg, (x[t], y[t], n[t]), (x[b], y[b], n[b]),
                        raster_reversed(e, out["flip"]), out["first_row"])
             for e, (t, b) in enumerate(EDGE_ENDS.tolist())]
    flags = [needs_subdivision(cfg, chord) for _, chord in edges]
    out.update(tri=rec.tri, edges=[e for e, _ in edges], subdivide=sum(flags) != 0)
    out.update(first_row_flags(m, cfg, out, width))
    return out


#: cycles the shared edge datapath takes for a triangle: one per edge
EDGE_CYCLES = len(EDGE_ENDS)


def shared_triangle_setup(m: Module, cfg: PipelineConfig, rec, step, enable,
                          width: int, height: int) -> dict:
    """:func:`triangle_setup` with one edge datapath for the three edges: in
    a cycle with ``enable`` and ``step == e`` it forms edge ``e``, keeping
    edges 0 and 1 in registers. In the cycle with ``step == 2`` the dict
    holds the whole record, edge 2 as it is formed, provided ``rec`` held
    still since ``step`` was 0. Within :class:`~arcshade.hdl.stages.Stages`
    each of those cycles comes the pipeline's depth later, and so does the
    record."""
    x, y, n = sort_vertices(m, cfg, rec)
    out = triangle_fields(m, cfg, x, y, n, height)

    def at(end, values):
        # the vertex value at this cycle's edge's top (end 0) or bottom (1)
        return node(m, Array(values[k] for k in EDGE_ENDS[:, end].tolist())[step])

    top, bot = ((at(end, x), at(end, y), [at(end, [v[i] for v in n]) for i in range(LANES)])
                for end in (0, 1))
    edge, chord = edge_setup(m, cfg, top, bot, raster_reversed(step, out["flip"]),
                             out["first_row"])
    flag = node(m, needs_subdivision(cfg, chord))
    # the edge, and the cycle it was started in, as they leave the pipeline
    out, edge, flag, step, enable, tri = aligned(
        [out, edge, flag, node(m, step), node(m, enable), node(m, rec.tri)])
    kept = [Signal(edge_layout(cfg), name=f"edge_{e}", reset_less=True)
            for e in range(EDGE_CYCLES - 1)]
    flagged = Signal()  # an earlier edge of this triangle needs subdivision
    in_last_stage(*(Value.cast(k) for k in kept), flagged)
    for e, reg in enumerate(kept):
        with m.If(enable & (step == e)):
            m.d.sync += assign(reg, edge)
    with m.If(enable):
        m.d.sync += flagged.eq(flag | ((step != 0) & flagged))
    out.update(tri=tri, edges=[*kept, edge], subdivide=flagged | flag)
    out.update(first_row_flags(m, cfg, out, width))
    return out


def assign(view, value) -> list:
    """Statements assigning nested dicts and lists of values to a view."""
    if isinstance(value, dict):
        return [st for k, v in value.items() for st in assign(view[k], v)]
    if isinstance(value, (list, tuple)):
        return [st for k, v in enumerate(value) for st in assign(view[k], v)]
    return [view.eq(value)]


def scaled_of(view, bits: int) -> SValue:
    return SValue(view.mant, view.exp, bits)
