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
        # parts of triangle t come 4t .. 4t+3; their corners are the parent's
        np.testing.assert_allclose(out.verts[4 * t, 0], scene.verts[t, 0])
        r = parts.raster
        px = [(y, x) for y, a, b in zip(r.y[mine], r.x0[mine], r.x1[mine], strict=True)
              for x in range(a, b)]
        assert len(px) == len(set(px))  # no pixel twice: shared edges are exact
        pr = parent.raster
        sel = pr.tri == t
        want = {(y, x) for y, a, b in zip(pr.y[sel], pr.x0[sel], pr.x1[sel], strict=True)
                for x in range(a, b)}
        # the outer edges' midpoints round to the subpixel grid: a few pixels
        # along them may change hands, no more
        assert len(set(px) ^ want) <= 0.05 * len(want) + 4


def test_narrow_triangles_are_left_alone():
    z = np.array([0.0, 0.0, 1.0])
    scene = ScreenTriangles(16, 16, np.array([[[1, 1], [9, 2], [3, 8]]], dtype=float),
                            np.array([[z, rotated(0, 0.1), rotated(90, 0.1)]]))
    out, counts = subdivide(scene, 0.77, 3)
    assert counts == {"flagged": 0, "added": 0, "levels": 0, "still_below": 0}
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
    assert errs[0][1] <= errs[1][1] <= errs[2][1]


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
