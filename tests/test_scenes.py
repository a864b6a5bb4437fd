"""Scene files, built-in meshes, the OBJ reader, the front end (projection,
back-face culling) and the depth test."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from arcshade.model.golden import golden
from arcshade.model.meshes import BUILTIN
from arcshade.model.obj import load_obj
from arcshade.model.scene_file import default_scene, load_scene, screen_triangles
from arcshade.model.scenes import ScreenTriangles
from arcshade.model.visibility import visible
from arcshade.sim.cli import main

from .conftest import frame_of


def refused(tmp_path, scene_text, message, obj_text=None):
    """``arcshade run`` refuses the scene: exit 2, one line naming the file
    at fault (the OBJ file when it is the OBJ's problem), no outputs."""
    import contextlib
    import io

    scene = tmp_path / "s.toml"
    scene.write_text(scene_text)
    blamed = scene
    if obj_text is not None:
        blamed = tmp_path / "m.obj"
        blamed.write_text(obj_text)
    before = sorted(tmp_path.iterdir())
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(["run", str(scene), "--out", str(tmp_path / "out"), "-q"])
    lines = err.getvalue().strip().splitlines()
    assert code == 2 and len(lines) == 1, err.getvalue()
    assert str(blamed) in lines[0] and message in lines[0], lines[0]
    assert sorted(tmp_path.iterdir()) == before

SCENES = sorted((Path(__file__).parent.parent / "scenes").glob("*.toml"))


@pytest.mark.parametrize("name", sorted(BUILTIN))
def test_builtin_meshes_wind_outwards_with_unit_normals(name):
    mesh = BUILTIN[name]()
    p, n = mesh.triangles()
    np.testing.assert_allclose(np.linalg.norm(n, axis=-1), 1.0, atol=1e-12)
    face = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    # counter-clockwise from outside: the face normal agrees with the vertex normals
    assert np.all(np.einsum("ij,ij->i", face, n.mean(axis=1)) > 0)


def test_the_sphere_scene_file_is_the_built_in_scene():
    a = default_scene()
    b, counts = screen_triangles(load_scene(Path("scenes/sphere.toml")))
    np.testing.assert_allclose(b.verts, a.verts, atol=1e-9)
    np.testing.assert_allclose(b.normals, a.normals, atol=1e-12)
    assert counts == {"mesh": 2208, "behind_camera": 0, "back_faces": 1104, "degenerate": 0,
                      "off_screen": 0, "kept": 1104}


@pytest.mark.parametrize("path", SCENES, ids=[p.stem for p in SCENES])
def test_every_example_scene_runs(path, tmp_path):
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "-q"]) == 0
    rep = json.loads((out / "report.json").read_text())
    fe = rep["front_end"]
    assert fe["kept"] + rep["subdivision"]["added"] - fe["no_pixels"] == rep["triangles"] > 0
    assert 0 < rep["pixels_visible"] <= rep["pixels"]
    assert rep["saturated_outputs"] == 0
    from PIL import Image

    size = (rep["scene"]["width"], rep["scene"]["height"])
    for f in ("shaded.png", "reference.png"):
        with Image.open(out / f) as im:
            assert im.size == size, f
    with np.load(out / "pixels.npz") as z:
        assert z["raw"].shape[0] == rep["pixels"]
        assert np.count_nonzero(z["visible"]) == rep["pixels_visible"]


@pytest.mark.parametrize("path", SCENES, ids=[p.stem for p in SCENES])
def test_every_example_scene_is_within_the_derived_bound(path):
    """Each example's quantisation and approximation errors, per triangle
    (after subdivision), within :func:`~arcshade.model.error_bound.error_bound`."""
    from arcshade.model.config import PipelineConfig
    from arcshade.model.error_bound import error_bound
    from arcshade.sim.run import Progress, simulate

    scene, _ = screen_triangles(load_scene(path))
    res = simulate(scene, PipelineConfig(), Progress(quiet=True))
    bound = error_bound(res.frame, res.cfg)
    tri = res.frame.raster.tri[res.gold.interp.row]
    for part, b in (("quantisation", bound.quantisation_deg),
                    ("approximation", bound.approximation_deg)):
        err = res.budget.errors[part]
        # 1e-9 deg: float64 rounding of the angles (test_error_bound.py)
        assert np.all(err <= b[tri] + 1e-9), (part, err.max(), b.max())


