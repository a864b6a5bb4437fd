"""Stream payloads of the pipeline, as :mod:`amaranth.lib.data` layouts.

Every layout is derived from a :class:`~arcshade.model.config.PipelineConfig`
so that its widths follow the configured formats. ``docs/rtl.md`` draws them.
"""

from __future__ import annotations

import numpy as np
from amaranth.hdl import Shape, signed, unsigned
from amaranth.lib import data
from arcshade.model.config import COORD_INT_BITS, Form, Interpolation, PipelineConfig
from arcshade.model.effects import INTENSITY_BITS
from arcshade.model.fixed import FixedFormat

from .fixed import fixed_shape

__all__ = [
    "LANES",
    "TRI_BITS",
    "SHIFT_BITS",
    "state_format",
    "diff_format",
    "lanes_of",
    "field_at",
    "span_lanes",
    "lane_pixel_layout",
    "output_lane_layout",
    "span_start_layout",
    "pixel_layout",
    "pack",
    "unpack",
    "leaves",
    "unpack_bytes",
]

#: lanes of a normal (x, y, z)
LANES = 3
#: width of a triangle index
TRI_BITS = 20
#: width of a coefficient's right shift (0 .. 62)
SHIFT_BITS = 6
#: pixel coordinates: signed, one bit more than the screen coordinates
PIXEL_BITS = COORD_INT_BITS + 2


def state_format(cfg: PipelineConfig) -> FixedFormat:
    """Normals, edge and span state: ``sfix(1, state_frac)``."""
    return cfg.formats.state


def diff_format(cfg: PipelineConfig) -> FixedFormat:
    """The difference ``D`` of the difference form."""
    f = cfg.formats
    return FixedFormat(True, 2, f.state_frac + f.diff_guard_bits)


def lanes_of(fmt: FixedFormat, count: int = LANES) -> data.ArrayLayout:
    return data.ArrayLayout(fixed_shape(fmt), count)


def field_at(view, path: str):
    """The field of a record view at a dotted path (``edges.0.walk.bound``),
    as an operation graph names its inputs and outputs."""
    for part in path.split("."):
        view = view[int(part)] if part.isdigit() else view[part]
    return view


def span_lanes(cfg: PipelineConfig) -> int:
    """Lanes the span unit steps: the normal's three components or the
    effects' dot products (:mod:`arcshade.model.effects`); for the Gouraud
    baseline the intensity alone."""
    if cfg.method.interpolation is Interpolation.GOURAUD:
        return 1
    return cfg.effects.lane_count


def coef_layout(cfg: PipelineConfig) -> data.StructLayout:
    """A recurrence coefficient: ``k`` as mantissa and right shift (the shift
    already includes ``diff_guard_bits``), or ``2 cos phi`` for the direct
    form."""
    if cfg.method.form is Form.DIRECT:
        return data.StructLayout({"c2": signed(cfg.formats.state_frac + 3)})
    return data.StructLayout({"mant": unsigned(cfg.formats.coef_bits),
                              "shift": unsigned(SHIFT_BITS)})


def span_start_layout(cfg: PipelineConfig) -> data.StructLayout:
    """What the row unit hands the span unit for one row.

    tri, y : the triangle and the row
    x : the first covered pixel (``lo``; may be left of the screen)
    steps : pixels to step (``> 0``); hidden : of those, how many are off
        screen to the left (stepped, not output)
    init : ``N(0) .. N(2p-1)``, state words, one per lane
    phase : per phase ``j`` the difference ``N(p+j) - N(j)`` (``D`` format)
        or, for the direct form, ``N(j)``
    coef : the phases' coefficient ``k_p`` (or ``2 cos(p phi)``)
    """
    p = cfg.method.lookahead
    st = state_format(cfg)
    ph = diff_format(cfg) if cfg.method.form is Form.DIFFERENCE else st
    return data.StructLayout({
        "tri": unsigned(TRI_BITS),
        "y": signed(PIXEL_BITS),
        "x": signed(PIXEL_BITS),
        "steps": unsigned(PIXEL_BITS),
        "hidden": unsigned(PIXEL_BITS),
        "init": data.ArrayLayout(lanes_of(st, span_lanes(cfg)), 2 * p),
        "phase": data.ArrayLayout(lanes_of(ph, span_lanes(cfg)), p),
        "coef": coef_layout(cfg),
    })


