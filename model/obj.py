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
import warnings
from pathlib import Path
from typing import NamedTuple

import numpy as np

from .errors import InputError, read_input, shown
from .meshes import Mesh

__all__ = ["CREASE_DEG", "load_obj", "smooth_normals"]

#: the records that carry no geometry the pipeline uses
_IGNORED = {"vt", "vp", "o", "g", "usemtl", "mtllib", "l", "p"}
#: every record kind a file may have ("": a blank line)
_KINDS = {"", "v", "vn", "s", "f", *_IGNORED}

#: the default crease angle (``[mesh] crease_deg``): faces around a vertex
#: whose normals differ by more than this do not smooth into each other
CREASE_DEG = 60.0

#: characters of numbers that numpy's reader and Python's read differently
#: (digit separators, which Python takes; hexadecimal and ``nan(...)``,
#: which it refuses): a file with them is read line by line
_NOT_DECIMAL = "xX_("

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


class _Records(NamedTuple):
    """An OBJ file's records: positions ``(V, 3)``, normals ``(N, 3)`` and
    each normal's line ``(N,)``; per triangle of the fans, vertex and normal
    indices ``(F, 3)`` (from 0; normal ``-1``: none given), its face's line
    ``(F,)``, the polygon corners it takes ``(F, 3)`` (from 1) and its
    smoothing group ``(F,)``."""

    pos: np.ndarray
    nrm: np.ndarray
    nrm_lines: np.ndarray
    faces: np.ndarray
    fnorm: np.ndarray
    lines: np.ndarray
    corners: np.ndarray
    groups: np.ndarray


def _read_checked(path: Path, text: str) -> _Records:
    """The records of ``text``, line by line, each checked: the first
    problem raises :class:`InputError` naming its line."""
    pos, nrm, faces, fnorm = [], [], [], []
    nrm_lines, lines, corners, groups = [], [], [], []  # per vn, per triangle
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
            elif word.isdecimal():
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
    return _Records(
        np.asarray(pos, dtype=np.float64).reshape(-1, 3),
        np.asarray(nrm, dtype=np.float64).reshape(-1, 3),
        np.asarray(nrm_lines, dtype=np.int64),
        np.asarray(faces, dtype=np.int64).reshape(-1, 3),
        np.asarray(fnorm, dtype=np.int64).reshape(-1, 3),
        np.asarray(lines, dtype=np.int64),
        np.asarray(corners, dtype=np.int64).reshape(-1, 3),
        np.asarray(groups, dtype=np.int64))


def _numbers(text: str, dtype, count: int) -> np.ndarray | None:
    """``count`` numbers of ``text`` (whitespace between them), or None
    where it does not hold exactly so many that :func:`float` or
    :func:`int` would read."""
    if any(c in text for c in _NOT_DECIMAL):  # hexadecimal, digit separators, nan(...)
        return None
    with warnings.catch_warnings():
        # a text read short: an error in numpy 2, a warning before it
        warnings.simplefilter("error")
        try:
            out = np.fromstring(text, dtype=dtype, sep=" ")
        except (ValueError, DeprecationWarning):
            return None
    # an integer beyond int64 reads as its largest value: no index that large
    # resolves, so such a file goes line by line too
    return out if out.size == count else None


def _slashes(joined: str, count: int) -> np.ndarray | None:
    """``(count,)`` the slashes in each whitespace-separated token of
    ``joined``, or None where it does not split into ``count`` tokens at
    spaces and tabs (other whitespace: the tokens are split one by one)."""
    b = np.frombuffer(joined.encode(), dtype=np.uint8)
    gap = (b == 32) | (b == 9)
    start = ~gap
    start[1:] &= gap[:-1]
    token = np.cumsum(start) - 1
    if token.size == 0 or token[-1] + 1 != count:
        return None
    return np.bincount(token[(b == 47) & ~gap], minlength=count)


