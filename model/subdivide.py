"""Adaptive subdivision in the front end.

Two reasons split a triangle, tested on its ``cos psi`` (the least pairwise
cosine of its vertex normals):

* **the pipeline's range**: normals more than :data:`PIPELINE_SPREAD_DEG`
  apart (``cos psi < 0``), which the pipeline does not interpolate. These
  are always split, level after level, until every part is within range;
* **the seed's criterion**: ``cos psi < method.subdivide_below`` (0.77), for
  at most ``method.subdivide_depth`` levels.

A split edge takes a midpoint: on the subpixel grid, the nearest grid point
to the middle of its two (grid) ends, with the edge's ideal normal
``slerp(a, b, 1/2) = (a + b) / |a + b|`` and the mean of the ends' depths
(depth is linear on screen). The midpoint depends only on the edge's two
ends, so the triangle on the other side of the edge, if it is split there
too, meets it at the same point.

That is how the stream stays **watertight**: an edge is split in every
triangle that has it (the triangles that share it are found by their
vertices on the grid, whatever order the stream gives them in). A
triangle flagged for splitting is cut into four at its edges' midpoints; a
triangle that is not flagged but has one or two edges a neighbour split is
cut into two or three at those midpoints, so no vertex of one triangle lies
on an edge of another (no T-junction), and no pixel centre is lost or
covered twice along a new edge. Only an edge that no other triangle of the
stream shares (a silhouette) may move, by at most half a subpixel where its
midpoint does not fall on the grid.

The parts follow their parent in the stream, in place, so the pipeline sees
them in order; they are ordinary triangles to it, and its cycles count them.
The ideal reference of a split triangle is that of its parts: the error
budget measures the pipeline against slerp over the triangles it is given.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .scenes import ScreenTriangles

__all__ = ["PIPELINE_SPREAD_DEG", "MAX_RANGE_LEVELS", "cos_psi", "subdivide"]

#: the widest angle between a triangle's vertex normals that the pipeline
#: interpolates (formula (1) and the derived error bound, docs/error-bound.md,
#: hold up to here); the front end splits wider triangles until they are in range
PIPELINE_SPREAD_DEG = 90.0

#: levels of splitting for the pipeline's range at most: each level halves
#: every split edge's angle, so normals up to the front end's limit
#: (``MAX_NORMAL_SPREAD_DEG``) are in range after a few
MAX_RANGE_LEVELS = 16

#: the edges of a triangle, by its corners: edge ``e`` joins ``EDGES[e]``
EDGES = ((0, 1), (1, 2), (2, 0))


def cos_psi(normals) -> np.ndarray:
    """``(T, 3, 3)`` unit normals -> ``(T,)`` least pairwise cosine."""
    n = np.asarray(normals, dtype=np.float64)
    return np.min([np.einsum("ti,ti->t", n[:, a], n[:, b]) for a, b in EDGES], axis=0,
                  initial=1.0)


def _edge_ids(q):
    """``(T, 3, 2)`` int64 grid vertices -> ``(T, 3)`` an id per edge, the
    same for every triangle with the same two ends (in either order)."""
    a = q[:, [0, 1, 2]].reshape(-1, 2)
    b = q[:, [1, 2, 0]].reshape(-1, 2)
    first = (a[:, 0] < b[:, 0]) | ((a[:, 0] == b[:, 0]) & (a[:, 1] <= b[:, 1]))
    lo, hi = np.where(first[:, None], a, b), np.where(first[:, None], b, a)
    _, ids = np.unique(np.concatenate([lo, hi], axis=1), axis=0, return_inverse=True)
    return ids.reshape(-1, 3)


def _midpoints(q, n, z):
    """Each edge's midpoint: ``(T, 3, 2)`` grid coordinates (the middle of
    the ends rounded half up, as the front end rounds), ``(T, 3, 3)`` unit
    normals and ``(T, 3, 1)`` depths (or ``None``)."""
    ends = np.array(EDGES)
    qm = (q[:, ends[:, 0]] + q[:, ends[:, 1]] + 1) >> 1  # floor((a + b) / 2 + 1/2)
    nm = n[:, ends[:, 0]] + n[:, ends[:, 1]]
    nm = nm / np.linalg.norm(nm, axis=-1, keepdims=True)
    zm = None if z is None else (z[:, ends[:, 0]] + z[:, ends[:, 1]]) / 2.0
    return qm, nm, zm


#: the parts of a triangle ``0, 1, 2`` with midpoints ``3`` (edge 0-1),
#: ``4`` (1-2) and ``5`` (2-0), by which edges are split (a bit per edge);
#: every part keeps its parent's winding
_PARTS = {
    0b001: ((0, 3, 2), (3, 1, 2)),
    0b010: ((0, 1, 4), (0, 4, 2)),
    0b100: ((0, 1, 5), (5, 1, 2)),
    0b011: ((0, 3, 4), (3, 1, 4), (0, 4, 2)),
    0b110: ((0, 1, 5), (1, 4, 5), (5, 4, 2)),
    0b101: ((0, 3, 5), (3, 1, 2), (5, 3, 2)),
    0b111: ((0, 3, 5), (3, 1, 4), (5, 4, 2), (3, 4, 5)),
}


def _split(q, n, z, flagged):
    """One level: every edge of a ``flagged`` triangle is split, in every
    triangle that has it. Returns the new ``q, n, z`` and, per new triangle,
    the index of its parent (sorted: parts stay in their parent's place)."""
    ids = _edge_ids(q)
    cut = np.zeros(ids.max(initial=-1) + 1, dtype=bool)
    cut[ids[flagged].ravel()] = True
    mask = (cut[ids] * np.array([1, 2, 4])).sum(axis=1)
    qm, nm, zm = _midpoints(q, n, z)
    six_q = np.concatenate([q, qm], axis=1)
    six_n = np.concatenate([n, nm], axis=1)
    six_z = None if z is None else np.concatenate([z, zm], axis=1)
    pieces, parents, ranks = [], [], []
    keep = np.flatnonzero(mask == 0)
    pieces.append((q[keep], n[keep], None if z is None else z[keep]))
    parents.append(keep)
    ranks.append(np.zeros(keep.size, dtype=np.int64))
    for bits, parts in _PARTS.items():
        t = np.flatnonzero(mask == bits)
        if t.size == 0:
            continue
        idx = np.array(parts)  # (K, 3) corners of the six
        pieces.append((six_q[t][:, idx].reshape(-1, 3, 2), six_n[t][:, idx].reshape(-1, 3, 3),
                       None if z is None else six_z[t][:, idx].reshape(-1, 3, 1)))
        parents.append(np.repeat(t, len(parts)))
        ranks.append(np.tile(np.arange(len(parts)), t.size))
    parent = np.concatenate(parents)
    order = np.lexsort((np.concatenate(ranks), parent))
    q = np.concatenate([p[0] for p in pieces])[order]
    n = np.concatenate([p[1] for p in pieces])[order]
    z = None if z is None else np.concatenate([p[2] for p in pieces])[order]
    return q, n, z, parent[order]


def subdivide(scene: ScreenTriangles, below: float, depth: int,
              subpixel_bits: int = 4) -> tuple[ScreenTriangles, dict]:
    """Split ``scene``'s triangles out of the pipeline's range, and those
    whose ``cos psi < below`` for at most ``depth`` levels, keeping the
    stream watertight (the module docstring).

    The vertices come back on the ``subpixel_bits`` grid (where the front
    end rounds them anyway: ``quantised_verts`` gives the same words).
    Returns the new stream and counts: ``flagged`` (input triangles split
    for either reason), ``added`` (triangles the stream gained, the
    neighbours' two- and three-way cuts included), ``levels`` (deepest
    level used), ``still_below`` (parts left below ``below`` at the depth
    limit) and ``out_of_range`` (input triangles split because their
    normals were more than :data:`PIPELINE_SPREAD_DEG` apart).
    """
    one = 1 << subpixel_bits
    q = scene.quantised_verts(subpixel_bits)
    n = np.asarray(scene.normals, dtype=np.float64)
    z = None if scene.depth is None else scene.depth[..., None]
    origin = np.arange(len(q))
    flagged_inputs = np.zeros(len(q), dtype=bool)
    out_of_range = np.zeros(len(q), dtype=bool)
    range_cos = np.cos(np.radians(PIPELINE_SPREAD_DEG))
    levels = 0
    for level in range(max(depth, 0) + MAX_RANGE_LEVELS):
        c = cos_psi(n)
        wide = c < range_cos - 1e-12  # at 90 degrees exactly: in range
        flag = wide | (c < below) if level < depth else wide
        if not flag.any():
            break
        levels = level + 1
        flagged_inputs[origin[flag]] = True
        out_of_range[origin[wide]] = True
        q, n, z, parent = _split(q, n, z, flag)
        origin = origin[parent]
    else:
        raise ValueError(f"normals still more than {PIPELINE_SPREAD_DEG:g} deg apart after "
                         f"{MAX_RANGE_LEVELS} levels of splitting")
    counts = {
        "flagged": int(flagged_inputs.sum()),
        "added": int(len(q) - len(scene.verts)),
        "levels": levels,
        "still_below": int(np.count_nonzero(cos_psi(n) < below)),
        "out_of_range": int(out_of_range.sum()),
    }
    out = dataclasses.replace(scene, verts=q / float(one), normals=n,
                              depth=None if z is None else z[..., 0])
    return out, counts
