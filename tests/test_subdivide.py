"""Adaptive subdivision in the front end."""

from __future__ import annotations

import json

import numpy as np
import pytest
from arcshade.model.hard_cases import rotated
from arcshade.model.scenes import ScreenTriangles
from arcshade.model.subdivide import cos_psi, subdivide
from arcshade.sim.cli import main

from .conftest import frame_of


def _wide(count=3, spread=0.6):
    rng = np.random.default_rng(4)
    verts = rng.uniform(4, 60, size=(count, 3, 2))
    normals = np.stack([[rotated(0, 0), rotated(30 * i, spread), rotated(30 * i + 100, spread)]
                        for i in range(count)])
    return ScreenTriangles(64, 64, verts, normals, depth=rng.uniform(1, 2, size=(count, 3)))


def test_split_until_the_criterion_holds():
    scene = _wide()
    assert (cos_psi(scene.normals) < 0.77).all()
    out, counts = subdivide(scene, 0.77, depth=6)
    assert counts["flagged"] == 3 and counts["still_below"] == 0
    assert counts["added"] == len(out.verts) - 3 and counts["levels"] >= 1
    assert (cos_psi(out.normals) >= 0.77).all()
    np.testing.assert_allclose(np.linalg.norm(out.normals, axis=-1), 1.0, atol=1e-12)
    # the depth limit is respected, and says what is left
    one, c1 = subdivide(scene, 0.999, depth=1)
    assert c1["levels"] == 1 and len(one.verts) == 12 and c1["still_below"] > 0


def test_parts_stay_in_their_parents_place_and_cover_its_pixels():
    scene = _wide()
    out, _ = subdivide(scene, 0.77, depth=1)
    assert len(out.verts) == 12
    parent = frame_of(scene)
    parts = frame_of(out)
    for t in range(3):
        mine = np.isin(parts.raster.tri, np.arange(4 * t, 4 * t + 4))
        # parts of triangle t come 4t .. 4t+3; their corners are the parent's,
        # on the subpixel grid (where the front end rounds them anyway)
        np.testing.assert_array_equal(out.quantised_verts(4)[4 * t, 0],
                                      scene.quantised_verts(4)[t, 0])
        r = parts.raster
        px = [(y, x) for y, a, b in zip(r.y[mine], r.x0[mine], r.x1[mine], strict=True)
              for x in range(a, b)]
        assert len(px) == len(set(px))  # no pixel twice: shared edges are exact
        pr = parent.raster
        sel = pr.tri == t
        want = {(y, x) for y, a, b in zip(pr.y[sel], pr.x0[sel], pr.x1[sel], strict=True)
                for x in range(a, b)}
        # these triangles share no edge: all three are silhouettes, whose
        # midpoints round to the subpixel grid (half a subpixel at most), so a
        # pixel centre within that of an outer edge may change hands, no other
        for y, x in set(px) ^ want:
            assert _near_an_edge(scene.quantised_verts(4)[t], x, y, 4)