def _face_tokens(joined: str, count: int):
    """The ``count`` face tokens of ``joined`` (the face records' text, one
    string): vertex indices, normal indices (0 where none) and whether each
    token gives a normal, ``(count,)`` each; None where a token is not an
    index, or not ``v``, ``v/vt``, ``v//vn`` or ``v/vt/vn``."""
    per = _slashes(joined, count)
    none, no_n = np.zeros(count, dtype=np.int64), np.zeros(count, dtype=bool)
    if per is not None and (per == 0).all():
        vi = _numbers(joined, np.int64, count)
        return None if vi is None else (vi, none, no_n)
    if per is not None and (per == 2).all():
        # v/vt/vn or v//vn (an empty vt reads as 0; an empty vn leaves a
        # number short)
        fields = _numbers(joined.replace("//", "/0/").replace("/", " "), np.int64, 3 * count)
        if fields is None:
            return None
        fields = fields.reshape(-1, 3)
        return fields[:, 0], fields[:, 2], np.ones(count, dtype=bool)
    if per is not None and (per == 1).all():  # v/vt
        fields = _numbers(joined.replace("/", " "), np.int64, 2 * count)
        return None if fields is None else (fields[::2], none, no_n)
    # a mixture: token by token
    parts = [t.split("/") for t in joined.split()]
    if any(len(q) > 3 for q in parts) or any(not q[0] for q in parts):
        return None
    try:
        vi = np.array([q[0] for q in parts], dtype=np.int64)
        ni = np.array([q[2] if len(q) == 3 and q[2] else "0" for q in parts], dtype=np.int64)
    except (ValueError, OverflowError):  # not an index, or beyond any file's
        return None
    return vi, ni, np.array([len(q) == 3 and q[2] != "" for q in parts])


def _read_fast(text: str) -> _Records | None:
    """The records of ``text`` a file at a time: each kind of record parsed
    as one array. Equal to :func:`_read_checked` on every file it accepts;
    None for any file with a problem (which that function then names)."""
    lines = text.splitlines()
    if "#" in text:
        lines = [line.split("#", 1)[0] for line in lines]
    whole = "\n".join(lines)
    if "\t" in whole or "\n " in whole or whole.startswith(" "):
        heads = [line.split(None, 1) for line in lines]
        heads = [(h[0], h[1] if len(h) > 1 else "") if h else ("", "") for h in heads]
    else:  # each record's kind is the line's start up to its first space
        heads = [line.partition(" ")[::2] for line in lines]
    # kinds as Python strings: a numpy string array would drop trailing NULs
    kinds = [h[0] for h in heads]
    if not set(kinds) <= _KINDS:
        return None

    def lines_of(kind):
        return np.flatnonzero(np.fromiter((k == kind for k in kinds), dtype=bool,
                                          count=len(kinds)))

    def records(kind):
        """The lines of ``kind``, and their text after it, one string, if
        every one has three words after it (else None)."""
        at = lines_of(kind)
        rests = [heads[i][1] for i in at]
        if any(len(r.split()) != 3 for r in rests):
            return at, None
        return at, " ".join(rests)

    xyz = {}
    for kind in ("v", "vn"):
        at, body = records(kind)
        if body is None:  # extra numbers (v x y z w, colours), or too few
            words = [lines[i].split()[1:] for i in at]
            if any(len(w) < 3 for w in words):
                return None
            body = " ".join(" ".join(w[:3]) for w in words)
        values = _numbers(body, np.float64, 3 * at.size)
        if values is None or not np.isfinite(values).all():
            return None
        xyz[kind] = (values.reshape(-1, 3), at)
    (pos, v_at), (nrm, vn_at) = xyz["v"], xyz["vn"]
    # the smoothing group in force at each line: the latest s record's
    s_at = lines_of("s")
    s_values = [_NO_GROUP]
    for i in s_at:
        word = lines[i].split()[1:2]
        word = word[0].lower() if word else ""
        if word in ("off", "0"):
            s_values.append(_FLAT)
        elif word.isdecimal():
            s_values.append(int(word))
        else:
            return None
    f_at, body = records("f")
    if f_at.size == 0:
        return None
    group = np.asarray(s_values, dtype=np.int64)[np.searchsorted(s_at, f_at)]
    if body is None:  # polygons
        size = np.array([len(lines[i].split()) - 1 for i in f_at], dtype=np.int64)
        if size.min() < 3:
            return None
        body = " ".join(heads[i][1] for i in f_at)
    else:
        size = np.full(f_at.size, 3, dtype=np.int64)
    parsed = _face_tokens(body, int(size.sum()))
    if parsed is None:
        return None
    vi, ni, with_n = parsed
    poly = np.repeat(np.arange(size.size), size)  # each token's polygon
    first = np.cumsum(size) - size  # each polygon's first token

    def resolve(index, kind_at, used):
        """Indices from 0 of the tokens' ``index`` into the records at
        lines ``kind_at``: positive from 1, negative back from the latest;
        and whether every ``used`` one is within the records so far."""
        count = np.searchsorted(kind_at, f_at)[poly]  # records before the face's line
        ok = (index != 0) & (-count <= index) & (index <= count)
        return np.where(index > 0, index - 1, count + index), bool(ok[used].all())

    vi, ok_v = resolve(vi, v_at, np.ones(vi.size, dtype=bool))
    ni, ok_n = resolve(ni, vn_at, with_n)
    mixed = np.bitwise_or.reduceat(with_n, first) != np.bitwise_and.reduceat(with_n, first)
    if not (ok_v and ok_n) or mixed.any():
        return None
    ni = np.where(with_n, ni, -1)
    # fans: (0, k, k + 1) for k = 1 .. size - 2 of each polygon
    tris = size - 2
    face_poly = np.repeat(np.arange(size.size), tris)
    k = np.arange(face_poly.size) - np.repeat(np.cumsum(tris) - tris, tris) + 1
    first = first[face_poly]
    corner = np.stack([first, first + k, first + k + 1], axis=1)
    return _Records(pos, nrm, vn_at + 1, vi[corner], ni[corner], f_at[face_poly] + 1,
                    np.stack([np.ones_like(k), k + 1, k + 2], axis=1), group[face_poly])


