"""Built-in meshes: positions, vertex normals and triangles, in object space.

Every builder returns a :class:`Mesh` whose triangles wind counter-clockwise
seen from outside, with unit vertex normals from the surface's own analytic
normal (not averaged face normals), so that interpolation has a known
answer. Shapes (``docs/scenes.md``):

* ``sphere`` -- UV sphere; the default scene's.
* ``torus`` -- ring with a saddle-shaped inner half (negative curvature).
* ``vase`` -- a teapot-class body of revolution: a belly, a waist, a flared
  lip, so curvature changes sign along the profile.
* ``icosahedron`` -- 20 faces; vertex normals 63.4 degrees apart: a low-poly
  stress shape.
* ``lowpoly-sphere`` -- a UV sphere of 4 stacks and 6 slices: normals up to
  60 degrees apart across a triangle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Mesh", "BUILTIN", "builtin", "uv_sphere", "torus", "vase", "icosahedron"]


@dataclass(frozen=True)
class Mesh:
    """A triangle mesh.

    positions : (V, 3) float64; normals : (N, 3) float64 unit vectors;
    faces : (F, 3) int64 indices into ``positions``;
    face_normals : (F, 3) int64 indices into ``normals``;
    name : where it came from;
    face_lines, face_corners : for a mesh read from a file, (F,) int64 the
        line of each triangle's face record and (F, 3) int64 the positions
        (from 1) of its corners in that record (a polygon's fan shares its
        line); None for a built-in mesh
    """

    positions: np.ndarray
    normals: np.ndarray
    faces: np.ndarray
    face_normals: np.ndarray
    name: str
    face_lines: np.ndarray | None = None
    face_corners: np.ndarray | None = None

    def place(self, face: int, corners: tuple = ()) -> str:
        """Where triangle ``face`` (and its ``corners``, 0 to 2) is, as its
        file says it: ``line 9 vertices 1 and 3``, or for a built-in mesh
        ``face 12 vertex 2``."""
        if self.face_lines is None:
            at, numbers = f"face {face + 1}", [j + 1 for j in corners]
        else:
            at = f"line {int(self.face_lines[face])}"
            numbers = [int(self.face_corners[face, j]) for j in corners]
        if not numbers:
            return at
        plural = "vertices" if len(numbers) > 1 else "vertex"
        return f"{at} {plural} {' and '.join(map(str, numbers))}"

    @classmethod
    def smooth(cls, positions, normals, faces, name) -> Mesh:
        faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
        n = np.asarray(normals, dtype=np.float64)
        n = n / np.linalg.norm(n, axis=-1, keepdims=True)
        return cls(np.asarray(positions, dtype=np.float64), n, faces, faces.copy(), name)

    def triangles(self):
        """``(F, 3, 3)`` vertex positions and ``(F, 3, 3)`` vertex normals."""
        return self.positions[self.faces], self.normals[self.face_normals]


def _grid_faces(rows: int, cols: int, wrap_cols: bool):
    """Two counter-clockwise triangles per cell of a ``(rows+1) x cols`` grid."""
    width = cols if wrap_cols else cols + 1
    i = np.arange(rows)[:, None]
    j = np.arange(cols)[None, :]
    j1 = (j + 1) % width if wrap_cols else j + 1
    a, b = i * width + j, i * width + j1
    c, d = (i + 1) * width + j, (i + 1) * width + j1
    return np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3),
                           np.stack([b, d, c], -1).reshape(-1, 3)])


def _drop_degenerate(pos, faces):
    p = pos[faces]
    area = np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    return faces[area > 1e-12]


def uv_sphere(stacks: int = 24, slices: int = 48) -> Mesh:
    """Unit sphere, ``y`` up."""
    th = np.linspace(0.0, np.pi, stacks + 1)
    ph = np.linspace(0.0, 2 * np.pi, slices + 1)[:-1]
    tt, pp = np.meshgrid(th, ph, indexing="ij")
    pos = np.stack([np.sin(tt) * np.cos(pp), np.cos(tt), np.sin(tt) * np.sin(pp)], -1)
    pos = pos.reshape(-1, 3)
    faces = _drop_degenerate(pos, _grid_faces(stacks, slices, True))
    return Mesh.smooth(pos, pos, faces, f"sphere {stacks}x{slices}")


def _lathe(radius, height, dradius, dheight, slices, name) -> Mesh:
    """A surface of revolution about ``y`` of the profile ``(r(s), y(s))``
    sampled top to bottom, with its analytic normals ``(dy, -dr)`` rotated."""
    ph = np.linspace(0.0, 2 * np.pi, slices + 1)[:-1]
    r, y = radius[:, None], height[:, None]
    c, s = np.cos(ph)[None, :], np.sin(ph)[None, :]
    pos = np.stack([r * c, np.broadcast_to(y, (y.size, slices)), r * s], -1).reshape(-1, 3)
    # outward normal of the profile going downwards: (dy, -dr) rotated by phi
    nr, ny = -dheight, dradius
    length = np.hypot(nr, ny)
    nr, ny = (nr / length)[:, None], (ny / length)[:, None]
    nrm = np.stack([nr * c, np.broadcast_to(ny, (ny.size, slices)), nr * s], -1).reshape(-1, 3)
    faces = _drop_degenerate(pos, _grid_faces(radius.size - 1, slices, True))
    return Mesh.smooth(pos, nrm, faces, name)


def torus(major: float = 0.7, minor: float = 0.3, rings: int = 48, sides: int = 24) -> Mesh:
    """Torus about ``y``, outer radius ``major + minor``."""
    th = np.linspace(0.0, 2 * np.pi, sides + 1)  # around the tube, closed profile
    return _lathe(major + minor * np.cos(th), minor * np.sin(th),
                  -minor * np.sin(th), minor * np.cos(th), rings, f"torus {rings}x{sides}")


def vase(stacks: int = 40, slices: int = 48) -> Mesh:
    """A body of revolution of height 2 (``y`` in ``[-1, 1]``): a round belly,
    a narrow waist and a flared lip."""
    s = np.linspace(0.0, 1.0, stacks + 1)
    y = 1.0 - 2.0 * s  # top to bottom
    # r(y): belly near y = -0.3, waist near y = 0.5, lip at the top
    r = 0.25 + 0.45 * np.exp(-((y + 0.3) / 0.45) ** 2) + 0.15 * np.exp(-((y - 1.0) / 0.2) ** 2)
    dr_dy = (0.45 * np.exp(-((y + 0.3) / 0.45) ** 2) * (-2 * (y + 0.3) / 0.45**2)
             + 0.15 * np.exp(-((y - 1.0) / 0.2) ** 2) * (-2 * (y - 1.0) / 0.2**2))
    dy_ds = -2.0 * np.ones_like(s)
    return _lathe(r, y, dr_dy * dy_ds, dy_ds, slices, f"vase {stacks}x{slices}")


def icosahedron() -> Mesh:
    """Unit icosahedron with its vertex directions as normals."""
    g = (1 + np.sqrt(5)) / 2
    v = np.array([[-1, g, 0], [1, g, 0], [-1, -g, 0], [1, -g, 0],
                  [0, -1, g], [0, 1, g], [0, -1, -g], [0, 1, -g],
                  [g, 0, -1], [g, 0, 1], [-g, 0, -1], [-g, 0, 1]], dtype=np.float64)
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    f = [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4],
         [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8],
         [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]]
    return Mesh.smooth(v, v, f, "icosahedron")


#: name -> builder of the built-in meshes
BUILTIN = {
    "sphere": uv_sphere,
    "torus": torus,
    "vase": vase,
    "icosahedron": icosahedron,
    "lowpoly-sphere": lambda: uv_sphere(4, 6),
    # a dense mesh: at 256 x 256, one to four pixels a triangle, so that the
    # setup, not the pixels, sets the frame's time
    "dense-torus": lambda: torus(rings=192, sides=96),
}


def builtin(name: str) -> Mesh:
    return BUILTIN[name]()
