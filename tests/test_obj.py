"""Wavefront OBJ files as users bring them: a catalogue of the format's
features, each rendered (exit 0, every triangle within the derived bound, a
few 8-bit LSBs against the float reference) or refused in one line with
nothing written; and the reader's two paths, a file at a time and line by
line, equal on every file."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from arcshade.model.errors import InputError
from arcshade.model.obj import _read_checked, _read_fast, load_obj
from arcshade.sim.cli import main
from hypothesis import given
from hypothesis import strategies as st

#: a few 8-bit LSBs against the float64 shading of the ideal normals: the
#: total normal error stays under 0.1 deg on these meshes (checked below
#: against the derived bound), 255 * rad(0.1) = 0.45 LSB before the two
#: roundings to integers, and at silhouettes and creases the depth test and
#: the subpixel grid may hand a pixel to a neighbouring triangle
IMAGE_LSB = 3


def _sphere(rows=8, cols=12, radius=1.0, centre=(0.0, 0.0, 0.0)):
    """A latitude-longitude sphere: quads between the rings, triangles at
    the poles; vertex positions and faces (1-based), outward."""
    v = [(0.0, 0.0, radius)]
    for i in range(1, rows):
        t = math.pi * i / rows
        for j in range(cols):
            p = 2 * math.pi * j / cols
            v.append((radius * math.sin(t) * math.cos(p), radius * math.sin(t) * math.sin(p),
                      radius * math.cos(t)))
    v.append((0.0, 0.0, -radius))
    v = [tuple(c + o for c, o in zip(p, centre, strict=True)) for p in v]

    def ring(i, j):
        return 2 + (i - 1) * cols + j % cols

    faces = [[1, ring(1, j), ring(1, j + 1)] for j in range(cols)]
    for i in range(1, rows - 1):
        faces += [[ring(i, j), ring(i + 1, j), ring(i + 1, j + 1), ring(i, j + 1)]
                  for j in range(cols)]
    faces += [[len(v), ring(rows - 1, j + 1), ring(rows - 1, j)] for j in range(cols)]
    return v, faces


def _text(v, faces, vn=None, eol="\n"):
    lines = [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in v]
    lines += [f"vn {x:.9g} {y:.9g} {z:.9g}" for x, y, z in (vn or [])]
    lines += ["f " + " ".join(map(str, f)) for f in faces]
    return eol.join(lines) + eol


def _prism(n=6):
    """A hexagonal prism: two n-gon caps, quad sides; no normals (the caps'
    edges are creases)."""
    v = [(math.cos(2 * math.pi * k / n), math.sin(2 * math.pi * k / n), z)
         for z in (-0.6, 0.6) for k in range(n)]
    faces = [list(range(n, 0, -1)), list(range(n + 1, 2 * n + 1))]
    faces += [[k + 1, (k + 1) % n + 1, (k + 1) % n + n + 1, k + n + 1] for k in range(n)]
    return _text(v, faces)


def _negative_indices():
    """An octahedron whose faces count back from the latest vertex."""
    v = [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)]
    faces = [(0, 2, 4), (2, 1, 4), (1, 3, 4), (3, 0, 4), (2, 0, 5), (1, 2, 5), (3, 1, 5),
             (0, 3, 5)]
    lines = [f"v {x} {y} {z}" for x, y, z in v]
    lines += ["f " + " ".join(str(i - 6) for i in f) for f in faces]
    return "\n".join(lines) + "\n"


def _vt_and_corner_normals():
    """The sphere with texture coordinates and a normal per corner
    (``v/vt/vn``, the smooth normal of each vertex given once per face)."""
    v, faces = _sphere()
    lines = [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in v]
    lines += [f"vt {0.1 * (k % 10):.1f} 0.5" for k in range(len(v))]
    count = 0
    rec = []
    for f in faces:
        toks = []
        for i in f:
            x, y, z = v[i - 1]
            lines.append(f"vn {x:.9g} {y:.9g} {z:.9g}")
            count += 1
            toks.append(f"{i}/{i}/{count}")
        rec.append("f " + " ".join(toks))
    return "\n".join(lines + rec) + "\n"


def _groups_and_materials():
    """The sphere with ``mtllib``, ``o``, ``g``, ``usemtl`` and ``s`` lines
    among its records, and ``v//vn`` faces."""
    v, faces = _sphere()
    head = ["mtllib sphere.mtl", "o Sphere"]
    lines = head + [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in v]
    lines += [f"vn {x:.9g} {y:.9g} {z:.9g}" for x, y, z in v]
    for k, f in enumerate(faces):
        if k % 20 == 0:
            lines += [f"g part{k // 20}", "usemtl Material.001", "s 1"]
        lines.append("f " + " ".join(f"{i}//{i}" for i in f))
    return "\n".join(lines) + "\n"