def _near_an_edge(q, x, y, sub):
    """Pixel ``(x, y)``'s centre lies within one subpixel of an edge of the
    grid triangle ``q`` (3, 2)."""
    one = 1 << sub
    p = np.array([x * one + one // 2, y * one + one // 2], dtype=np.float64)
    for a, b in ((0, 1), (1, 2), (2, 0)):
        d = (q[b] - q[a]).astype(np.float64)
        t = np.clip(np.dot(p - q[a], d) / max(np.dot(d, d), 1e-300), 0.0, 1.0)
        if np.linalg.norm(p - (q[a] + t * d)) <= 1.0:
            return True
    return False


def _coverage(scene, sub=4):
    """How many times each pixel is covered: ``{(y, x): count}``."""
    r = frame_of(scene, sub).raster
    cover = {}
    for y, a, b in zip(r.y.tolist(), r.x0.tolist(), r.x1.tolist(), strict=True):
        for x in range(a, b):
            cover[(y, x)] = cover.get((y, x), 0) + 1
    return cover


@pytest.mark.parametrize("below, depth", [(0.984, 1), (0.987, 1), (0.998, 2)])
def test_a_closed_mesh_stays_watertight(below, depth):
    """The default scene's sphere (its front faces, which tile its disc):
    after splitting some of its triangles (its cos psi run from 0.983 to
    0.991: a tenth, a half, then all and some of their parts again) and,
    where they meet them, the neighbours' shared edges, every pixel is
    covered once, as before, and no pixel changes hands but along the
    silhouette."""
    from arcshade.model.scene_file import default_scene

    scene = default_scene()
    before = _coverage(scene)
    assert set(before.values()) == {1}
    out, counts = subdivide(scene, below, depth)
    assert counts["flagged"] == np.count_nonzero(cos_psi(scene.normals) < below) > 0
    assert counts["levels"] == depth
    after = _coverage(out)
    assert set(after.values()) == {1}  # nothing doubled along a new edge
    changed = set(before) ^ set(after)
    # what changed hands lies on the silhouette: beside a pixel the disc
    # does not cover
    for y, x in changed:
        assert any((y + dy, x + dx) not in before for dy in (-1, 0, 1) for dx in (-1, 0, 1))
    assert len(changed) < 0.01 * len(before)


def test_normals_beyond_the_pipelines_range_are_split_into_it():
    """Vertex normals up to 179 degrees apart: split, whatever the depth
    limit, until every part is within 90 degrees; the parts tile the parent."""
    z = np.array([0.0, 0.0, 1.0])
    for deg in (90.5, 120.0, 178.9):
        a = np.radians(deg)
        n = np.array([[z, [np.sin(a), 0.0, np.cos(a)], rotated(90, 0.4)]])
        scene = ScreenTriangles(64, 64, np.array([[[2.0, 3.0], [61.0, 9.0], [20.0, 60.0]]]), n)
        out, counts = subdivide(scene, 0.77, depth=0)
        assert counts["out_of_range"] == counts["flagged"] == 1 and counts["levels"] >= 1
        assert cos_psi(out.normals).min() >= -1e-12, deg
        assert counts["still_below"] == np.count_nonzero(cos_psi(out.normals) < 0.77)
        before, after = _coverage(scene), _coverage(out)
        assert set(after.values()) == {1}
        for y, x in set(before) ^ set(after):
            assert _near_an_edge(scene.quantised_verts(4)[0], x, y, 4)


def test_narrow_triangles_are_left_alone():
    z = np.array([0.0, 0.0, 1.0])
    scene = ScreenTriangles(16, 16, np.array([[[1, 1], [9, 2], [3, 8]]], dtype=float),
                            np.array([[z, rotated(0, 0.1), rotated(90, 0.1)]]))
    out, counts = subdivide(scene, 0.77, 3)
    assert counts == {"flagged": 0, "added": 0, "levels": 0, "still_below": 0,
                      "out_of_range": 0}
    np.testing.assert_array_equal(out.verts, scene.verts)


@pytest.mark.parametrize("depth", [0, 3])
def test_the_report_counts_the_split_and_the_cycles_include_it(tmp_path, depth):
    f = tmp_path / "s.toml"
    f.write_text('[mesh]\nbuiltin = "icosahedron"\n[camera]\nwidth = 96\nheight = 96\n'
                 f'[pipeline.method]\nsubdivide_depth = {depth}\n')
    out = tmp_path / "o"
    assert main(["run", str(f), "--out", str(out), "-q"]) == 0
    rep = json.loads((out / "report.json").read_text())
    kept = rep["front_end"]["kept"]
    if depth == 0:
        assert rep["subdivision"]["added"] == 0 and rep["subdivision_flagged"] == kept
    else:
        assert rep["subdivision"]["flagged"] == kept and rep["subdivision"]["still_below"] == 0
        assert rep["triangles"] == 4 * kept and rep["subdivision_flagged"] == 0


def test_subdivision_cuts_the_error_of_a_low_poly_mesh(tmp_path):
    errs = []
    for depth in (0, 1, 2):
        f = tmp_path / f"s{depth}.toml"
        f.write_text('[mesh]\nbuiltin = "icosahedron"\n[camera]\nwidth = 96\nheight = 96\n'
                     f'[pipeline.method]\nsubdivide_depth = {depth}\nsubdivide_below = 0.99\n')
        out = tmp_path / f"o{depth}"
        assert main(["run", str(f), "--out", str(out), "-q"]) == 0
        rep = json.loads((out / "report.json").read_text())
        errs.append((rep["error"]["total"]["max_deg"], rep["cycles"]["total"]))
    # each level roughly halves psi, so the cubic error falls by about 8
    assert errs[0][0] > 4 * errs[1][0] > 16 * errs[2][0]
    # the parts' setup overlaps the pixels of the triangles before them: a
    # pixel-bound stream pays for subdivision only where setup is exposed
    # (a few cycles either way: the silhouette's midpoints move its pixels)
    assert errs[2][1] <= 1.1 * errs[0][1]


@pytest.mark.parametrize("cos_psi_value, flagged", [(0.765, 1), (0.775, 0)])
def test_the_default_criterion_is_the_papers_cos_psi_below_077(cos_psi_value, flagged,
                                                               tmp_path):
    """A run in the default configuration subdivides a triangle whose
    vertex normals have ``cos psi`` just below the seed's threshold of 0.77,
    and leaves one just above it alone."""
    psi = float(np.arccos(cos_psi_value))
    f = tmp_path / "t.json"
    f.write_text(json.dumps({"width": 32, "height": 32, "triangles": [
        {"v": [[2, 2], [29, 4], [6, 28]],
         "n": [rotated(0, 0).tolist(), rotated(0, psi).tolist(),
               rotated(30, psi / 2).tolist()]}]}))
    out = tmp_path / "o"
    assert main(["run", "--triangles", str(f), "--out", str(out), "-q"]) == 0
    rep = json.loads((out / "report.json").read_text())
    assert rep["subdivision"]["flagged"] == flagged
    assert (rep["subdivision"]["added"] > 0) == bool(flagged)
