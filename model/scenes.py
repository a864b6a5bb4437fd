"""Screen-space triangle streams: the built-in default scene and the
``--triangles FILE.json`` stimulus format.

The JSON stimulus (documented in ``docs/formats.md``)::

    {"width": W, "height": H,
     "triangles": [{"v": [[x, y], [x, y], [x, y]],
                    "n": [[nx, ny, nz], [..], [..]]}, ...]}

Coordinates are pixels (``y`` down, pixel ``(x, y)`` centred at
``(x + 0.5, y + 0.5)``), rounded to the pipeline's subpixel grid. Normals are
renormalised in the front end; zero, NaN or infinite values are refused.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .config import COORD_INT_BITS
from .errors import InputError, read_input, shown, shown_key

__all__ = ["InputError", "ScreenTriangles", "uv_sphere", "default_scene", "load_triangles"]

MAX_SCREEN = 1 << COORD_INT_BITS

#: the widest angle between a triangle's vertex normals that the pipeline
#: interpolates: formula (1) and slerp degrade towards antiparallel normals,
#: and the derived error bound (``docs/error-bound.md``) holds up to here
MAX_NORMAL_SPREAD_DEG = 90.0


@dataclass(frozen=True)
class ScreenTriangles:
    """A triangle stream in screen space.

    verts : (T, 3, 2) float64 pixel coordinates
    normals : (T, 3, 3) float64 unit vertex normals
    light : (3,) float64 unit direction towards the light (for previews)
    """

    width: int
    height: int
    verts: np.ndarray
    normals: np.ndarray
    name: str = "triangles"
    light: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))

    def quantised_verts(self, subpixel_bits: int) -> np.ndarray:
        """(T, 3, 2) int64 vertex coordinates on the subpixel grid (half up)."""
        return np.floor(self.verts * (1 << subpixel_bits) + 0.5).astype(np.int64)


def uv_sphere(stacks: int, slices: int):
    """Unit sphere: ``(V, 3)`` positions (also its normals) and ``(F, 3)``
    faces wound counter-clockwise seen from outside."""
    th = np.linspace(0.0, np.pi, stacks + 1)
    ph = np.linspace(0.0, 2 * np.pi, slices + 1)[:-1]
    tt, pp = np.meshgrid(th, ph, indexing="ij")
    pos = np.stack([np.sin(tt) * np.cos(pp), np.cos(tt), np.sin(tt) * np.sin(pp)], -1)
    pos = pos.reshape(-1, 3)
    i = np.arange(stacks)[:, None]
    j = np.arange(slices)[None, :]
    a = i * slices + j
    b = i * slices + (j + 1) % slices
    c = (i + 1) * slices + j
    d = (i + 1) * slices + (j + 1) % slices
    faces = np.concatenate(
        [np.stack([a, b, c], -1).reshape(-1, 3), np.stack([b, d, c], -1).reshape(-1, 3)]
    )
    # drop the zero-area triangles at the poles
    p = pos[faces]
    area = np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    return pos, faces[area > 1e-12]


def project_orthographic(pos, faces, width, height, radius_px, light, name):
    """Orthographic view down ``-z``: visible (front-facing) triangles only."""
    cx, cy = width / 2.0, height / 2.0
    sx = cx + radius_px * pos[:, 0]
    sy = cy - radius_px * pos[:, 1]
    verts = np.stack([sx, sy], -1)[faces]
    normals = pos[faces]
    # front faces: the face normal points towards the viewer (+z)
    p = pos[faces]
    fz = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])[:, 2]
    front = fz > 0
    return ScreenTriangles(width, height, verts[front], normals[front], name, light)


def default_scene(size: int = 256) -> ScreenTriangles:
    """The built-in scene: a tessellated unit sphere (24 stacks, 48 slices),
    ``size x size`` pixels, lit from the upper left."""
    pos, faces = uv_sphere(24, 48)
    light = np.array([-0.4, 0.5, 0.77])
    light = light / np.linalg.norm(light)
    return project_orthographic(pos, faces, size, size, 0.45 * size, light, f"sphere{size}")


# ---------------------------------------------------------------------------
# the JSON stimulus
def _fail(path, where, problem):
    raise InputError(f"{path}: {where}: {problem}")


def _number_list(path, where, value, n):
    if not isinstance(value, list) or len(value) != n:
        _fail(path, where, f"expected a list of {n} numbers")
    out = []
    for i, x in enumerate(value):
        if isinstance(x, bool) or not isinstance(x, (int, float)):
            _fail(path, f"{where}[{i}]", f"expected a number, got {shown(x)}")
        if not math.isfinite(x):
            _fail(path, f"{where}[{i}]", f"{x} is not finite")
        out.append(float(x))
    return out


def check_normals(normals, path, where_of):
    """Renormalise ``(T, 3, 3)`` normals; refuse NaN, infinite or zero ones and
    triangles whose normals are more than :data:`MAX_NORMAL_SPREAD_DEG` apart.

    ``where_of(t, j)`` names the place of normal ``j`` of triangle ``t``.
    """
    normals = np.asarray(normals, dtype=np.float64)
    bad = ~np.isfinite(normals).all(axis=-1)
    if bad.any():
        t, j = np.argwhere(bad)[0]
        _fail(path, where_of(t, j), "normal is not finite")
    # the length without overflow (components up to 1e308) or underflow
    big = np.abs(normals).max(axis=-1)
    unit = normals / np.where(big > 0, big, 1.0)[..., None]
    length = big * np.linalg.norm(unit, axis=-1)
    if (length < 1e-9).any():
        t, j = np.argwhere(length < 1e-9)[0]
        _fail(path, where_of(t, j), "normal has zero length")
    normals = unit / np.linalg.norm(unit, axis=-1)[..., None]
    for t, (a, b) in _wide_pairs(normals):
        deg = np.degrees(2 * np.arcsin(min(1.0, np.linalg.norm(normals[t, a] - normals[t, b]) / 2)))
        _fail(path, f"{where_of(t, a)} and n[{b}]",
              f"vertex normals {deg:.1f} deg apart; the pipeline interpolates up to "
              f"{MAX_NORMAL_SPREAD_DEG:.0f} deg (split the triangle)")
    return normals


def _wide_pairs(normals):
    """The first ``(triangle, (a, b))`` whose normals are too far apart, if any."""
    limit = 2 * np.sin(np.radians(MAX_NORMAL_SPREAD_DEG) / 2)  # as a chord
    for a, b in ((0, 1), (1, 2), (0, 2)):
        wide = np.linalg.norm(normals[:, a] - normals[:, b], axis=-1) > limit
        if wide.any():
            return [(int(np.argmax(wide)), (a, b))]
    return []


def load_triangles(path: str | Path) -> ScreenTriangles:
    """Read a ``--triangles`` JSON file, validating every field."""
    path = Path(path)
    text = read_input(path)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        raise InputError(
            f"{path}: line {e.lineno} column {e.colno}: not valid JSON ({e.msg})"
        ) from None
    if not isinstance(data, dict):
        _fail(path, "top level", "expected an object with width, height and triangles")
    for key in data:
        if key not in ("width", "height", "triangles"):
            _fail(path, shown_key(key), "unknown key (expected width, height, triangles)")
    dims = []
    for key in ("width", "height"):
        if key not in data:
            _fail(path, key, "missing")
        v = data[key]
        if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= MAX_SCREEN:
            _fail(path, key, f"expected an integer in [1, {MAX_SCREEN}], got {shown(v)}")
        dims.append(v)
    tris = data.get("triangles")
    if tris is None:
        _fail(path, "triangles", "missing")
    if not isinstance(tris, list):
        _fail(path, "triangles", "expected a list")
    verts, normals = [], []
    for t, tri in enumerate(tris):
        where = f"triangles[{t}]"
        if not isinstance(tri, dict):
            _fail(path, where, "expected an object with keys v and n")
        for key in tri:
            if key not in ("v", "n"):
                _fail(path, f"{where}.{shown_key(key)}", "unknown key (expected v, n)")
        for key in ("v", "n"):
            if key not in tri:
                _fail(path, f"{where}.{key}", "missing")
            if not isinstance(tri[key], list) or len(tri[key]) != 3:
                _fail(path, f"{where}.{key}", "expected a list of 3 entries")
        vv = [_number_list(path, f"{where}.v[{j}]", tri["v"][j], 2) for j in range(3)]
        for j, (x, y) in enumerate(vv):
            if not (-MAX_SCREEN < x < MAX_SCREEN and -MAX_SCREEN < y < MAX_SCREEN):
                _fail(path, f"{where}.v[{j}]", f"coordinate outside (-{MAX_SCREEN}, {MAX_SCREEN})")
        verts.append(vv)
        normals.append([_number_list(path, f"{where}.n[{j}]", tri["n"][j], 3) for j in range(3)])
    verts = np.asarray(verts, dtype=np.float64).reshape(-1, 3, 2)
    normals = np.asarray(normals, dtype=np.float64).reshape(-1, 3, 3)
    normals = check_normals(normals, path, lambda t, j: f"triangles[{t}].n[{j}]")
    return ScreenTriangles(dims[0], dims[1], verts, normals, path.stem)