def _two_squares(near_first: bool):
    """Two overlapping screen-space quads (four triangles) at depths 1 and 2."""
    def quad(x0, y0, x1, y1, z):
        v = [[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]]
        return [[v[0], v[3], v[2]], [v[0], v[2], v[1]]]  # clockwise on screen: front

    near, far = quad(2, 2, 10, 10, 1.0), quad(6, 6, 14, 14, 2.0)
    tris = np.array(near + far if near_first else far + near)
    normals = np.broadcast_to([0.0, 0.0, 1.0], tris.shape).copy()
    return ScreenTriangles(16, 16, tris[..., :2], normals, depth=tris[..., 2])


@pytest.mark.parametrize("near_first", [True, False])
def test_the_depth_test_keeps_the_nearest_pixel(near_first):
    scene = _two_squares(near_first)
    frame = frame_of(scene)
    from arcshade.model.config import PipelineConfig

    interp = golden(frame, PipelineConfig()).interp
    vis = visible(frame, scene.depth, interp.row, interp.x)
    y = frame.raster.y[interp.row]
    tri = frame.raster.tri[interp.row]
    near = np.isin(tri, [0, 1] if near_first else [2, 3])
    overlap = (interp.x >= 6) & (interp.x < 10) & (y >= 6) & (y < 10)
    assert overlap.any()
    assert np.all(vis[overlap] == near[overlap])  # the near square wins where they overlap
    assert np.all(vis[~overlap])  # and every other pixel is seen
    # one pixel per position
    pid = y[vis] * 16 + interp.x[vis]
    assert np.unique(pid).size == pid.size


def test_a_scene_with_nothing_to_draw_says_so(tmp_path, capsys):
    """A mesh whose one triangle is collinear: culled as degenerate (not as
    a back face), and the summary says there is no error to measure rather
    than printing zeros."""
    (tmp_path / "m.obj").write_text("v 0 0 0\nv 1 0 0\nv 2 0 0\nvn 0 0 1\nf 1//1 2//1 3//1\n")
    (tmp_path / "s.toml").write_text('[mesh]\nobj = "m.obj"\n')
    assert main(["run", str(tmp_path / "s.toml"), "--out", str(tmp_path / "o")]) == 0
    rep = json.loads((tmp_path / "o" / "report.json").read_text())
    assert rep["front_end"] == {"mesh": 1, "behind_camera": 0, "back_faces": 0, "degenerate": 1,
                                "off_screen": 0, "kept": 0, "no_pixels": 0}
    assert rep["pixels"] == 0 and rep["cycles"]["total"] == 0
    out = capsys.readouterr().out
    assert "cycles 0 (no pixels)" in out
    assert "no pixels to measure an error on" in out and "1 degenerate" in out
    assert "approximation" not in out


def test_back_faces_and_cameras(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text('[mesh]\nbuiltin = "icosahedron"\n[camera]\nprojection = "perspective"\n'
                 'width = 64\nheight = 64\nposition = [0, 0, 4]\n')
    tris, counts = screen_triangles(load_scene(f))
    # a convex solid: its front faces are those facing the eye (face normal . view < 0)
    assert counts["back_faces"] + counts["kept"] == 20 and 5 <= counts["kept"] <= 12
    assert np.all(tris.depth < 0)  # perspective depth key: -1 / z
    f.write_text('[mesh]\nbuiltin = "icosahedron"\n[camera]\ncull_back_faces = false\n')
    assert screen_triangles(load_scene(f))[1]["kept"] == 20


OBJ = """# a square pyramid, normals given per face vertex
v 0 1 0
v -1 0 -1
v 1 0 -1
v 1 0 1
v -1 0 1
vn 0 1 0
vn -0.6 0.5 -0.6
vn 0.6 0.5 -0.6
vn 0.6 0.5 0.6
vn -0.6 0.5 0.6
f 1//1 5//5 4//4
f 1//1 4//4 3//3
f 1/1/1 3/3/3 2/2/2
f -5//-5 -4//-4 -1//-1
"""


def test_obj_with_normal_indices(tmp_path):
    p = tmp_path / "m.obj"
    p.write_text(OBJ)
    mesh = load_obj(p)
    assert mesh.faces.shape == (4, 3)
    np.testing.assert_array_equal(mesh.faces[3], [0, 1, 4])  # negative indices
    np.testing.assert_allclose(np.linalg.norm(mesh.normals, axis=1), 1.0)


def test_obj_without_normal_indices(tmp_path):
    p = tmp_path / "m.obj"
    # a quad (fanned into two triangles) with one vn per v, used by index
    p.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
                 "vn 0 0 1\nvn 0 0 1\nvn 0 0 2\nvn 0 0 1\nf 1 2 3 4\n")
    mesh = load_obj(p)
    np.testing.assert_array_equal(mesh.faces, [[0, 1, 2], [0, 2, 3]])
    np.testing.assert_allclose(mesh.normals[mesh.face_normals], np.broadcast_to([0, 0, 1.0],
                                                                               (2, 3, 3)))
    # no vn at all: area-weighted vertex normals
    p.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1/1 2/2 3/3\nf 1 3 4\n")
    mesh = load_obj(p)
    np.testing.assert_allclose(mesh.normals[mesh.face_normals], np.broadcast_to([0, 0, 1.0],
                                                                               (2, 3, 3)))


