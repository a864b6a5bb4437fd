"""Wavefront OBJ meshes: ``v``, ``vn``, ``f`` and ``s`` records.

Faces may give normal indices (``f 1//1 2//2 3//3``, ``f 1/1/1 ...``): the
file's normals, as given. Or not (``f 1 2 3``, ``f 1/1 2/2 3/3``): then each
vertex takes the normal of the same index when the file has one ``vn`` per
``v``, and otherwise the normals are made as modellers make them:

* each corner of a face takes the average of the normals of the faces
  around its vertex, each weighted by the face's angle at the vertex
  (angle-weighted normals do not depend on how a polygon is cut into
  triangles);
* only faces *smoothed together* count: two faces that share an edge are
  smoothed across it when they are in the same smoothing group (``s 1``,
  ``s 2`` ...; faces before any ``s`` record form one group) and their
  normals are within ``crease_deg`` (a wider edge is a crease: a CAD part's
  90-degree edges stay hard); a corner averages the faces its vertex reaches
  around it across such edges;
* a face in ``s off`` (or ``s 0``) is flat: its corners take its own normal.

A face of no area has no normal of its own: its corners take their
vertex's normal from the faces around it that have one, or ``+z`` where
there is none (it covers no pixel, so nothing shows it). Polygons are split
into a fan of triangles; negative indices count back from the latest
record. Other records (``vt``, ``o``, ``g``, ``usemtl``, ``mtllib``) are
ignored. Every problem is reported as
``FILE: line N: problem``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .errors import InputError, read_input, shown
from .meshes import Mesh

__all__ = ["CREASE_DEG", "load_obj", "smooth_normals"]

#: the records that carry no geometry the pipeline uses
_IGNORED = {"vt", "vp", "o", "g", "usemtl", "mtllib", "l", "p"}

#: the default crease angle (``[mesh] crease_deg``): faces around a vertex
#: whose normals differ by more than this do not smooth into each other
CREASE_DEG = 60.0

#: smoothing group of faces before any ``s`` record, and of ``s off``
_NO_GROUP, _FLAT = -1, 0


def _corner_angles(tri):
    """``(F, 3, 3)`` positions -> ``(F, 3)`` each corner's interior angle."""
    a = np.roll(tri, -1, axis=1) - tri
    b = np.roll(tri, 1, axis=1) - tri
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.einsum("fki,fki->fk", a, b))