def output_lane_layout(cfg: PipelineConfig) -> data.StructLayout:
    """A pixel's triangle, position and each lane rounded to
    ``sfix(1, normal_frac)``: what the span unit outputs, or for the Phong
    baseline the normalisation unit."""
    return data.StructLayout({
        "tri": unsigned(TRI_BITS),
        "x": signed(PIXEL_BITS),
        "y": signed(PIXEL_BITS),
        "lanes": lanes_of(cfg.formats.normal, span_lanes(cfg)),
    })


def lane_pixel_layout(cfg: PipelineConfig) -> data.StructLayout:
    """What the span unit outputs per pixel: :func:`output_lane_layout`, but
    for the Phong baseline its lanes are the state words, unrounded, which
    the normalisation unit divides by their length."""
    if cfg.method.interpolation is not Interpolation.PHONG:
        return output_lane_layout(cfg)
    fields = dict(output_lane_layout(cfg).members)
    fields["lanes"] = lanes_of(state_format(cfg), span_lanes(cfg))
    return data.StructLayout(fields)


def pixel_layout(cfg: PipelineConfig) -> data.StructLayout:
    """A pixel record at the pipeline's output: :func:`output_lane_layout`,
    and when the effects shade, the 8-bit ``intensity`` (the lanes stay in
    the record so that co-simulation checks them bit for bit as well)."""
    fields = dict(output_lane_layout(cfg).members)
    if cfg.effects.shade:
        fields["intensity"] = unsigned(INTENSITY_BITS)
    return data.StructLayout(fields)


def _width(shape) -> int:
    return shape.size if isinstance(shape, data.Layout) else Shape.cast(shape).width


def pack(shape, value) -> int:
    """The bit pattern of ``value`` (nested dicts and lists of ints) in
    ``shape`` (a layout or a plain shape), as a Python int."""
    if isinstance(shape, data.StructLayout):
        word = 0
        for name, field in shape:
            word |= pack(field.shape, value[name]) << field.offset
        return word
    if isinstance(shape, data.ArrayLayout):
        size = _width(shape.elem_shape)
        word = 0
        for k in range(shape.length):
            word |= pack(shape.elem_shape, value[k]) << (k * size)
        return word
    return int(value) & ((1 << _width(shape)) - 1)


def unpack(shape, word: int):
    """The inverse of :func:`pack`: nested dicts and lists of ints, signed
    fields sign-extended."""
    if isinstance(shape, data.StructLayout):
        return {name: unpack(field.shape, word >> field.offset) for name, field in shape}
    if isinstance(shape, data.ArrayLayout):
        size = _width(shape.elem_shape)
        return [unpack(shape.elem_shape, word >> (k * size)) for k in range(shape.length)]
    s = Shape.cast(shape)
    v = word & ((1 << s.width) - 1)
    return v - (1 << s.width) if s.signed and v >> (s.width - 1) else v


def leaves(shape, offset: int = 0, name: str = ""):
    """The scalar fields of ``shape`` as ``(name, offset, width, signed)``,
    nested names joined with dots (``lanes.0``), in bit order."""
    if isinstance(shape, data.StructLayout):
        for key, field in shape:
            yield from leaves(field.shape, offset + field.offset, f"{name}{key}.")
    elif isinstance(shape, data.ArrayLayout):
        size = _width(shape.elem_shape)
        for k in range(shape.length):
            yield from leaves(shape.elem_shape, offset + k * size, f"{name}{k}.")
    else:
        s = Shape.cast(shape)
        yield name.rstrip("."), offset, s.width, s.signed


def unpack_bytes(shape, records) -> dict:
    """:func:`unpack` for many records at once.

    records : (N, B) uint8, each row a record's little-endian bytes
        (``B >= ceil(width / 8)``)
    returns : ``{leaf name: (N,) int64}`` for every scalar field of
        ``shape`` of at most 63 bits (see :func:`leaves`), sign-extended
    """
    records = np.asarray(records, dtype=np.uint8)
    bits = np.unpackbits(records, axis=1, bitorder="little")
    out = {}
    for name, offset, width, is_signed in leaves(shape):
        if width > 63:
            continue
        weights = np.int64(1) << np.arange(width, dtype=np.int64)
        v = bits[:, offset:offset + width].astype(np.int64) @ weights
        if is_signed:
            v = np.where(v >> (width - 1), v - (np.int64(1) << width), v)
        out[name] = v
    return out