BAD_OBJ = [
    ("v 0 0 0\n", "no faces"),
    ("v 0 0 0\nv 1 0 0\nf 1 2 3\n", "line 3: face: vertex index 3 does not exist"),
    ("v 0 0 nan\n", "line 1: v: nan is not finite"),
    ("v 0 0\n", "line 1: v needs 3 numbers"),
    ("v 0 0 x\n", 'line 1: v: "x" is not a number'),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 0\nf 1//1 2//1 3//1\n",
     "line 4: normal 1: zero length"),
    # a quad's second fan triangle (corners 1, 3, 4): named by the face's line and corners
    ("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\nvn 0 0 1\nvn 0 0 1\nvn 0.01 0 -1\n"
     "f 1//1 2//2 3//3 4//4\n", "line 9 vertices 3 and 4: vertex normals 179.4 deg apart"),
    # positions near the float64 range: refused by the camera, without an overflow warning
    ("v 0 0 0\nv 1e300 0 0\nv 0 1 0\nf 1 2 3\n", "m.obj line 4 projects to pixels beyond"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2 3\n", "normals for some vertices"),
    ("v 0 0 0\nv 1 0 0\nf 1 2\n", "face needs 3 or more vertices"),
    ("bogus 1 2\n", 'unknown record "bogus"'),
]


@pytest.mark.parametrize("text,message", BAD_OBJ)
def test_bad_obj_files(tmp_path, text, message):
    refused(tmp_path, '[mesh]\nobj = "m.obj"\n', message, obj_text=text)


BAD_SCENES = [
    ("[mesh\n", "not valid TOML"),
    ("[camera]\nwidth = 2\n", "mesh: give exactly one of"),
    ('[mesh]\nbuiltin = "teapot"\n', 'mesh.builtin: "teapot" is not one of'),
    ('[mesh]\nbuiltin = "sphere"\nobj = "x.obj"\n', "give exactly one of"),
    ('[mesh]\nobj = "missing.obj"\n', "missing.obj: cannot read"),
    ('[mesh]\nbuiltin = "sphere"\n[camera]\nwidth = 0\n', "camera.width: 0 is outside"),
    ('[mesh]\nbuiltin = "sphere"\n[camera]\nwidth = "wide"\n', "camera.width: expected an integer"),
    ('[mesh]\nbuiltin = "sphere"\n[camera]\nprojection = "fisheye"\n', "camera.projection"),
    ('[mesh]\nbuiltin = "sphere"\n[camera]\nup = [0, 0, 1]\n', "camera.up: is parallel"),
    ('[mesh]\nbuiltin = "sphere"\n[[lights]]\nintensity = 1\n', "lights[0].direction: missing"),
    ('[mesh]\nbuiltin = "sphere"\n[[lights]]\ndirection = [0, 0, 0]\n', "must not be zero"),
    ('[mesh]\nbuiltin = "sphere"\n[material]\nshine = 3\n', "material.shine: unknown key"),
    ('[mesh]\nbuiltin = "sphere"\n[material]\nshininess = 12.5\n',
     "material.shininess: expected an integer"),
    ('[mesh]\nbuiltin = "sphere"\n[material]\nshininess = 4096\n',
     "material.shininess: 4096 is outside [1, 1024]"),
    ('[mesh]\nbuiltin = "sphere"\n' + '[[lights]]\ndirection = [0, 0, 1]\n' * 17,
     "lights: 17 lights; the shading unit takes at most 16"),
    ('[mesh]\nbuiltin = "sphere"\n[material]\ndiffuse = nan\n', "material.diffuse: nan is not"),
    ('[mesh]\nbuiltin = "sphere"\n[pipeline.formats]\nnormal_frac = 2\n', "normal_frac = 2"),
    ('scale = 2\n[mesh]\nbuiltin = "sphere"\n', "scale: unknown key"),
    ('[mesh]\nbuiltin = "sphere"\nscale = -1\n', "mesh.scale: -1 must be above 0"),
    ('[mesh]\nbuiltin = "sphere"\nscale = 1e6\n',
     "s.toml: camera: sphere 24x48 face 492 projects to pixels beyond (-4096, 4096)"),
]