def smooth_normals(positions, faces, groups, crease_deg: float = CREASE_DEG) -> np.ndarray:
    """Per-corner normals as modellers make them (the module docstring).

    positions : (V, 3) float64; faces : (F, 3) int64 vertex indices;
    groups : (F,) int64 smoothing groups (``0``: flat); crease_deg : degrees
    Returns : (F, 3, 3) float64, unit where the faces have area, else zero.

    Two faces that share an edge are smoothed together across it when they
    are in the same group (not ``0``) and their normals are within
    ``crease_deg``; the corners at a vertex that such edges join, around
    it, share one normal: the angle-weighted sum of their faces' normals.
    """
    tri = positions[faces]
    # each face relative to its first corner, scaled to its own size: no
    # product overflows, whatever the coordinates (up to 1e308)
    tri = tri - tri[:, :1]
    size = np.abs(tri).max(axis=(1, 2))
    tri = tri / np.where(size > 0, size, 1.0)[:, None, None]
    fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    length = np.linalg.norm(fn, axis=1)
    has_area = length > 0
    fn = np.where(has_area[:, None], fn / np.where(has_area, length, 1.0)[:, None], 0.0)
    weight = np.where(has_area[:, None], _corner_angles(tri), 0.0).ravel()
    g = np.asarray(groups, dtype=np.int64)
    f_count = len(faces)
    # each face's edges (u, w) as sorted vertex pairs; faces that share one
    # follow each other once the edges are sorted
    u = faces[:, [0, 1, 2]].ravel()
    w = faces[:, [1, 2, 0]].ravel()
    lo, hi = np.minimum(u, w), np.maximum(u, w)
    face_of = np.repeat(np.arange(f_count), 3)
    order = np.lexsort((face_of, hi, lo))
    same = (lo[order][1:] == lo[order][:-1]) & (hi[order][1:] == hi[order][:-1])
    a, b = face_of[order][:-1][same], face_of[order][1:][same]
    ea, eb = order[:-1][same], order[1:][same]  # the edge records, face * 3 + k
    smooth = (g[a] == g[b]) & (g[a] != _FLAT) & has_area[a] & has_area[b] & (
        np.einsum("pi,pi->p", fn[a], fn[b]) >= np.cos(np.radians(crease_deg)) - 1e-12)
    a, b, ea, eb = a[smooth], b[smooth], ea[smooth], eb[smooth]

    def corner(face, vertex):  # the corner number (face * 3 + k) of a vertex
        k = np.argmax(faces[face] == vertex[:, None], axis=1)
        return face * 3 + k

    # link the two faces' corners at both ends of each smooth edge
    links = [(corner(a, lo[ea]), corner(b, lo[ea])), (corner(a, hi[ea]), corner(b, hi[ea]))]
    i = np.concatenate([x for x, _ in links])
    j = np.concatenate([y for _, y in links])
    # connected corners: propagate the least corner number along the links
    label = np.arange(3 * f_count)
    while True:
        low = np.minimum(label[i], label[j])
        new = label.copy()
        np.minimum.at(new, i, low)
        np.minimum.at(new, j, low)
        new = new[new]  # jump along chains
        if np.array_equal(new, label):
            break
        label = new
    acc = np.zeros((3 * f_count, 3))
    np.add.at(acc, label, weight[:, None] * fn[face_of])
    out = acc[label]
    # a face of no area: the angle-weighted normal of its vertex's faces
    plain = np.zeros((len(positions), 3))
    np.add.at(plain, faces.ravel(), weight[:, None] * fn[face_of])
    flat = ~has_area[face_of]
    out[flat] = plain[faces.ravel()[flat]]
    norm = np.linalg.norm(out, axis=1, keepdims=True)
    return np.where(norm > 0, out / np.where(norm > 0, norm, 1.0), 0.0).reshape(-1, 3, 3)


def _floats(path, lineno, words, n, what):
    if len(words) < n:
        raise InputError(f"{path}: line {lineno}: {what} needs {n} numbers, got {len(words)}")
    out = []
    for w in words[:n]:
        try:
            x = float(w)
        except ValueError:
            raise InputError(f"{path}: line {lineno}: {what}: {shown(w)} is not a number") \
                from None
        if not math.isfinite(x):
            raise InputError(f"{path}: line {lineno}: {what}: {w} is not finite")
        out.append(x)
    return out


def _index(path, lineno, text, count, what):
    try:
        i = int(text)
    except ValueError:
        raise InputError(f"{path}: line {lineno}: face: {shown(text)} is not an index") from None
    if i == 0 or not -count <= i <= count:
        raise InputError(f"{path}: line {lineno}: face: {what} index {i} does not exist "
                         f"({count} so far)")
    return i - 1 if i > 0 else count + i


