"""Screen-space triangle streams and the ``--triangles FILE.json`` stimulus
format (scene files, which the front end turns into such streams, are in
:mod:`arcshade.model.scene_file`).

The JSON stimulus (documented in ``docs/formats.md``)::

    {"width": W, "height": H,
     "triangles": [{"v": [[x, y], [x, y], [x, y]],
                    "n": [[nx, ny, nz], [..], [..]]}, ...]}

Coordinates are pixels (``y`` down, pixel ``(x, y)`` centred at
``(x + 0.5, y + 0.5)``), rounded to the pipeline's subpixel grid. Normals are
renormalised in the front end; zero, NaN or infinite values are refused.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .config import COORD_INT_BITS
from .errors import InputError, read_input, shown, shown_key

__all__ = ["InputError", "ScreenTriangles", "check_normals", "load_triangles"]

MAX_SCREEN = 1 << COORD_INT_BITS

#: the widest angle between a triangle's vertex normals that the front end
#: takes: nearer opposite than this no great circle is well defined between
#: them (their midpoint ``(a + b) / |a + b|`` loses its direction). Wider
#: than the pipeline's own range (``subdivide.PIPELINE_SPREAD_DEG``), which
#: the front end reaches by splitting the triangle
MAX_NORMAL_SPREAD_DEG = 179.0


@dataclass(frozen=True)
class ScreenTriangles:
    """A triangle stream in screen space.

    verts : (T, 3, 2) float64 pixel coordinates
    normals : (T, 3, 3) float64 unit vertex normals
    lights : (L, 3) float64 unit directions towards the lights (world space,
        as the normals), with ``intensities`` (L,) float64
    material : a :class:`~arcshade.model.scene_file.Material`, or ``None`` for
        the preview's ambient 0.1 and diffuse 0.9
    depth : (T, 3) float64 vertex depths (larger is farther), or ``None``
        when the stream has no depth (then later triangles cover earlier ones)
    """

    width: int
    height: int
    verts: np.ndarray
    normals: np.ndarray
    name: str = "triangles"
    lights: np.ndarray = field(default_factory=lambda: np.array([[0.0, 0.0, 1.0]]))
    intensities: np.ndarray = field(default_factory=lambda: np.ones(1))
    material: object = None
    depth: np.ndarray | None = None

    def quantised_verts(self, subpixel_bits: int) -> np.ndarray:
        """(T, 3, 2) int64 vertex coordinates on the subpixel grid (half up)."""
        return np.floor(self.verts * (1 << subpixel_bits) + 0.5).astype(np.int64)

    def covering(self, subpixel_bits: int, raster=None) -> tuple[ScreenTriangles, int]:
        """The stream without its triangles that cover no pixel centre on
        screen (in order), and how many went. Such a triangle would only
        take a setup slot (and step spans off screen): the pipeline's output
        is the same without it. ``raster``: the stream's own, if already
        rasterised (:class:`~arcshade.model.raster.Raster`)."""
        from .raster import rasterise

        r = raster if raster is not None else rasterise(
            self.quantised_verts(subpixel_bits), self.width, self.height, subpixel_bits)
        pixels = np.bincount(r.tri, weights=r.x1 - r.x0, minlength=len(self.verts))
        keep = pixels > 0
        if keep.all():
            return self, 0
        return dataclasses.replace(
            self, verts=self.verts[keep], normals=self.normals[keep],
            depth=None if self.depth is None else self.depth[keep]), int((~keep).sum())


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

    ``where_of(t, js)`` names the place of the normals ``js`` (a tuple of
    corners, 0 to 2) of triangle ``t``.
    """
    normals = np.asarray(normals, dtype=np.float64)
    bad = ~np.isfinite(normals).all(axis=-1)
    if bad.any():
        t, j = np.argwhere(bad)[0]
        _fail(path, where_of(t, (j,)), "normal is not finite")
    # the length without overflow (components up to 1e308) or underflow
    big = np.abs(normals).max(axis=-1)
    unit = normals / np.where(big > 0, big, 1.0)[..., None]
    length = big * np.linalg.norm(unit, axis=-1)
    if (length < 1e-9).any():
        t, j = np.argwhere(length < 1e-9)[0]
        _fail(path, where_of(t, (j,)), "normal has zero length")
    normals = unit / np.linalg.norm(unit, axis=-1)[..., None]
    for t, (a, b) in _wide_pairs(normals):
        deg = np.degrees(2 * np.arcsin(min(1.0, np.linalg.norm(normals[t, a] - normals[t, b]) / 2)))
        _fail(path, where_of(t, (a, b)),
              f"vertex normals {deg:.1f} deg apart, within "
              f"{180 - MAX_NORMAL_SPREAD_DEG:g} deg of opposite: no great circle joins them "
              "(give the corner its own normal, or split the face)")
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
    normals = check_normals(normals, path, lambda t, js: f"triangles[{t}]."
                            + " and ".join(f"n[{j}]" for j in js))
    return ScreenTriangles(dims[0], dims[1], verts, normals, path.stem)