def _crlf_and_comments():
    """CRLF line ends, comments on their own lines and after records, blank
    lines, tabs and runs of spaces between words."""
    v, faces = _sphere()
    lines = ["# exported by hand", ""]
    lines += [f"v\t{x:.9g}   {y:.9g} {z:.9g}  # a vertex" for x, y, z in v]
    lines += ["", "# faces"] + ["f  " + "\t".join(map(str, f)) for f in faces]
    return "\r\n".join(lines) + "\r\n"


def _far_from_the_origin():
    """A unit sphere a hundred million units from the origin."""
    return _text(*_sphere(centre=(1e8, -3e8, 2e8)))


def _huge_coordinates():
    """A sphere of radius 1e30."""
    return _text(*_sphere(radius=1e30))


def _repeated_vertices():
    """The sphere with faces that repeat a vertex: a triangle of no area
    (``f 1 1 2``) and a quad whose corners meet (``f a b b c``)."""
    v, faces = _sphere()
    faces = faces + [[1, 1, 2], [3, 4, 4, 3]]
    faces[20] = [faces[20][0], faces[20][1], faces[20][1], faces[20][2], faces[20][3]]
    return _text(v, faces)


def _vertex_normals():
    """One ``vn`` per ``v`` and faces without normal indices: each vertex
    takes the normal of its own index."""
    v, faces = _sphere()
    return _text(v, faces, vn=v)


def _extra_numbers():
    """``v x y z w`` and vertex colours ``v x y z r g b``, as some tools
    write them: the first three numbers are the position."""
    v, faces = _sphere()
    lines = [f"v {x:.9g} {y:.9g} {z:.9g}" + (" 1.0" if k % 2 else " 0.5 0.5 0.5")
             for k, (x, y, z) in enumerate(v)]
    lines += ["f " + " ".join(map(str, f)) for f in faces]
    return "\n".join(lines) + "\n"


CATALOGUE = {
    "quads_and_ngons": _prism(),
    "negative_indices": _negative_indices(),
    "vt_and_corner_normals": _vt_and_corner_normals(),
    "groups_and_materials": _groups_and_materials(),
    "crlf_and_comments": _crlf_and_comments(),
    "far_from_the_origin": _far_from_the_origin(),
    "huge_coordinates": _huge_coordinates(),
    "repeated_vertices": _repeated_vertices(),
    "vertex_normals": _vertex_normals(),
    "extra_numbers": _extra_numbers(),
}


def _write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / f"{name}.obj"
    path.write_bytes(text.encode())  # as given: CRLF stays CRLF
    return path


