"""The pipeline's data flow, written once for the float64 algorithm and the
fixed-point golden model.

Stages (see ``docs/design.md`` for the hardware behind each):

Every ``1 - cos psi`` is formed as half the squared chord, ``|Nb - Na|**2 / 2``:
equal to ``1 - Na.Nb`` for unit vectors, but insensitive to the few-LSB length
errors of recurrence outputs, which would swamp ``1 - Na.Nb`` at small angles.

1. **Triangle setup** -- per edge: the arc from its top to its bottom vertex
   normal, its coefficient from its length in rows, its start values at the
   first row centre. Per triangle (``per-triangle`` mode): the longest
   scanline's cosine and length, hence the polygon's coefficient.
2. **Edge stepping** -- each edge's arc, one value per row.
3. **Span start** -- per row: the arc from the left edge's normal towards the
   right edge's, its first pixel's normal and first step; in ``per-scanline``
   mode also the row's own coefficient.

An arc shorter than one step (an edge spanning less than one row, a span
narrower than one pixel) holds at most one sample. Its step is clamped to the
whole arc and its start offset rescaled to match (``short_offset`` and ``clamp_step``), so the
coefficient never exceeds that of the arc's own angle.

The baselines (``method.interpolation``, :class:`~arcshade.model.config.Interpolation`)
step the same stages along straight lines: an edge's or span's first value
``Na + d (Nb - Na) / m`` and step ``(Nb - Na) / m``, and the recurrence
with ``k = 0``. Gouraud's "normals" are the vertex intensities in the first
component (the others zero), and its span unit steps that lane alone.
4. **Span recurrence** -- one value per pixel, from the first covered pixel
   (which may be off screen to the left) to the last visible one.

:func:`interpolate` drives the stages; an *arith* object supplies each
stage's arithmetic: :class:`~arcshade.model.algorithm.FloatArith` (float64,
the algorithm itself) or :class:`~arcshade.model.golden.FixedArith` (the
bit-true integers of the RTL). Both keep the same structure, so the
quantisation error they differ by is the hardware's alone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import Interpolation, Method, Mode
from .geometry import EDGE_ENDS, Frame
from .recurrence import run_arcs

__all__ = ["ArcInputs", "Interpolated", "interpolate"]


@dataclass(frozen=True)
class Interpolated:
    """Result of :func:`interpolate`.

    values : (P, L) normals (or dot-product lanes) at the visible pixels, stream order (float64 or
        int64 state words, by the arith used)
    row, x, step : (P,) int64 each pixel's row, column and index along its span
    subdivide : (T,) bool triangles whose ``cos psi`` is below the threshold
    cos_psi : (T,) float64 the least pairwise cosine of each triangle's normals
    arcs : ``{"edge": ArcInputs, "span": ArcInputs}``: what each recurrence
        stage was given (for stage-by-stage checks of an RTL)
    """

    values: np.ndarray
    row: np.ndarray
    x: np.ndarray
    step: np.ndarray
    subdivide: np.ndarray
    cos_psi: np.ndarray
    arcs: dict


@dataclass(frozen=True)
class ArcInputs:
    """The inputs of one recurrence stage (``A`` arcs, see
    :func:`~arcshade.model.recurrence.run_arcs`): ``n`` values wanted, first
    values ``n0`` and steps ``d1`` (``(A, 3)``), coefficients ``coef1`` and
    ``coefp``."""

    n: np.ndarray
    n0: np.ndarray
    d1: np.ndarray
    coef1: object
    coefp: object


def interpolate(frame: Frame, method: Method, arith, lanes=None) -> Interpolated:
    """Run the pipeline's stages on a prepared frame with one arithmetic;
    with ``lanes`` (an :class:`~arcshade.model.effects.Effects` of
    dot-product lanes) the span unit steps their projections instead of
    the normal."""
    t = frame.triangles
    n = arith.normals(frame)  # (T, 3, 3)

    # -- 1. triangle setup -------------------------------------------------
    pairs = ((0, 1), (1, 2), (0, 2))
    x_pairs = [arith.x_to_float(arith.chord_x(n[:, a], n[:, b])) for a, b in pairs]
    cos_pairs = 1.0 - np.stack(x_pairs, axis=1)
    cos_psi = cos_pairs.min(axis=1) if t else np.zeros(0)
    subdivide = cos_psi < method.subdivide_below

    na = n[:, EDGE_ENDS[:, 0]].reshape(3 * t, 3)
    nb = n[:, EDGE_ENDS[:, 1]].reshape(3 * t, 3)
    inv_e = arith.edge_inverse_length(frame)  # per flat edge
    d_e = arith.short_offset(arith.edge_start_offset(frame), inv_e)
    if method.linear:  # the baselines: straight lines, no coefficient
        k_e = arith.no_coefficient(3 * t)
        n0_e, d1_e = arith.linear_start(na, nb, d_e, arith.clamp_step(inv_e))
    else:
        k_e = arith.arc_coefficient(arith.chord_x(na, nb), arith.clamp_step(inv_e), method)
        n0_e, d1_e = arith.arc_start(na, nb, d_e, k_e, method)
    c1_e, cp_e = arith.recurrence_coefficients(k_e, method)

    # -- 2. edge stepping --------------------------------------------------
    rows_e = frame.edge_rows.reshape(-1)
    edge_vals = run_arcs(rows_e, n0_e, d1_e, method.form, c1_e, cp_e, method.lookahead, arith.ops)
    edge_off = np.cumsum(rows_e) - rows_e

    # -- 3. span start -----------------------------------------------------
    steps = frame.steps
    live = steps > 0
    rows = np.flatnonzero(live)
    tri = frame.raster.tri[rows]
    el = tri * 3 + frame.left[rows]
    er = tri * 3 + frame.right[rows]
    nl = edge_vals[edge_off[el] + frame.left_row[rows]]
    nr = edge_vals[edge_off[er] + frame.right_row[rows]]
    d_l, d_r = arith.row_offsets(frame, rows)
    if method.linear:
        inv_m = arith.span_inverse_length(frame, rows, d_l, d_r)
        k_s = arith.no_coefficient(rows.size)
        d_s = arith.short_offset(d_l, inv_m)
        n0_s, d1_s = arith.linear_start(nl, nr, d_s, arith.clamp_step(inv_m))
        if method.interpolation is Interpolation.GOURAUD:  # the intensity alone
            n0_s, d1_s = n0_s[:, :1], d1_s[:, :1]
    elif method.mode is Mode.PER_TRIANGLE:
        x3, inv_m = arith.longest_scanline(frame, n)
        k_s = arith.arc_coefficient(x3, arith.clamp_step(inv_m), method)[tri]
        d_s = arith.short_offset(d_l, inv_m[tri])
    else:
        inv_m = arith.span_inverse_length(frame, rows, d_l, d_r)
        k_s = arith.arc_coefficient(arith.chord_x(nl, nr), arith.clamp_step(inv_m), method)
        d_s = arith.short_offset(d_l, inv_m)
    if not method.linear:
        n0_s, d1_s = arith.arc_start(nl, nr, d_s, k_s, method, c=arith.dot(nl, nr))
    if lanes is not None:  # the recurrence is linear: it steps N.V as it steps N
        n0_s, d1_s = arith.project(n0_s, lanes), arith.project(d1_s, lanes)
    c1_s, cp_s = arith.recurrence_coefficients(k_s, method)

    # -- 4. span recurrence ------------------------------------------------
    row, x, step = frame.pixel_rows()
    span_of_row = np.cumsum(live) - 1  # index among the live rows
    values = run_arcs(steps[rows], n0_s, d1_s, method.form, c1_s, cp_s, method.lookahead,
                      arith.ops, want=(span_of_row[row], step))
    arcs = {
        "edge": ArcInputs(rows_e, n0_e, d1_e, c1_e, cp_e),
        "span": ArcInputs(steps[rows], n0_s, d1_s, c1_s, cp_s),
    }
    return Interpolated(values, row, x, step, subdivide, cos_psi, arcs)
