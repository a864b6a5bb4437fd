"""Fuzzing the input readers: whatever the bytes, a reader returns a valid
value or raises :class:`~arcshade.model.errors.InputError` with one line that
names the file; ``arcshade run`` then exits with status 2 and writes nothing.

Three kinds of input per reader: arbitrary bytes, arbitrary documents of the
right syntax (JSON values, TOML tables), and valid files with one field
mutated (the hard part: deep in the structure, the right syntax, a wrong
value). The case count comes from the hypothesis profile (``conftest.py``).
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import tomllib
from pathlib import Path

import numpy as np
from arcshade.model.config import PipelineConfig
from arcshade.model.errors import InputError
from arcshade.model.hard_cases import REFUSED
from arcshade.model.scenes import ScreenTriangles, load_triangles
from arcshade.sim.cli import main
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from .hard_cases import toml_of

FUZZ = settings(deadline=None, database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow])

SCALARS = st.one_of(
    st.none(), st.booleans(), st.integers(-(2**70), 2**70),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=8),
)
JSON = st.recursive(SCALARS, lambda c: st.one_of(
    st.lists(c, max_size=4), st.dictionaries(st.text(max_size=6), c, max_size=4)), max_leaves=20)

GOOD_TRIANGLES = {"width": 16, "height": 16, "triangles": [
    {"v": [[1.0, 1.0], [12.5, 3.0], [4.0, 11.0]],
     "n": [[0.0, 0.0, 1.0], [0.2, 0.0, 0.98], [0.0, 0.2, 0.98]]},
    {"v": [[3.0, 9.0], [14.0, 10.0], [6.0, 15.0]],
     "n": [[0.1, 0.0, 0.99], [0.0, 0.1, 0.99], [0.0, 0.0, 1.0]]},
]}


def _check_reader(read, path: Path):
    """``read(path)`` returns or raises one clear line naming the file."""
    try:
        return read(path)
    except InputError as e:
        msg = str(e)
        assert msg.startswith(str(path)), msg
        assert "\n" not in msg and len(msg) < 400, msg
        return None


def _write_case(path: Path, case) -> Path:
    """Write a ``("bytes", b)``, ``("json", doc)`` or ``("text", t)`` case."""
    kind, value = case
    if kind == "bytes":
        path.write_bytes(value)
    elif kind == "json":
        path.write_text(json.dumps(value), encoding="utf-8")  # NaN, Infinity included
    else:
        path.write_text(value, encoding="utf-8")
    return path


def _paths(doc):
    """Every ``(container, key)`` place in a JSON document."""
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield doc, k
            yield from _paths(v)
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield doc, i
            yield from _paths(v)


@st.composite
def mutated(draw, good):
    """``good`` with one place replaced by any JSON value, or deleted."""
    doc = json.loads(json.dumps(good))
    places = list(_paths(doc))
    box, key = places[draw(st.integers(0, len(places) - 1))]
    if draw(st.booleans()) or isinstance(box, list):
        box[key] = draw(JSON)
    else:
        del box[key]
    return doc


def _valid_triangles(scene: ScreenTriangles):
    assert 1 <= scene.width <= 4096 and 1 <= scene.height <= 4096
    assert np.isfinite(scene.verts).all() and np.isfinite(scene.normals).all()
    np.testing.assert_allclose(np.linalg.norm(scene.normals, axis=-1), 1.0, atol=1e-12)


@FUZZ
@given(st.one_of(st.binary(max_size=200).map(lambda b: ("bytes", b)),
                 JSON.map(lambda d: ("json", d)),
                 mutated(GOOD_TRIANGLES).map(lambda d: ("json", d))))
def test_triangle_reader_never_crashes(tmp_path, case):
    path = _write_case(tmp_path / "fuzz.json", case)
    scene = _check_reader(load_triangles, path)
    if scene is not None:
        _valid_triangles(scene)


def _toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v == math.inf else
                                           "-inf" if v == -math.inf else repr(v))
    if isinstance(v, int):
        return str(v)
    return json.dumps(v)  # strings and lists of scalars


TOML_SCALAR = st.one_of(st.booleans(), st.integers(-(2**63), 2**63 - 1),
                        st.floats(allow_nan=True), st.text(max_size=12))


@st.composite
def config_texts(draw):
    """A configuration file: the defaults' sections and keys, some replaced,
    dropped or added, with values of any TOML type."""
    good = PipelineConfig().to_dict()
    sections = list(good) + [draw(st.text("abcxyz_", min_size=1, max_size=6))]
    lines = []
    for name in sections:
        if draw(st.integers(0, 4)) == 0:
            continue
        lines.append(f"[{name}]")
        for key, v in good.get(name, {"k": 1}).items():
            choice = draw(st.integers(0, 5))
            if choice == 0:
                continue
            value = draw(st.one_of(TOML_SCALAR, st.lists(TOML_SCALAR, max_size=3))) \
                if choice == 1 else v
            if isinstance(value, list):
                text = "[" + ", ".join(_toml_value(x) for x in value) + "]"
            else:
                text = _toml_value(value)
            lines.append(f"{key} = {text}")
    return "\n".join(lines) + "\n"


@FUZZ
@given(st.one_of(st.binary(max_size=200).map(lambda b: ("bytes", b)),
                 config_texts().map(lambda t: ("text", t))))
def test_config_reader_never_crashes(tmp_path, case):
    path = _write_case(tmp_path / "fuzz.toml", case)
    cfg = _check_reader(PipelineConfig.load, path)
    if cfg is not None:  # a valid configuration survives its own round trip
        back = tmp_path / "back.toml"
        back.write_text(toml_of(cfg))
        assert PipelineConfig.load(back) == cfg
        assert tomllib.loads(toml_of(cfg))


def _run(*argv) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(list(argv))
    return code, err.getvalue()


@FUZZ
@given(mutated(GOOD_TRIANGLES))
def test_a_rejected_run_exits_2_with_one_line_and_no_outputs(tmp_path, doc):
    path = tmp_path / "fuzz.json"
    path.write_text(json.dumps(doc), encoding="utf-8")
    out = tmp_path / "out"
    try:
        load_triangles(path)
        valid = True
    except InputError:
        valid = False
    code, err = _run("run", "--triangles", str(path), "--out", str(out), "-q")
    if valid:
        assert code == 0 and (out / "report.json").exists()
        for f in out.iterdir():
            f.unlink()
        out.rmdir()
    else:
        assert code == 2
        assert len(err.strip().splitlines()) == 1 and str(path) in err
        assert not out.exists()
    # nothing is left behind beside the output folder either (staging)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fuzz.json"]


def test_the_catalogue_refusals(tmp_path):
    for what, text, message in REFUSED:
        path = tmp_path / "bad.json"
        path.write_text(text)
        code, err = _run("run", "--triangles", str(path), "--out", str(tmp_path / "o"), "-q")
        assert code == 2 and message in err and str(path) in err, (what, err)
        assert len(err.strip().splitlines()) == 1
        assert not (tmp_path / "o").exists()


# --------------------------------------------------------------------------
# scene files and OBJ meshes

GOOD_SCENE = """name = "fuzz"
[mesh]
builtin = "lowpoly-sphere"
rotate_deg = [10, 20, 0]
[camera]
projection = "perspective"
width = 32
height = 24
position = [0, 0, 4]
fov_deg = 40
[[lights]]
direction = [0, 0.5, 1]
intensity = 0.8
[material]
diffuse = 0.7
specular = 0.2
"""


@st.composite
def scene_texts(draw):
    """The good scene with one line's value replaced by any TOML value, a line
    dropped, or a key renamed."""
    lines = GOOD_SCENE.splitlines()
    i = draw(st.integers(0, len(lines) - 1))
    line = lines[i]
    choice = draw(st.integers(0, 2))
    if choice == 0 and "=" in line:
        key = line.split("=")[0].strip()
        value = draw(st.one_of(TOML_SCALAR, st.lists(TOML_SCALAR, max_size=4)))
        text = ("[" + ", ".join(_toml_value(x) for x in value) + "]"
                if isinstance(value, list) else _toml_value(value))
        lines[i] = f"{key} = {text}"
    elif choice == 1:
        del lines[i]
    else:
        lines[i] = draw(st.text("abcdefghijklmnopqrstuvwxyz_[]=. 0123456789", max_size=20))
    return "\n".join(lines) + "\n"


@FUZZ
@given(st.one_of(st.binary(max_size=200).map(lambda b: ("bytes", b)),
                 scene_texts().map(lambda t: ("text", t))))
def test_scene_reader_never_crashes(tmp_path, case):
    from arcshade.model.scene_file import load_scene, screen_triangles

    path = _write_case(tmp_path / "fuzz.toml", case)
    scene = _check_reader(load_scene, path)
    if scene is not None:  # and the front end either projects it or says why
        try:
            tris, counts = screen_triangles(scene)
        except InputError as e:
            assert "\n" not in str(e)
        else:
            _valid_triangles(tris) if len(tris.verts) else None
            assert counts["kept"] == len(tris.verts)


OBJ_RECORDS = st.one_of(
    st.tuples(st.just("v"), st.lists(st.floats(allow_nan=True, allow_infinity=True),
                                     min_size=0, max_size=4)),
    st.tuples(st.just("vn"), st.lists(st.floats(-2, 2), min_size=2, max_size=4)),
    st.tuples(st.just("f"), st.lists(st.tuples(st.integers(-6, 8),
                                               st.sampled_from(["", "/", "//", "/1/"]),
                                               st.integers(-6, 8)), min_size=0, max_size=5)),
    st.tuples(st.sampled_from(["vt", "o", "g", "s", "#", "bogus"]), st.just([])),
)


def _obj_line(rec):
    kind, args = rec
    if kind == "f":
        parts = []
        for v, sep, n in args:
            parts.append(str(v) if sep == "" else f"{v}{sep}" + (str(n) if sep != "/" else ""))
        return "f " + " ".join(parts)
    return kind + " " + " ".join(str(a) for a in args)


@FUZZ
@given(st.one_of(st.binary(max_size=200).map(lambda b: ("bytes", b)),
                 st.lists(OBJ_RECORDS, max_size=14).map(
                     lambda r: ("text", "\n".join(map(_obj_line, r)) + "\n"))))
def test_obj_reader_never_crashes(tmp_path, case):
    from arcshade.model.obj import load_obj

    path = _write_case(tmp_path / "fuzz.obj", case)
    mesh = _check_reader(load_obj, path)
    if mesh is not None:
        assert mesh.faces.shape[1] == 3 and mesh.faces.shape == mesh.face_normals.shape
        assert mesh.faces.min() >= 0 and mesh.faces.max() < len(mesh.positions)
        assert np.isfinite(mesh.positions).all()
        used = mesh.normals[np.unique(mesh.face_normals)]
        np.testing.assert_allclose(np.linalg.norm(used, axis=1), 1.0, atol=1e-9)