@pytest.mark.parametrize("name", CATALOGUE)
def test_the_catalogue_renders(name, tmp_path):
    from arcshade.model.config import PipelineConfig
    from arcshade.model.error_bound import error_bound
    from arcshade.model.scene_file import obj_scene, screen_triangles
    from arcshade.sim.run import Progress, simulate

    path = _write(tmp_path, name, CATALOGUE[name])
    # the file a time reader took it (the line by line one is its check)
    assert _read_fast(CATALOGUE[name]) is not None
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "-q"]) == 0
    rep = json.loads((out / "report.json").read_text())
    assert rep["pixels"] > 2000 and rep["saturated_outputs"] == 0
    assert rep["error"]["intensity_lsb"]["max"] <= IMAGE_LSB
    # each triangle within the derived bound, part by part
    scene, _ = screen_triangles(obj_scene(path))
    res = simulate(scene, PipelineConfig(), Progress(quiet=True))
    assert res.gold.raw.shape[0] == rep["pixels"]
    bound = error_bound(res.frame, res.cfg)
    tri = res.frame.raster.tri[res.gold.interp.row]
    for part, b in (("quantisation", bound.quantisation_deg),
                    ("approximation", bound.approximation_deg)):
        # 1e-9 deg: float64 rounding of the angles (test_error_bound.py)
        assert np.all(res.budget.errors[part] <= b[tri] + 1e-9), part


REFUSED = {
    "zero_normal": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 0\nvn 0 0 1\nf 1//1 2//2 3//2\n",
                    "line 4: normal 1: zero length"),
    "index_beyond": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n",
                     "line 4: face: vertex index 4 does not exist (3 so far)"),
    "two_corners": ("v 0 0 0\nv 1 0 0\nf 1 2\n", "line 3: face needs 3 or more vertices, got 2"),
    "not_finite": ("v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", "line 2: v: nan is not finite"),
    "opposite_normals": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0.6 0.8\nvn 0 -0.6 -0.8\n"
                         "f 1//1 2//2 3//1\n", "opposite"),
    "texture_as_face": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/2/3/4 2 3\n",
                        "is not v, v/vt, v//vn or v/vt/vn"),
}


@pytest.mark.parametrize("name", REFUSED)
def test_the_catalogue_s_faults_are_one_line_and_nothing_written(name, tmp_path, capsys):
    text, message = REFUSED[name]
    path = _write(tmp_path, name, text)
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"arcshade: error: {path}"), err
    assert message in err[0], err
    assert not out.exists()


def test_a_large_mesh_is_read_a_file_at_a_time():
    """A 2 304-face sphere of quads with normals: the fast reader takes it,
    and its records equal the line-by-line reader's."""
    v, faces = _sphere(rows=48, cols=48)
    text = _text(v, faces, vn=v)
    fast = _read_fast(text)
    assert fast is not None and len(fast.faces) == 2 * 48 * 46 + 2 * 48
    for a, b in zip(fast, _read_checked(Path("m.obj"), text), strict=True):
        np.testing.assert_array_equal(a, b)


# records as editors and exporters write them, and as they go wrong
_NUMBER = st.one_of(
    st.floats(-1e6, 1e6, allow_nan=False).map(lambda x: f"{x:.6g}"),
    st.integers(-5, 5).map(str),
    st.sampled_from(["nan", "inf", "1e999", "0x1p3", "1_0", "nan(1)", "1.5e", "abc", ".5",
                     "-0", "+2", "１"]),
)
_INDEX = st.one_of(st.integers(-9, 9).map(str), st.sampled_from(["", "x", "1.5", "+1"]))
_TOKEN = st.one_of(
    _INDEX,
    st.tuples(_INDEX, _INDEX).map("/".join),
    st.tuples(_INDEX, _INDEX).map(lambda t: f"{t[0]}//{t[1]}"),
    st.tuples(_INDEX, _INDEX, _INDEX).map("/".join),
    st.tuples(_INDEX, _INDEX, _INDEX, _INDEX).map("/".join),
)
_SPACE = st.sampled_from([" ", " ", " ", "  ", "\t", " \t"])