def load_obj(path: str | Path, crease_deg: float = CREASE_DEG) -> Mesh:
    """Read an OBJ file as a :class:`~arcshade.model.meshes.Mesh`; faces
    without normals get :func:`smooth_normals` with ``crease_deg``. Files
    are read a record kind at a time; a file with a problem is read again
    line by line, which names the problem's line."""
    path = Path(path)
    text = read_input(path)
    rec = _read_fast(text) or _read_checked(path, text)
    p, f, fn, n = rec.pos, rec.faces, rec.fnorm, rec.nrm
    nrm_lines, groups = rec.nrm_lines.tolist(), rec.groups
    without = fn[:, 0] < 0
    if without.any():
        base = len(n)
        if len(n) == len(p):  # one vn per v: the vertex's own
            fn = np.where(fn < 0, f, fn)
        else:  # per corner, as modellers make them: a normal of its own each
            made = smooth_normals(p, f[without], groups[without],
                                  crease_deg).reshape(-1, 3)
            # a face of no area whose vertices have no other face: no normal
            # at all; it covers no pixel, so any unit vector serves
            made[np.linalg.norm(made, axis=1) == 0] = (0.0, 0.0, 1.0)
            n = np.concatenate([n, made])
            fn[without] = base + np.arange(3 * int(without.sum())).reshape(-1, 3)
    # the length without overflow (components up to 1e308)
    big = np.abs(n).max(axis=1, initial=0.0)
    length = big * np.linalg.norm(n / np.where(big > 0, big, 1.0)[:, None], axis=1)
    used = np.flatnonzero(np.bincount(fn.ravel(), minlength=len(n)))
    bad = used[length[used] < 1e-12]
    if bad.size:
        raise InputError(f"{path}: line {nrm_lines[bad[0]]}: normal {int(bad[0]) + 1}: "
                         "zero length"
                         if bad[0] < len(rec.nrm) else
                         f"{path}: vertex {int(bad[0] - len(rec.nrm)) + 1}: no normal (its faces "
                         "have no area)")
    n = n / np.where(length > 0, length, 1.0)[:, None]
    return Mesh(p, n, f, fn, str(path), rec.lines, rec.corners)
