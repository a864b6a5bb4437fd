"""Adaptive subdivision in the front end.

A triangle whose ``cos psi`` (the least pairwise cosine of its vertex normals)
is below ``method.subdivide_below`` is split into four at its edge midpoints,
and so on for its parts, until every part meets the criterion or
``method.subdivide_depth`` levels are spent. A midpoint takes the edge's
ideal normal, ``slerp(a, b, 1/2) = (a + b) / |a + b|``, and the mean of the
ends' depths (depth is linear on screen). The parts follow their parent in
the stream, in place, so the pipeline sees them in order; they are ordinary
triangles to it, and its cycles count them.

The ideal reference of a split triangle is that of its parts: the error
budget measures the pipeline against slerp over the triangles it is given.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .scenes import ScreenTriangles

__all__ = ["cos_psi", "subdivide"]


def cos_psi(normals) -> np.ndarray:
    """``(T, 3, 3)`` unit normals -> ``(T,)`` least pairwise cosine."""
    n = np.asarray(normals, dtype=np.float64)
    pairs = ((0, 1), (1, 2), (0, 2))
    return np.min([np.einsum("ti,ti->t", n[:, a], n[:, b]) for a, b in pairs], axis=0,
                  initial=1.0)


def _split4(v, n, z):
    """Split ``K`` triangles into ``4K``: ``(K, 3, d)`` arrays -> ``(K, 4, 3, d)``."""
    def mid(a, b, normalise=False):
        m = (a + b) / 2.0
        if normalise:
            m = m / np.linalg.norm(m, axis=-1, keepdims=True)
        return m

    # corners 0, 1, 2 and midpoints 3 = (0, 1), 4 = (1, 2), 5 = (2, 0); the four
    # parts keep the parent's winding
    parts = np.array([[0, 3, 5], [3, 1, 4], [5, 4, 2], [3, 4, 5]])

    def six(a, normalise=False):
        return np.stack([a[:, 0], a[:, 1], a[:, 2], mid(a[:, 0], a[:, 1], normalise),
                         mid(a[:, 1], a[:, 2], normalise), mid(a[:, 2], a[:, 0], normalise)],
                        axis=1)

    return six(v)[:, parts], six(n, True)[:, parts], (None if z is None else six(z)[:, parts])


def subdivide(scene: ScreenTriangles, below: float, depth: int) -> tuple[ScreenTriangles, dict]:
    """Split ``scene``'s triangles whose ``cos psi < below`` (at most ``depth``
    levels). Returns the new stream and counts: ``flagged`` (input
    triangles split), ``added`` (triangles the stream gained), ``levels``
    (deepest level used) and ``still_below`` (parts left below the threshold
    at the depth limit)."""
    v, n = scene.verts, scene.normals
    z = None if scene.depth is None else scene.depth[..., None]
    # origin[i]: the input triangle each current triangle comes from, kept
    # sorted so that parts stay where their parent was
    origin = np.arange(len(v))
    flagged_inputs = np.zeros(len(v), dtype=bool)
    levels = 0
    for level in range(depth):
        split = cos_psi(n) < below
        if not split.any():
            break
        levels = level + 1
        flagged_inputs[origin[split]] = True
        sv, sn, sz = _split4(v[split], n[split], None if z is None else z[split])
        k = int(split.sum())
        # keep: the unsplit ones; add: the parts, each in its parent's place
        keep = ~split
        pos = np.concatenate([np.flatnonzero(keep), np.repeat(np.flatnonzero(split), 4)])
        sub = np.concatenate([np.zeros(int(keep.sum())), np.tile(np.arange(4), k) + 1])
        order = np.lexsort((sub, pos))
        v = np.concatenate([v[keep], sv.reshape(-1, 3, 2)])[order]
        n = np.concatenate([n[keep], sn.reshape(-1, 3, 3)])[order]
        if z is not None:
            z = np.concatenate([z[keep], sz.reshape(-1, 3, 1)])[order]
        origin = np.concatenate([origin[keep], np.repeat(origin[split], 4)])[order]
    counts = {
        "flagged": int(flagged_inputs.sum()),
        "added": int(len(v) - len(scene.verts)),
        "levels": levels,
        "still_below": int(np.count_nonzero(cos_psi(n) < below)),
    }
    out = dataclasses.replace(scene, verts=v, normals=n,
                              depth=None if z is None else z[..., 0])
    return out, counts