def load_obj(path: str | Path, crease_deg: float = CREASE_DEG) -> Mesh:
    """Read an OBJ file as a :class:`~arcshade.model.meshes.Mesh`; faces
    without normals get :func:`smooth_normals` with ``crease_deg``."""
    path = Path(path)
    text = read_input(path)
    pos, nrm, faces, fnorm = [], [], [], []
    nrm_lines, lines, corners, groups = [], [], [], []  # per vn, per triangle
    any_without = False
    group = _NO_GROUP
    for lineno, line in enumerate(text.splitlines(), 1):
        words = line.split("#", 1)[0].split()
        if not words:
            continue
        kind, args = words[0], words[1:]
        if kind == "v":
            pos.append(_floats(path, lineno, args, 3, "v"))
        elif kind == "vn":
            nrm.append(_floats(path, lineno, args, 3, "vn"))
            nrm_lines.append(lineno)
        elif kind == "s":
            word = args[0].lower() if args else ""
            if word in ("off", "0"):
                group = _FLAT
            elif word.isdigit():
                group = int(word)
            else:
                got = shown(" ".join(args)) if args else "nothing"
                raise InputError(f"{path}: line {lineno}: s: expected a smoothing group "
                                 f"number or off, got {got}")
        elif kind == "f":
            if len(args) < 3:
                raise InputError(f"{path}: line {lineno}: face needs 3 or more vertices, "
                                 f"got {len(args)}")
            vi, ni = [], []
            for a in args:
                parts = a.split("/")
                if len(parts) > 3:
                    raise InputError(f"{path}: line {lineno}: face: {shown(a)} is not "
                                     "v, v/vt, v//vn or v/vt/vn")
                vi.append(_index(path, lineno, parts[0], len(pos), "vertex"))
                has_n = len(parts) == 3 and parts[2] != ""
                ni.append(_index(path, lineno, parts[2], len(nrm), "normal") if has_n else -1)
            if (min(ni) < 0) != (max(ni) < 0):
                raise InputError(f"{path}: line {lineno}: face gives normals for some "
                                 "vertices and not others")
            any_without |= ni[0] < 0
            for k in range(1, len(vi) - 1):  # fan
                faces.append([vi[0], vi[k], vi[k + 1]])
                fnorm.append([ni[0], ni[k], ni[k + 1]])
                lines.append(lineno)
                corners.append([1, k + 1, k + 2])
                groups.append(group)
        elif kind not in _IGNORED:
            raise InputError(f"{path}: line {lineno}: unknown record {shown(kind)}")
    if not faces:
        raise InputError(f"{path}: no faces (an OBJ mesh needs f records)")
    p = np.asarray(pos, dtype=np.float64).reshape(-1, 3)
    f = np.asarray(faces, dtype=np.int64)
    fn = np.asarray(fnorm, dtype=np.int64)
    n = np.asarray(nrm, dtype=np.float64).reshape(-1, 3)
    if any_without:
        without = fn[:, 0] < 0
        base = len(n)
        if len(n) == len(p):  # one vn per v: the vertex's own
            fn = np.where(fn < 0, f, fn)
        else:  # per corner, as modellers make them: a normal of its own each
            made = smooth_normals(p, f[without], np.asarray(groups)[without],
                                  crease_deg).reshape(-1, 3)
            # a face of no area whose vertices have no other face: no normal
            # at all; it covers no pixel, so any unit vector serves
            made[np.linalg.norm(made, axis=1) == 0] = (0.0, 0.0, 1.0)
            n = np.concatenate([n, made])
            fn[without] = base + np.arange(3 * int(without.sum())).reshape(-1, 3)
    # the length without overflow (components up to 1e308)
    big = np.abs(n).max(axis=1, initial=0.0)
    length = big * np.linalg.norm(n / np.where(big > 0, big, 1.0)[:, None], axis=1)
    used = np.unique(fn)
    bad = used[length[used] < 1e-12]
    if bad.size:
        raise InputError(f"{path}: line {nrm_lines[bad[0]]}: normal {int(bad[0]) + 1}: "
                         "zero length"
                         if bad[0] < len(nrm) else
                         f"{path}: vertex {int(bad[0] - len(nrm)) + 1}: no normal (its faces "
                         "have no area)")
    n = n / np.where(length > 0, length, 1.0)[:, None]
    return Mesh(p, n, f, fn, str(path), np.asarray(lines, dtype=np.int64),
                np.asarray(corners, dtype=np.int64).reshape(-1, 3))
