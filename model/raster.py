"""The raster: which pixels a triangle covers, and in which order.

Defined once here and used by the golden model, the float references, the
cycle model and the RTL testbenches.

Conventions
-----------
* Vertex coordinates are signed fixed-point integers with ``subpixel_bits``
  (at least 1) fraction bits (``FixedFormat(True, 12, subpixel_bits)``), so
  that pixel centres lie on the grid; ``y`` grows downwards. Pixel
  ``(x, y)`` is sampled at its centre ``(x + 1/2, y + 1/2)``.
* A pixel is covered when its centre is strictly inside the triangle, or on an
  edge that is a *top* edge (horizontal, with the inside below it) or a *left*
  edge (the inside to its right). Two triangles sharing an edge therefore
  never both cover a pixel of it and leave no gap; a triangle of zero area
  covers nothing. Either winding is accepted.
* Each triangle is walked one row at a time from its first row (the first
  pixel centre at or below its top vertex, which may lie above the screen) to
  its last row or the screen's bottom. Each row's covered pixels form one
  interval ``[lo, hi)``; ``[x0, x1)`` is that interval clipped to the screen.
  The stream order is: triangles in input order, rows top to bottom, pixels
  left to right.

Everything is exact integer arithmetic (the edge function at a pixel centre),
as the RTL's edge walkers compute it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Raster", "rasterise", "edge_function", "centre", "first_row", "last_row"]


def edge_function(a, b, px, py):
    """``E_ab(p) = (bx-ax)(py-ay) - (by-ay)(px-ax)``, int64, broadcasting.

    ``a`` and ``b`` are ``(..., 2)`` arrays; ``px`` and ``py`` broadcast
    against ``a[..., 0]``.
    """
    return (b[..., 0] - a[..., 0]) * (py - a[..., 1]) - (b[..., 1] - a[..., 1]) * (px - a[..., 0])


def centre(index, subpixel_bits: int):
    """The coordinate of pixel (or row) ``index``'s centre, ``index + 1/2``
    with ``subpixel_bits`` fraction bits.

    ``index`` is an integer array (any shape) or an Amaranth value: the one
    expression serves the golden model and the RTL alike.
    """
    return index * (1 << subpixel_bits) + ((1 << subpixel_bits) >> 1)


def first_row(ycoord, subpixel_bits: int):
    """Index of the first row whose centre is at or below ``ycoord``."""
    one, half = 1 << subpixel_bits, (1 << subpixel_bits) >> 1
    return -((half - ycoord) // one)  # ceil((y - half) / one)


def last_row(ycoord, subpixel_bits: int):
    """Index of the last row whose centre is at or above ``ycoord``."""
    one, half = 1 << subpixel_bits, (1 << subpixel_bits) >> 1
    return (ycoord - half) // one


@dataclass(frozen=True)
class Raster:
    """Rows of a triangle stream (all arrays have shape ``(R,)``, int64).

    tri : triangle index of each row
    y : row index (negative for rows above the screen)
    lo, hi : the covered interval ``[lo, hi)``, unclipped (``hi <= lo``: empty)
    x0, x1 : ``[lo, hi)`` clipped to the screen and to ``y`` on screen
    rows_per_tri : ``(T,)`` rows walked per triangle
    width, height : the screen
    """

    tri: np.ndarray
    y: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    x0: np.ndarray
    x1: np.ndarray
    rows_per_tri: np.ndarray
    width: int
    height: int

    @property
    def visible(self) -> np.ndarray:
        """Visible pixel count per row."""
        return np.maximum(self.x1 - self.x0, 0)

    @property
    def pixel_count(self) -> int:
        return int(self.visible.sum())

    def pixels(self):
        """Visible pixels in stream order: ``(row, x)`` int64 arrays."""
        n = self.visible
        row = np.repeat(np.arange(n.size), n)
        start = np.cumsum(n) - n
        x = self.x0[row] + (np.arange(row.size) - start[row])
        return row, x

    def coverage(self) -> np.ndarray:
        """``(height, width)`` count of how many triangles cover each pixel."""
        row, x = self.pixels()
        cov = np.zeros((self.height, self.width), dtype=np.int64)
        np.add.at(cov, (self.y[row], x), 1)
        return cov


def rasterise(verts, width: int, height: int, subpixel_bits: int = 4) -> Raster:
    """Rows and spans of screen-space triangles.

    Parameters
    ----------
    verts : int64 array ``(T, 3, 2)``, vertex coordinates with
        ``subpixel_bits`` fraction bits
    width, height : screen size in pixels

    Returns
    -------
    Raster
    """
    if subpixel_bits < 1:
        raise ValueError(
            f"subpixel_bits = {subpixel_bits}: pixel centres need at least one fraction bit"
        )
    v = np.asarray(verts, dtype=np.int64).reshape(-1, 3, 2)
    t = v.shape[0]
    one, half = 1 << subpixel_bits, (1 << subpixel_bits) >> 1
    area2 = edge_function(v[:, 0], v[:, 1], v[:, 2, 0], v[:, 2, 1])
    # orient every triangle so that its inside has E > 0 on all three edges
    flip = area2 < 0
    v = v.copy()
    v[flip, 1], v[flip, 2] = v[flip, 2].copy(), v[flip, 1].copy()
    live = area2 != 0

    ys = v[..., 1]
    y_first = first_row(ys.min(axis=1), subpixel_bits)
    y_last = np.minimum(last_row(ys.max(axis=1), subpixel_bits), height - 1)
    nrows = np.where(live, np.maximum(y_last - y_first + 1, 0), 0)

    tri = np.repeat(np.arange(t), nrows)
    start = np.cumsum(nrows) - nrows
    y = y_first[tri] + (np.arange(tri.size) - start[tri])
    py = centre(y, subpixel_bits)

    lo = np.full(tri.size, np.iinfo(np.int64).min // 4)
    hi = np.full(tri.size, np.iinfo(np.int64).max // 4)
    for e in range(3):
        a = v[tri, e]
        b = v[tri, (e + 1) % 3]
        dx = b[:, 0] - a[:, 0]
        dy = b[:, 1] - a[:, 1]
        top_left = ((dy == 0) & (dx > 0)) | (dy < 0)
        thresh = np.where(top_left, 0, 1)  # inside: E >= thresh
        # E at pixel centre px = one*x + half is alpha*x + beta
        alpha = -one * dy
        beta = dx * (py - a[:, 1]) - dy * (half - a[:, 0])
        need = thresh - beta  # alpha * x >= need
        pos = alpha > 0
        neg = alpha < 0
        safe = np.where(alpha == 0, 1, alpha)
        lower = -((-need) // safe)  # ceil(need / alpha) for alpha > 0
        upper = need // safe  # x <= floor(need / alpha) for alpha < 0 (division flips)
        lo = np.where(pos, np.maximum(lo, lower), lo)
        hi = np.where(neg, np.minimum(hi, upper + 1), hi)
        flat_out = (alpha == 0) & (beta < thresh)
        hi = np.where(flat_out, lo, hi)
    x0 = np.clip(lo, 0, width)
    x1 = np.clip(hi, 0, width)
    on = y >= 0
    x1 = np.where(on & (x1 > x0), x1, x0)
    return Raster(tri, y, lo, hi, x0, x1, nrows, width, height)
