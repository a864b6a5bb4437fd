"""The depth test: which of the pipeline's pixels are visible.

The pipeline computes every covered pixel of every triangle it is given (its
cycles count them all); where triangles overlap, the nearest one's pixel is
the one an image shows. Depth is interpolated at the pixel centre from the
triangle's vertex depths, a quantity linear on screen (view depth for
orthographic and screen cameras, ``-1 / depth`` for perspective ones, see
:func:`arcshade.model.scene_file.screen_triangles`).
"""

from __future__ import annotations

import numpy as np

from .geometry import Frame

__all__ = ["COUNT_BELOW", "pixel_depth", "visible"]

#: frames up to so many positions a pixel count their positions' pixels
COUNT_BELOW = 16


def pixel_depth(frame: Frame, depth, row, x) -> np.ndarray:
    """Depth at pixel centres.

    frame : the prepared stream; depth : (T, 3) float64 vertex depths in the
        stream's input vertex order; row, x : (P,) int64 each pixel's row and
        column (as :class:`~arcshade.model.pipeline.Interpolated` gives them)
    Returns : (P,) float64
    """
    r = frame.raster
    tri = r.tri[row]
    v = frame.verts[tri].astype(np.float64) / frame.one  # sorted vertices, pixels
    z = np.take_along_axis(np.asarray(depth, dtype=np.float64), frame.order, axis=1)[tri]
    px, py = x + 0.5, r.y[row] + 0.5

    def edge(a, b):
        return (v[:, b, 0] - v[:, a, 0]) * (py - v[:, a, 1]) - (v[:, b, 1] - v[:, a, 1]) * (
            px - v[:, a, 0])

    w = np.stack([edge(1, 2), edge(2, 0), edge(0, 1)], axis=1)
    total = w.sum(axis=1)
    w = w / np.where(total != 0, total, 1.0)[:, None]
    return np.einsum("pi,pi->p", w, z)


def visible(frame: Frame, depth, row, x) -> np.ndarray:
    """``(P,)`` bool: the pixel is the nearest at its position (ties: the
    earlier triangle in the stream). ``depth=None`` keeps the last triangle's
    pixel, as a stream without depth is drawn in order."""
    r = frame.raster
    pid = r.y[row].astype(np.int64) * r.width + x
    out = np.ones(pid.size, dtype=bool)
    # only positions that more than one pixel takes need the depth test
    # (none, in a closed mesh with its back faces culled): counted per
    # position where the frame is not much larger than its pixels, else
    # found by sorting
    if r.width * r.height <= COUNT_BELOW * max(pid.size, 1):
        contested = np.flatnonzero(np.bincount(pid, minlength=r.width * r.height)[pid] > 1)
    else:
        ordered = np.sort(pid)
        shared = ordered[1:][ordered[1:] == ordered[:-1]]
        contested = np.flatnonzero(np.isin(pid, shared))
    if contested.size == 0:
        return out
    cid = pid[contested]
    if depth is None:
        key = -contested.astype(np.float64)
    else:
        key = pixel_depth(frame, depth, row[contested], x[contested])
    order = np.lexsort((contested, key, cid))
    first = np.ones(order.size, dtype=bool)
    first[1:] = cid[order][1:] != cid[order][:-1]
    out[contested] = False
    out[contested[order[first]]] = True
    return out
