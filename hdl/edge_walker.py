"""The raster's edge walkers: each edge's bound on a row's span, stepped from
row to row without a division.

:func:`arcshade.model.raster.rasterise` bounds row ``y``'s span by each
edge ``a -> b`` of the triangle, oriented with its inside on the left:
pixel ``x`` is inside when ``alpha x >= need(y)``, with ``alpha = -dy one``
and ``need(y) = thresh - E(half, py)``. With ``d = |alpha|`` that is one
floor division per edge and row:

- ``alpha > 0`` bounds the span from the left, ``lo >= (need + d - 1) // d``;
- ``alpha < 0`` from the right, ``hi <= (d - need) // d``;
- ``alpha = 0`` (a horizontal edge) empties the row when ``need > 0``:
  the right-hand numerator with ``d = 0``, divided by 1, is ``-need``,
  negative then.

``need`` falls by ``dx one`` from one row to the next, so each numerator
moves by a constant ``delta``. The setup divides twice per edge, the first
row's numerator and ``delta`` (quotient and remainder each:
``model/setup_graph.SetupGraph.walker_start``); a row then
adds the step's quotient and remainder to its own, and carries one when the
remainders reach ``d``: ``(n + delta) // d = n // d + delta // d + c``,
``c = (n % d + delta % d >= d)``. The row unit has no divider.
"""

from __future__ import annotations

from amaranth.hdl import Module, Mux, Value, signed, unsigned
from amaranth.lib import data
from arcshade.model.config import PipelineConfig
from arcshade.model.raster import centre
from arcshade.model.row_graph import walker_widths

from .fixed import node

__all__ = ["walker_layout", "walker_next", "covers_screen", "row_flags"]


def walker_layout(cfg: PipelineConfig) -> data.StructLayout:
    """One edge's walker: the bound at the current row, its remainder, the
    step and its remainder, the divisor, and which side the edge bounds."""
    bound, divisor, step = walker_widths(cfg)
    return data.StructLayout({
        "bound": signed(bound), "rem": unsigned(divisor),
        "step": signed(step), "rem_step": unsigned(divisor),
        "divisor": unsigned(divisor),
        "left": unsigned(1),  # alpha > 0: a bound on lo
        "right": unsigned(1),  # alpha < 0: a bound on hi; neither: horizontal
    })


def walker_next(m: Module, walker, bound, rem) -> tuple[Value, Value]:
    """The bound and remainder of the row after one at ``bound``, ``rem``,
    for the walker view ``walker`` (its step, remainder step and divisor)."""
    total = node(m, Value.cast(rem) + walker.rem_step)
    carry = node(m, total >= walker.divisor)
    new_rem = node(m, Mux(carry, total - walker.divisor, total)[: len(walker.divisor)])
    return node(m, bound + walker.step + carry, signed(len(bound))), new_rem


def _extreme(m: Module, c, beats) -> Value:
    """The greatest (or least) of three values by ``beats`` (``>=`` or
    ``<=``), from their three comparisons at once rather than in a chain."""
    b01, b02, b12 = (node(m, beats(c[i], c[j])) for i, j in ((0, 1), (0, 2), (1, 2)))
    return node(m, Mux(b01 & b02, c[0], Mux(~b01 & b12, c[1], c[2])))


def covers_screen(m: Module, walkers, bounds, width: int) -> Value:
    """Whether the interval of :func:`span_bounds`, clipped to ``[0,
    width)``, holds a pixel, with narrower logic: each bound is clipped
    first (clipping is monotone, so the clipped greatest bound is the
    greatest clipped bound), and the clipped bounds compare as words of the
    screen's width. A row's handshake reads this (:func:`row_flags`), a row
    ahead, not the interval."""
    narrow = unsigned(max(width, 1).bit_length())
    los, his = [], []
    flat_out = Value.cast(0)
    for w, bound in zip(walkers, bounds, strict=True):
        bound = Value.cast(bound)
        clipped = node(m, Mux(bound < 0, 0, Mux(bound > width, width, bound)), narrow)
        left, right = Value.cast(w["left"]), Value.cast(w["right"])
        # 0 and width are the clip's own limits: a walker that bounds no side
        # leaves that side at the screen's edge
        los.append(node(m, Mux(left, clipped, 0), narrow))
        his.append(node(m, Mux(right, clipped, width), narrow))
        flat_out = flat_out | (~left & ~right & (bound < 0))
    lo = _extreme(m, los, lambda a, b: a >= b)
    hi = _extreme(m, his, lambda a, b: a <= b)
    return node(m, ~flat_out & (hi > lo))


def row_flags(m: Module, cfg: PipelineConfig, walkers, bounds, y, mid_y,
              width: int) -> tuple[Value, Value]:
    """Row ``y``'s two flags, from the three walkers (views or dicts of
    :func:`walker_layout`) and their bounds at it: whether it shows a pixel
    (a screen row, ``y >= 0``, that :func:`covers_screen`), and whether it
    uses short edge 1 (its centre above ``mid_y``, the middle vertex's y)."""
    s = cfg.formats.subpixel_bits
    py = node(m, centre(Value.cast(y), s))
    visible = node(m, (Value.cast(y) >= 0) & covers_screen(m, walkers, bounds, width))
    return visible, node(m, py < mid_y)
