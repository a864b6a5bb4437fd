"""float64 references at the pipeline's pixel centres.

* :func:`ideal_equal_angle` -- equal-angle interpolation: slerp along the two
  edges to the row's centre line, then slerp along the row to the pixel
  centre, with the same edges and pixel centres as the pipeline.
* :func:`classic_phong` -- linear (barycentric) interpolation of the vertex
  normals at the pixel centre, normalised.
* :func:`angle_deg` -- the angle between two vector fields, stable near 0.
"""

from __future__ import annotations

import numpy as np

from .geometry import EDGE_ENDS, Frame

__all__ = ["slerp", "ideal_equal_angle", "classic_phong", "angle_deg"]


def slerp(a, b, w, index=None):
    """Spherical interpolation of unit vectors.

    a, b : (N, 3) float64 unit vectors; w : (N,) float64 parameters; or
    with ``index`` ((N,) intp), a, b : (R, 3) and each ``w[i]`` between
    ``a[index[i]]`` and ``b[index[i]]``: the angle of each pair is then
    found once, not once per parameter, with the same floats.
    Returns (N, 3). Below an angle of 1e-6 rad normalised linear
    interpolation is used: it differs from slerp by less than ``psi**3 / 24``.
    """
    c = np.clip(np.einsum("ij,ij->i", a, b), -1.0, 1.0)
    psi = np.arccos(c)
    s = np.sin(psi)
    small = psi < 1e-6
    ss = np.where(small, 1.0, s)
    if index is not None:
        a, b, psi, small, ss = a[index], b[index], psi[index], small[index], ss[index]
    wa = np.where(small, 1.0 - w, np.sin((1.0 - w) * psi) / ss)
    wb = np.where(small, w, np.sin(w * psi) / ss)
    out = wa[:, None] * a + wb[:, None] * b
    return np.where(small[:, None], out / np.linalg.norm(out, axis=1, keepdims=True), out)


def _edge_normals(frame: Frame, rows, edge):
    """Slerped normal where each row's centre line meets ``edge``, and the
    crossing's x (pixels): one value per row, not per pixel."""
    r = frame.raster
    tri = r.tri[rows]
    v = frame.verts[tri]
    top, bot = EDGE_ENDS[edge, 0], EDGE_ENDS[edge, 1]
    ti = np.arange(tri.size)
    a = v[ti, top].astype(np.float64)
    b = v[ti, bot].astype(np.float64)
    py = (r.y[rows] + 0.5) * frame.one
    dy = b[:, 1] - a[:, 1]
    w = np.where(dy > 0, (py - a[:, 1]) / np.where(dy > 0, dy, 1.0), 0.0)
    xc = (a[:, 0] + w * (b[:, 0] - a[:, 0])) / frame.one
    n = frame.normals[tri]
    return slerp(n[ti, top], n[ti, bot], w), xc


def _distinct(row):
    """``np.unique(row, return_inverse=True)``, without its sort where the
    rows come in order (a stream's pixels do, row by row)."""
    if row.size and np.all(row[1:] >= row[:-1]):
        new = np.empty(row.size, dtype=bool)
        new[0] = True
        np.not_equal(row[1:], row[:-1], out=new[1:])
        return row[new], np.cumsum(new) - 1
    return np.unique(row, return_inverse=True)


def ideal_equal_angle(frame: Frame, row, x):
    """Ideal equal-angle normals at pixels ``(row, x)`` (stream order)."""
    rows, inverse = _distinct(row)
    nl, xl = _edge_normals(frame, rows, frame.left[rows])
    nr, xr = _edge_normals(frame, rows, frame.right[rows])
    span = xr - xl
    xl, span = xl[inverse], span[inverse]
    u = np.where(span > 0, (x + 0.5 - xl) / np.where(span > 0, span, 1.0), 0.0)
    return slerp(nl, nr, u, inverse)


def classic_phong(frame: Frame, row, x):
    """Normalised barycentric interpolation at pixels ``(row, x)``."""
    r = frame.raster
    # what a row's pixels share is formed once per row, with the same floats
    rows, inverse = _distinct(row)
    v = frame.verts[r.tri[rows]].astype(np.float64) / frame.one
    px = x + 0.5
    py = r.y[rows] + 0.5

    def e(i, j):
        a, b = v[:, i], v[:, j]
        return ((b[:, 0] - a[:, 0]) * (py - a[:, 1]))[inverse] \
            - (b[:, 1] - a[:, 1])[inverse] * (px - a[:, 0][inverse])

    l0, l1, l2 = e(1, 2), e(2, 0), e(0, 1)
    area = l0 + l1 + l2
    n = frame.normals[r.tri[rows]]
    out = (l0[:, None] * n[inverse, 0] + l1[:, None] * n[inverse, 1]
           + l2[:, None] * n[inverse, 2]) / area[:, None]
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def angle_deg(a, b):
    """Angle in degrees between rows of ``a`` and ``b`` (any lengths):
    ``atan2(|a x b|, a . b)``, accurate at every angle."""
    ax, ay, az = a[:, 0], a[:, 1], a[:, 2]
    bx, by, bz = b[:, 0], b[:, 1], b[:, 2]
    cx = ay * bz - az * by
    cy = az * bx - ax * bz
    cz = ax * by - ay * bx
    cr = np.sqrt(cx * cx + cy * cy + cz * cz)
    dt = ax * bx + ay * by + az * bz
    return np.degrees(np.arctan2(cr, dt))
