"""The triangle setup's records: the triangle that enters it and the setup
record that leaves it (``hdl/pipeline.TriangleSetup`` forms one from the
other, on the schedule of ``model/setup_graph.triangle_graph``)."""

from __future__ import annotations

from amaranth.hdl import signed, unsigned
from amaranth.lib import data
from arcshade.model.config import OFFSET_RECIP_BITS, Form, PipelineConfig
from arcshade.model.setup_graph import record_lanes

from .edge_walker import walker_layout
from .fixed import fixed_shape
from .records import TRI_BITS, coef_layout, diff_format, lanes_of, state_format
from .scaled import EXP_BITS, SValue

__all__ = ["ROW_BITS", "triangle_layout", "setup_layout", "edge_layout", "assign", "scaled_of"]

#: the rows of a triangle: signed row indices
ROW_BITS = 14


def vertex_layout(cfg: PipelineConfig) -> data.StructLayout:
    coord = fixed_shape(cfg.formats.coord)
    return data.StructLayout({"x": coord, "y": coord})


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


def assign(view, value) -> list:
    """Statements assigning nested dicts and lists of values to a view."""
    if isinstance(value, dict):
        return [st for k, v in value.items() for st in assign(view[k], v)]
    if isinstance(value, (list, tuple)):
        return [st for k, v in enumerate(value) for st in assign(view[k], v)]
    return [view.eq(value)]


def scaled_of(view, bits: int) -> SValue:
    return SValue(view.mant, view.exp, bits)
