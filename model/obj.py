"""Wavefront OBJ meshes: ``v``, ``vn`` and ``f`` records.

Faces may give normal indices (``f 1//1 2//2 3//3``, ``f 1/1/1 ...``) or not
(``f 1 2 3``, ``f 1/1 2/2 3/3``). Without them each vertex takes the normal of
the same index when the file has one ``vn`` per ``v``; otherwise the
area-weighted average of the normals of the faces around it. Polygons are
split into a fan of triangles; negative indices count back from the latest
record. Other records (``vt``, ``o``, ``g``, ``s``, ``usemtl``, ``mtllib``)
are ignored. Every problem is reported as ``FILE: line N: problem``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .errors import InputError, read_input, shown
from .meshes import Mesh

__all__ = ["load_obj"]

#: the records that carry no geometry the pipeline uses
_IGNORED = {"vt", "vp", "o", "g", "s", "usemtl", "mtllib", "l", "p"}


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


def load_obj(path: str | Path) -> Mesh:
    """Read an OBJ file as a :class:`~arcshade.model.meshes.Mesh`."""
    path = Path(path)
    text = read_input(path)
    pos, nrm, faces, fnorm = [], [], [], []
    nrm_lines, lines, corners = [], [], []  # where each vn and each triangle is
    any_without = False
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
        elif kind not in _IGNORED:
            raise InputError(f"{path}: line {lineno}: unknown record {shown(kind)}")
    if not faces:
        raise InputError(f"{path}: no faces (an OBJ mesh needs f records)")
    p = np.asarray(pos, dtype=np.float64).reshape(-1, 3)
    f = np.asarray(faces, dtype=np.int64)
    fn = np.asarray(fnorm, dtype=np.int64)
    n = np.asarray(nrm, dtype=np.float64).reshape(-1, 3)
    if any_without:
        if len(n) == len(p):
            per_vertex = n
        else:
            tri = p[f]
            weighted = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])  # 2 x area
            per_vertex = np.zeros_like(p)
            for j in range(3):
                np.add.at(per_vertex, f[:, j], weighted)
        base = len(n)
        n = np.concatenate([n, per_vertex])
        fn = np.where(fn < 0, f + base, fn)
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