@pytest.mark.parametrize("text,message", BAD_SCENES)
def test_bad_scene_files(tmp_path, text, message):
    refused(tmp_path, text, message)


def test_scene_pipeline_section_is_used_unless_config_is_given(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text('[mesh]\nbuiltin = "lowpoly-sphere"\n[camera]\nwidth = 32\nheight = 32\n'
                 '[pipeline.method]\nmode = "per-scanline"\n')
    out = tmp_path / "o"
    assert main(["run", str(f), "--out", str(out), "-q"]) == 0
    assert json.loads((out / "report.json").read_text())["config"]["method"]["mode"] == \
        "per-scanline"


def test_a_scene_runs_as_the_frame_of_its_stream(tmp_path):
    """``arcshade run`` on a scene file: its pixel dump is, integer for
    integer, the golden model on the frame of the scene's screen triangles;
    the front end's one step between them, dropping the triangles that
    cover no pixel centre, changes no pixel (only the triangles' numbers)."""
    from arcshade.model.config import PipelineConfig

    tris, _ = screen_triangles(load_scene(Path("scenes/normals.toml")))
    f = frame_of(tris)
    gold = golden(f, PipelineConfig())
    kept, dropped = tris.covering(4)
    assert dropped > 0  # slivers between pixel centres, on the torus's rim
    fk = frame_of(kept)
    out = tmp_path / "o"
    assert main(["run", "scenes/normals.toml", "--out", str(out), "-q"]) == 0
    with np.load(out / "pixels.npz") as z:
        np.testing.assert_array_equal(z["x"], gold.interp.x)
        np.testing.assert_array_equal(z["y"], f.raster.y[gold.interp.row])
        np.testing.assert_array_equal(z["raw"], gold.raw)
        np.testing.assert_array_equal(z["tri"], fk.raster.tri[golden(fk, PipelineConfig())
                                                                .interp.row])
    assert json.loads((out / "report.json").read_text())["front_end"]["no_pixels"] == dropped


CUBE_OBJ = """# a cube far from the origin, its corners' normals smooth (109.5 deg apart)
v 1000 1000 1000\nv 1010 1000 1000\nv 1010 1010 1000\nv 1000 1010 1000
v 1000 1000 1010\nv 1010 1000 1010\nv 1010 1010 1010\nv 1000 1010 1010
vn -1 -1 -1\nvn 1 -1 -1\nvn 1 1 -1\nvn -1 1 -1\nvn -1 -1 1\nvn 1 -1 1\nvn 1 1 1\nvn -1 1 1
f 1//1 4//4 3//3 2//2\nf 5//5 6//6 7//7 8//8\nf 1//1 2//2 6//6 5//5
f 2//2 3//3 7//7 6//6\nf 3//3 4//4 8//8 7//7\nf 4//4 1//1 5//5 8//8
"""


@pytest.mark.parametrize("projection", ["orthographic", "perspective", "screen"])
def test_fit_fills_the_view_wherever_the_mesh_is(projection, tmp_path):
    """``[mesh] fit = true``: the mesh's bounding sphere is centred on what
    the camera looks at and fills 0.9 of its view, whatever its file's
    coordinates (here a cube 10 units wide, 1000 units from the origin)."""
    from arcshade.model.scene_file import FIT_SHARE

    (tmp_path / "m.obj").write_text(CUBE_OBJ)
    (tmp_path / "s.toml").write_text(
        f'[mesh]\nobj = "m.obj"\nfit = true\nrotate_deg = [30, 40, 0]\n'
        f'[camera]\nprojection = "{projection}"\nwidth = 200\nheight = 160\n'
        "cull_back_faces = false\n")
    tris, counts = screen_triangles(load_scene(tmp_path / "s.toml"))
    assert counts["kept"] == counts["mesh"] == 12
    xy = tris.verts.reshape(-1, 2)
    centre = (xy.min(axis=0) + xy.max(axis=0)) / 2
    # a rotated cube's box on screen is centred to within its asymmetry
    np.testing.assert_allclose(centre, [100, 80], atol=8)
    # the sphere fills 0.9 of the short side (seen in perspective, a little
    # less: its outline subtends 0.9 of the half field of view); the cube's
    # corners lie on it, so inside its outline, and reach most of the way
    radius = np.linalg.norm(xy - [100, 80], axis=1).max()
    assert 0.6 * FIT_SHARE * 80 < radius <= FIT_SHARE * 80 * (1 + 1e-9)


def test_fit_with_scale_or_translate_is_refused(tmp_path):
    refused(tmp_path, '[mesh]\nbuiltin = "sphere"\nfit = true\nscale = 2\n',
            "mesh.fit: fit = true places and sizes the mesh itself")


def test_an_obj_alone_renders_fitted_and_writes_its_scene_file(tmp_path, capsys):
    """``arcshade run MODEL.obj``: the default camera, one light, the mesh
    fitted; normals 109.5 degrees apart split into the pipeline's range;
    ``scene.toml`` beside the outputs reproduces the run, byte for byte."""
    obj = tmp_path / "cube.obj"
    obj.write_text(CUBE_OBJ)
    out = tmp_path / "o"
    assert main(["run", str(obj), "--out", str(out)]) == 0
    assert "scene.toml: the scene file of this run" in capsys.readouterr().out
    rep = json.loads((out / "report.json").read_text())
    assert rep["pixels"] > 0.1 * 256 * 256 and rep["saturated_outputs"] == 0
    assert rep["subdivision"]["out_of_range"] > 0
    again = tmp_path / "again"
    assert main(["run", str(out / "scene.toml"), "--out", str(again), "-q"]) == 0
    assert (again / "pixels.npz").read_bytes() == (out / "pixels.npz").read_bytes()
    # a missing OBJ: one line, nothing written
    assert main(["run", str(tmp_path / "nope.obj"), "--out", str(tmp_path / "bad")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"arcshade: error: {tmp_path / 'nope.obj'}: cannot read (no such file)"]
    assert not (tmp_path / "bad").exists()


_CUBE_NO_VN = "\n".join([
    "v 0 0 0", "v 1 0 0", "v 1 1 0", "v 0 1 0", "v 0 0 1", "v 1 0 1", "v 1 1 1", "v 0 1 1",
    "f 1 4 3 2", "f 5 6 7 8", "f 1 2 6 5", "f 2 3 7 6", "f 3 4 8 7", "f 4 1 5 8"]) + "\n"


def _corner_normals(tmp_path, text, **kw):
    p = tmp_path / "m.obj"
    p.write_text(text)
    mesh = load_obj(p, **kw)
    return mesh.normals[mesh.face_normals], mesh


def test_obj_normals_keep_a_cad_part_s_hard_edges(tmp_path):
    """No ``vn``: at the default crease angle (60 degrees) a cube's faces,
    90 degrees apart, do not smooth into each other: every corner takes its
    own face's normal."""
    n, mesh = _corner_normals(tmp_path, _CUBE_NO_VN)
    p = mesh.positions[mesh.faces]
    face = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    face /= np.linalg.norm(face, axis=1, keepdims=True)
    np.testing.assert_allclose(n, np.broadcast_to(face[:, None], n.shape), atol=1e-12)


def test_obj_normals_are_angle_weighted_across_a_crease_wider_than_the_edges(tmp_path):
    """Above 90 degrees of crease the cube is smooth: each corner averages
    its three faces, each weighted by its angle at the vertex, 90 degrees
    for every face however its quad is cut into triangles (45 + 45 on one
    side of the diagonal, 90 on the other), so the corner normals point
    exactly along the cube's diagonals."""
    n, mesh = _corner_normals(tmp_path, _CUBE_NO_VN, crease_deg=100.0)
    want = mesh.positions[mesh.faces] - 0.5
    want /= np.linalg.norm(want, axis=-1, keepdims=True)
    np.testing.assert_allclose(n, want, atol=1e-12)


def test_obj_smoothing_groups_are_respected(tmp_path):
    """An octahedron (faces 70.5 degrees apart, under a crease of 80):
    ``s 1`` smooths its faces into each other, ``s off`` keeps each flat,
    and two groups smooth within themselves only."""
    verts = ["v 1 0 0", "v -1 0 0", "v 0 1 0", "v 0 -1 0", "v 0 0 1", "v 0 0 -1"]
    top = ["f 1 3 5", "f 3 2 5", "f 2 4 5", "f 4 1 5"]
    bottom = ["f 3 1 6", "f 2 3 6", "f 4 2 6", "f 1 4 6"]

    def normals(*blocks):
        text = "\n".join(verts + [line for b in blocks for line in b]) + "\n"
        return _corner_normals(tmp_path, text, crease_deg=80.0)

    smooth, mesh = normals(["s 1"], top, bottom)
    want = mesh.positions[mesh.faces]  # the vertices are unit: the sphere's normals
    np.testing.assert_allclose(smooth, want, atol=1e-12)
    flat, _ = normals(["s off"], top, bottom)
    assert np.allclose(flat, flat[:, :1]) and not np.allclose(flat, want)
    split, _ = normals(["s 1"], top, ["s 2"], bottom)
    # the equator's vertices average only their own half's faces
    assert np.allclose(split[:4, 2], [0, 0, 1]) and abs(split[0, 0, 2]) > 0.3


@pytest.mark.parametrize("text, message", [
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\ns smooth\nf 1 2 3\n",
     'line 4: s: expected a smoothing group number or off, got "smooth"'),
])
def test_bad_smoothing_groups(tmp_path, text, message):
    refused(tmp_path, '[mesh]\nobj = "m.obj"\n', message, obj_text=text)


def test_crease_deg_is_checked_and_only_for_an_obj(tmp_path):
    refused(tmp_path, '[mesh]\nbuiltin = "sphere"\ncrease_deg = 30\n',
            "mesh.crease_deg: applies to an OBJ file's faces without normals")
    (tmp_path / "m.obj").write_text(_CUBE_NO_VN)
    refused(tmp_path, '[mesh]\nobj = "m.obj"\ncrease_deg = 200\n',
            "mesh.crease_deg: 200 is outside [0.0, 180.0]")


def test_an_obj_with_a_face_of_no_area_renders(tmp_path):
    """A face with a repeated vertex has no normal of its own and covers no
    pixel: the mesh renders, the face dropped as degenerate."""
    (tmp_path / "m.obj").write_text(_CUBE_NO_VN + "f 1 1 2\n")
    (tmp_path / "s.toml").write_text('[mesh]\nobj = "m.obj"\nfit = true\n'
                                     "rotate_deg = [30, 40, 0]\n")
    out = tmp_path / "o"
    assert main(["run", str(tmp_path / "s.toml"), "--out", str(out), "-q"]) == 0
    rep = json.loads((out / "report.json").read_text())
    assert rep["front_end"]["degenerate"] == 1 and rep["pixels"] > 0


@pytest.mark.parametrize("count_below", [16, 0], ids=["counted", "sorted"])
@pytest.mark.parametrize("with_depth", [True, False])
def test_the_depth_test_matches_a_pixel_by_pixel_reference(with_depth, count_below,
                                                           monkeypatch):
    """Against a loop over the pixels: at each position the nearest pixel
    wins (ties: the earlier pixel in the stream); without depths the last
    one drawn wins."""
    scene = _two_squares(True)
    frame = frame_of(scene)
    import arcshade.model.visibility as visibility
    from arcshade.model.config import PipelineConfig
    from arcshade.model.visibility import pixel_depth

    monkeypatch.setattr(visibility, "COUNT_BELOW", count_below)
    interp = golden(frame, PipelineConfig()).interp
    depth = scene.depth if with_depth else None
    vis = visible(frame, depth, interp.row, interp.x)
    y = frame.raster.y[interp.row]
    z = pixel_depth(frame, scene.depth, interp.row, interp.x)
    best: dict = {}
    for i, pos in enumerate(zip(y.tolist(), interp.x.tolist(), strict=True)):
        key = (z[i], i) if with_depth else (-i,)
        if pos not in best or key < best[pos][0]:
            best[pos] = (key, i)
    want = np.zeros(vis.size, dtype=bool)
    want[[i for _, i in best.values()]] = True
    np.testing.assert_array_equal(vis, want)