@st.composite
def _record(draw):
    kind = draw(st.sampled_from(["v", "v", "vn", "f", "f", "s", "vt", "o", "g", "usemtl",
                                 "#", "", "bogus", "  v", "\tf"]))
    if kind.strip() in ("v", "vn", "vt"):
        words = draw(st.lists(_NUMBER, min_size=2, max_size=6))
    elif kind.strip() == "f":
        words = draw(st.lists(_TOKEN, min_size=2, max_size=6))
    elif kind == "s":
        words = [draw(st.sampled_from(["1", "2", "off", "0", "on", "x"]))]
    else:
        words = draw(st.lists(st.sampled_from(["a", "b.mtl", "1"]), max_size=2))
    sep = draw(_SPACE)
    line = sep.join([kind, *words]) if kind else ""
    if draw(st.booleans()) and draw(st.booleans()):
        line += " # note"
    return line


@st.composite
def _obj_text(draw):
    # mostly well formed: vertices first, then faces within range
    n = draw(st.integers(3, 8))
    good = [f"v {draw(st.integers(-3, 3))} {draw(st.integers(-3, 3))} {k}" for k in range(n)]
    good += [f"vn 0 0 {1 + k}" for k in range(draw(st.integers(0, 3)))]
    good += [f"f {draw(st.integers(1, n))} {draw(st.integers(1, n))} {draw(st.integers(1, n))}"
             for _ in range(draw(st.integers(1, 4)))]
    lines = good + draw(st.lists(_record(), max_size=8))
    lines = draw(st.permutations(lines)) if draw(st.booleans()) else lines
    return draw(st.sampled_from(["\n", "\r\n", "\r"])).join(lines) + "\n"


@given(_obj_text())
def test_the_two_readers_agree_on_any_file(text):
    """The file-at-a-time reader gives the line-by-line reader's records
    exactly, or declines (None) and leaves the file to it: always on a file
    that the line-by-line reader refuses."""
    fast = _read_fast(text)
    try:
        checked = _read_checked(Path("m.obj"), text)
    except InputError:
        assert fast is None
        return
    if fast is not None:
        for a, b in zip(fast, checked, strict=True):
            np.testing.assert_array_equal(a, b)
            assert a.dtype == b.dtype


def test_load_obj_is_the_same_mesh_either_way(tmp_path, monkeypatch):
    """Through the whole reader (normals made, checked, scaled): the same
    mesh from either path."""
    import arcshade.model.obj as obj

    path = _write(tmp_path, "m", CATALOGUE["repeated_vertices"])
    a = load_obj(path)
    monkeypatch.setattr(obj, "_read_fast", lambda text: None)
    b = load_obj(path)
    for f in ("positions", "normals", "faces", "face_normals", "face_lines", "face_corners"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))


_V3 = "v 0 0 0\nv 1 0 0\nv 0 1 0\n"


@pytest.mark.parametrize("text, message", [
    (_V3 + "f 1 2 3\n" + "\x00" * 16, "line 5: unknown record"),  # a file padded with NULs
    ("v 0 0 0\nv\x00 1 0 0\nv 0 1 0\nf 1 2 3\n", "line 2: unknown record"),
    (_V3 + "f 1 2 3.5\n", 'line 4: face: "3.5" is not an index'),  # the last token read short
    (_V3 + "f 1 2/1 99999999999999999999\n", "vertex index 99999999999999999999 does not exist"),
    (_V3 + "f 1 2 99999999999999999999\n", "vertex index 99999999999999999999 does not exist"),
    (_V3 + "f 1 2 3\ns \u00b2\n", "line 5: s: expected a smoothing group number or off"),
    ("f 1 2 3\ns \u00b2\n", "line 1: face: vertex index 1 does not exist (0 so far)"),
])
def test_files_the_fast_reader_must_leave_to_the_checked_one(text, message, tmp_path):
    """Files on which a reader a file at a time could go wrong: NULs (which
    numpy's strings drop), numbers read short (which numpy before 2.0 only
    warns of), indices beyond int64, a superscript digit (a digit to
    ``str.isdigit`` and not to ``int``). Each is refused in one line naming
    its first problem."""
    assert _read_fast(text) is None
    path = tmp_path / "m.obj"
    path.write_text(text)
    with pytest.raises(InputError) as e:
        load_obj(path)
    assert str(e.value).startswith(f"{path}: ") and message in str(e.value)
