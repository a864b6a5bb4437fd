"""Per-triangle and per-row geometry shared by every model of the pipeline.

A :class:`Frame` is a triangle stream prepared once: vertices sorted top to
bottom, the three edges each triangle's rows walk, the raster rows with the
two edges active on each, and the exact integer quantities (edge functions at
pixel centres) from which the pipeline forms its offsets. The fixed-point
golden model, the float64 algorithm, the references and the cycle model all
read the same :class:`Frame`, so they agree on which pixels exist and on the
geometry behind each one.

Edges are numbered per triangle: ``0`` is the long edge from the top vertex
``V0`` to the bottom vertex ``V2``; ``1`` runs ``V0 -> V1`` and ``2`` runs
``V1 -> V2``. A row whose centre is above ``V1`` uses edges 0 and 1, the rest
use edges 0 and 2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .raster import Raster, centre, edge_function, first_row, rasterise

__all__ = ["Frame", "EDGE_ENDS"]

#: (top, bottom) sorted-vertex index of each edge
EDGE_ENDS = np.array([[0, 2], [0, 1], [1, 2]])


@dataclass(frozen=True)
class Frame:
    """A prepared triangle stream (``T`` triangles, ``R`` rows).

    Triangle arrays
    ---------------
    verts : (T, 3, 2) int64 sorted vertices (by ``y``, then ``x``), subpixel units
    normals : (T, 3, 3) float64 unit vertex normals in the same order
    order : (T, 3) int64 the input vertex index of each sorted vertex
    long_left : (T,) bool, the long edge bounds the rows on their left
    edge_dy, edge_dx : (T, 3) int64 edge extents (``dy >= 0``)
    edge_first : (T, 3) int64 first row of each edge
    edge_offset : (T, 3) int64 subpixels from the edge's top vertex down to
        its first row centre, in ``[0, 2**subpixel_bits)``
    edge_rows : (T, 3) int64 rows walked on each edge

    Row arrays
    ----------
    raster : the :class:`Raster` of the stream
    left, right : (R,) int64 edge number (0, 1, 2) on each side
    left_row, right_row : (R,) int64 row index along that edge
    g_left : (R,) int64 edge function of the left edge at the first covered
        pixel centre, ``dy * (px - ax) - dx * (py - ay)``: the pixel lies
        ``g_left / (dy * 2**subpixel_bits)`` pixels right of the edge
    g_right : (R,) int64 the same for the right edge at the last covered pixel
        (``<= 0``)
    steps : (R,) int64 pixels the span unit steps on the row: from the first
        covered pixel (possibly off screen to the left) to the last visible one;
        ``0`` for a row with no visible pixel
    """

    verts: np.ndarray
    normals: np.ndarray
    order: np.ndarray
    long_left: np.ndarray
    edge_dy: np.ndarray
    edge_dx: np.ndarray
    edge_first: np.ndarray
    edge_offset: np.ndarray
    edge_rows: np.ndarray
    raster: Raster
    left: np.ndarray
    right: np.ndarray
    left_row: np.ndarray
    right_row: np.ndarray
    g_left: np.ndarray
    g_right: np.ndarray
    steps: np.ndarray
    subpixel_bits: int

    @property
    def triangles(self) -> int:
        return self.verts.shape[0]

    @property
    def one(self) -> int:
        return 1 << self.subpixel_bits

    @classmethod
    def build(cls, verts, normals, width: int, height: int, subpixel_bits: int) -> Frame:
        """Prepare screen-space triangles.

        Parameters
        ----------
        verts : (T, 3, 2) int64 vertex coordinates, ``subpixel_bits`` fraction bits
        normals : (T, 3, 3) float64 unit vertex normals
        """
        verts = np.asarray(verts, dtype=np.int64).reshape(-1, 3, 2)
        normals = np.asarray(normals, dtype=np.float64).reshape(-1, 3, 3)
        t = verts.shape[0]
        # sort by y, then x: a stable key that the RTL's comparators reproduce
        key = verts[..., 1] * (1 << 24) + verts[..., 0]
        order = np.argsort(key, axis=1, kind="stable")
        ti = np.arange(t)[:, None]
        sv = verts[ti, order]
        sn = normals[ti, order]
        x, y = sv[..., 0], sv[..., 1]
        dx01, dy01 = x[:, 1] - x[:, 0], y[:, 1] - y[:, 0]
        cross = dx01 * (y[:, 2] - y[:, 0]) - dy01 * (x[:, 2] - x[:, 0])
        long_left = cross > 0

        top, bot = EDGE_ENDS[:, 0], EDGE_ENDS[:, 1]
        edge_dy = y[:, bot] - y[:, top]
        edge_dx = x[:, bot] - x[:, top]
        edge_first = first_row(y[:, top], subpixel_bits)
        edge_offset = centre(edge_first, subpixel_bits) - y[:, top]

        raster = rasterise(sv, width, height, subpixel_bits)
        nrows = raster.rows_per_tri
        above_mid = np.clip(edge_first[:, 2] - edge_first[:, 0], 0, nrows)
        edge_rows = np.stack([nrows, above_mid, nrows - above_mid], axis=1)

        tri, ry = raster.tri, raster.y
        py = centre(ry, subpixel_bits)
        short = np.where(py < y[tri, 1], 1, 2)
        ll = long_left[tri]
        left = np.where(ll, 0, short)
        right = np.where(ll, short, 0)
        left_row = ry - edge_first[tri, left]
        right_row = ry - edge_first[tri, right]

        def g_at(edge, px):
            a = sv[tri, top[edge]]
            b = sv[tri, bot[edge]]
            # the sorted edge runs downwards, so -E_ab is positive right of it
            return -edge_function(a, b, px, py)

        g_left = g_at(left, centre(raster.lo, subpixel_bits))
        g_right = g_at(right, centre(raster.hi - 1, subpixel_bits))
        steps = np.where(raster.x1 > raster.x0, raster.x1 - raster.lo, 0)
        return cls(
            sv, sn, order, long_left, edge_dy, edge_dx, edge_first, edge_offset, edge_rows,
            raster, left, right, left_row, right_row, g_left, g_right, steps, subpixel_bits,
        )


    def pixel_rows(self):
        """Visible pixels in stream order: ``(row, x, step)`` where ``step`` is
        the pixel's index along its row's span (``x - lo``)."""
        row, x = self.raster.pixels()
        return row, x, x - self.raster.lo[row]

    def centres(self):
        """Float pixel centres (pixels) of the visible pixels: ``(px, py)``."""
        row, x = self.raster.pixels()
        return x + 0.5, self.raster.y[row] + 0.5
