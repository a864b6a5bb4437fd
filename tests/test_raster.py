"""Tests of :mod:`arcshade.model.raster`: coverage, watertightness, clipping
and stream order, against an independent brute-force reference.

The reference (:func:`ref_mask`) is written from the rule in the module
docstring only: a pixel is covered when its centre ``(x + 1/2, y + 1/2)`` is
strictly inside the triangle, or on an edge that is a *top* edge (horizontal,
inside below it; ``y`` grows downwards) or a *left* edge (inside to its right).
Read per edge, as a watertight rule must be: for each of the three edges the
centre is strictly on the inside of the edge's line, or on the line and the
edge is top or left. The reference works in doubled coordinates so that the
centre is exact for any ``subpixel_bits`` and decides "which side" by the sign
relative to the opposite vertex, so it needs no orientation convention.

A fact used for the mesh tests: that rule is the same as sampling at the
centre moved by an infinitesimal ``(eps, eps**2)``: for an edge ``a -> b`` of a
triangle oriented so the inside is positive, ``E(p + (eps, eps**2)) =
-dy*eps + dx*eps**2 > 0`` exactly when ``dy < 0`` (inside to the right) or
``dy == 0, dx > 0`` (horizontal, inside below). So on any mesh tiling a
region, each centre is covered exactly as often as the moved point lies in the
region: once or never.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
from arcshade.model.raster import centre, first_row, last_row, rasterise
from hypothesis import given, settings
from hypothesis import strategies as st

SUB = 4
ONE = 1 << SUB
HALF = ONE // 2
SETTINGS = settings(deadline=None, database=None)


# --------------------------------------------------------------------------
# independent reference


def _cross(o, d, px, py):
    """z of (d - o) x (p - o), Python ints or numpy arrays."""
    return (d[0] - o[0]) * (py - o[1]) - (d[1] - o[1]) * (px - o[0])


def _owns(p, q, r) -> bool:
    """Whether edge ``p-q`` (opposite vertex ``r``) is a top or a left edge."""
    if p[1] == q[1]:
        return r[1] > p[1]  # horizontal: top when the inside (r) is below
    # otherwise left when the inside is to its right: r is right of the edge's
    # line at r's height
    x_line = p[0] + Fraction((r[1] - p[1]) * (q[0] - p[0]), q[1] - p[1])
    return r[0] > x_line


def centre_grid(width, height, sub):
    """Pixel centres in doubled coordinates (units of 2**-(sub+1) pixel)."""
    xs = (2 * np.arange(width, dtype=np.int64) + 1) << sub
    ys = (2 * np.arange(height, dtype=np.int64) + 1) << sub
    return np.meshgrid(xs, ys)  # (height, width) each


def ref_mask(tri, width, height, sub=SUB) -> np.ndarray:
    """``(height, width)`` bool: pixels the docstring rule says ``tri`` covers."""
    pts = [(2 * int(x), 2 * int(y)) for x, y in np.asarray(tri)]
    px, py = centre_grid(width, height, sub)
    inside = np.ones(px.shape, dtype=bool)
    for i in range(3):
        p, q, r = pts[i], pts[(i + 1) % 3], pts[(i + 2) % 3]
        side_r = _cross(p, q, *r)
        if side_r == 0:
            return np.zeros(px.shape, dtype=bool)  # zero area
        side = _cross(p, q, px, py)
        inside &= (np.sign(side) == np.sign(side_r)) | ((side == 0) & _owns(p, q, r))
    return inside


def ref_convex_mask(poly, width, height, sub=SUB) -> np.ndarray:
    """The same rule for a convex polygon (vertices in order, no three
    collinear): each edge's inside is the side of the polygon's centroid."""
    pts = [(2 * int(x), 2 * int(y)) for x, y in poly]
    n = len(pts)
    px, py = centre_grid(width, height, sub)
    inside = np.ones(px.shape, dtype=bool)
    for i in range(n):
        p, q = pts[i], pts[(i + 1) % n]
        r = pts[(i + 2) % n]  # any other vertex is strictly on the inside
        side_r = _cross(p, q, *r)
        side = _cross(p, q, px, py)
        inside &= (np.sign(side) == np.sign(side_r)) | ((side == 0) & _owns(p, q, r))
    return inside


def masks_of(raster, ntri) -> np.ndarray:
    """``(T, height, width)`` counts of each triangle's emitted pixels."""
    row, x = raster.pixels()
    m = np.zeros((ntri, raster.height, raster.width), dtype=np.int64)
    np.add.at(m, (raster.tri[row], raster.y[row], x), 1)
    return m


def stream(raster):
    row, x = raster.pixels()
    return list(zip(raster.tri[row].tolist(), raster.y[row].tolist(), x.tolist(), strict=True))


def assert_raster_sane(r, ntri):
    assert r.rows_per_tri.shape == (ntri,)
    assert r.tri.size == int(r.rows_per_tri.sum())
    assert np.all((r.x0 >= 0) & (r.x0 <= r.width) & (r.x1 >= r.x0) & (r.x1 <= r.width))
    vis = r.visible > 0
    assert np.all((r.y[vis] >= 0) & (r.y[vis] < r.height))
    assert np.all(r.y < r.height)


# --------------------------------------------------------------------------
# hand-computed examples


def test_hand_example_right_triangle():
    # (0,0) (3,0) (0,3) pixels: the hypotenuse x + y = 3 is a right edge (inside to
    # its left), so centres on it are out: row 0 -> x 0, 1; row 1 -> x 0
    tri = np.array([[[0, 0], [48, 0], [0, 48]]])
    r = rasterise(tri, 4, 4)
    assert stream(r) == [(0, 0, 0), (0, 0, 1), (0, 1, 0)]


def test_hand_example_edges_through_centres():
    # top edge y = 1/2 and left edge x = 1/2 run through pixel centres; the
    # hypotenuse cx + cy = 48 as well. (8,8) is on top+left: in. (24,8) top: in.
    # (40,8) on the hypotenuse: out. (8,24) left: in. (24,24), (8,40) hypotenuse.
    tri = np.array([[[8, 8], [40, 8], [8, 40]]])
    for order in ([0, 1, 2], [0, 2, 1], [2, 1, 0]):
        r = rasterise(tri[:, order], 4, 4)
        assert stream(r) == [(0, 0, 0), (0, 0, 1), (0, 1, 0)]
    # the mirrored triangle: x = 40 is now a right edge and y = 40 a bottom edge
    # (centres on them out), cx + cy = 48 a left edge (in). No centre is strictly
    # inside; (24,24) is on the left edge only: the one pixel (1, 1).
    mirror = np.array([[[40, 8], [40, 40], [8, 40]]])
    r = rasterise(mirror, 4, 4)
    assert stream(r) == [(0, 1, 1)]


# --------------------------------------------------------------------------
# brute-force comparison


def coord(lo, hi, sub=SUB):
    one, half = 1 << sub, (1 << sub) >> 1
    return st.one_of(
        st.integers(lo, hi),
        st.integers(lo >> sub, hi >> sub).map(lambda k: k * one + half),  # pixel centre
        st.integers(lo >> sub, hi >> sub).map(lambda k: k * one),  # pixel corner line
    )


@st.composite
def triangle_list(draw, width=12, height=10, sub=SUB, margin=2, max_tris=6):
    lo, hi = -(margin << sub), (width + margin) << sub
    lo_y, hi_y = -(margin << sub), (height + margin) << sub
    n = draw(st.integers(1, max_tris))
    tris = []
    for _ in range(n):
        xs = draw(st.lists(coord(lo, hi, sub), min_size=3, max_size=3))
        ys = draw(st.lists(coord(lo_y, hi_y, sub), min_size=3, max_size=3))
        # sometimes share a coordinate: horizontal / vertical edges
        if draw(st.booleans()):
            ys[1] = ys[0]
        if draw(st.booleans()):
            xs[2] = xs[draw(st.integers(0, 1))]
        tris.append(list(zip(xs, ys, strict=True)))
    return np.array(tris, dtype=np.int64)


def check_against_reference(tris, width, height, sub):
    r = rasterise(tris, width, height, subpixel_bits=sub)
    assert_raster_sane(r, len(tris))
    m = masks_of(r, len(tris))
    for t, tri in enumerate(tris):
        want = ref_mask(tri, width, height, sub)
        assert np.array_equal(m[t], want.astype(np.int64)), (t, tri.tolist())
    assert np.array_equal(r.coverage(), m.sum(axis=0))


@SETTINGS
@given(triangle_list())
def test_matches_brute_force_reference(tris):
    check_against_reference(tris, 12, 10, SUB)


@pytest.mark.parametrize("sub", [1, 2, 3, 5, 8])
@settings(deadline=None, database=None)
@given(data=st.data())
def test_matches_brute_force_other_subpixel_bits(sub, data):
    tris = data.draw(triangle_list(width=9, height=7, sub=sub))
    check_against_reference(tris, 9, 7, sub)


def test_subpixel_bits_zero_is_refused():
    # pixel centres (x + 1/2) must lie on the coordinate grid: with no
    # subpixel bit they do not, so the raster refuses rather than sample
    # pixel corners
    tri = np.array([[[0, 0], [4, 0], [0, 1]]])
    with pytest.raises(ValueError, match="subpixel_bits"):
        rasterise(tri, 8, 8, subpixel_bits=0)


@pytest.mark.parametrize("sub", [1, 2, 4, 7])
def test_centre_is_index_plus_half_and_its_own_row(sub):
    # in doubled coordinates the centre of index i is exactly 2 i + 1; and a
    # row's centre is both the first and the last row centre at that y
    i = np.arange(-40, 41)
    c = centre(i, sub)
    assert np.array_equal(2 * c, (2 * i + 1) << sub)
    assert np.array_equal(first_row(c, sub), i)
    assert np.array_equal(last_row(c, sub), i)
    # one coordinate step past the centre moves the first row on, not the last
    assert np.array_equal(first_row(c + 1, sub), i + 1)
    assert np.array_equal(last_row(c - 1, sub), i - 1)


def test_matches_brute_force_seeded_bulk():
    rng = np.random.default_rng(20240611)
    w, h = 16, 12
    for _ in range(10):
        n = 40
        centre = rng.integers(-ONE, (w + 1) * ONE, size=(n, 1, 2))
        size = rng.integers(1, 6 * ONE, size=(n, 1, 1))
        tris = centre + np.rint(rng.uniform(-1, 1, size=(n, 3, 2)) * size).astype(np.int64)
        # snap a third of all coordinates to pixel centres
        snap = rng.random(size=tris.shape) < 0.33
        tris = np.where(snap, (tris >> SUB) * ONE + HALF, tris)
        check_against_reference(tris, w, h, SUB)


# --------------------------------------------------------------------------
# windings and degenerate triangles


@SETTINGS
@given(triangle_list(max_tris=8))
def test_both_windings_give_the_same_pixels(tris):
    base = stream(rasterise(tris, 12, 10))
    for order in ([0, 2, 1], [1, 0, 2], [2, 1, 0], [1, 2, 0], [2, 0, 1]):
        assert stream(rasterise(tris[:, order], 12, 10)) == base


def test_degenerate_triangles_cover_nothing():
    degenerate = [
        [[0, 0], [0, 0], [0, 0]],  # a point
        [[HALF, HALF], [HALF, HALF], [HALF, HALF]],  # a point on a pixel centre
        [[10, 20], [10, 20], [90, 70]],  # repeated vertex
        [[90, 70], [10, 20], [90, 70]],
        [[0, HALF], [5 * ONE, HALF], [9 * ONE, HALF]],  # horizontal, through centres
        [[HALF, 0], [HALF, 9 * ONE], [HALF, 3 * ONE]],  # vertical, through centres
        [[HALF, HALF], [3 * ONE + HALF, 3 * ONE + HALF], [6 * ONE + HALF, 6 * ONE + HALF]],
        [[3, 7], [3 + 5 * 11, 7 + 3 * 11], [3 - 5 * 4, 7 - 3 * 4]],  # collinear, slope 3/5
        [[-40, -40], [200, 200], [40, 40]],  # collinear, across the screen
    ]
    tris = np.array(degenerate, dtype=np.int64)
    r = rasterise(tris, 12, 10)
    assert r.pixel_count == 0
    assert not r.coverage().any()
    assert r.pixels()[0].size == 0
    # between ordinary triangles they change nothing for the others
    good = np.array([[[0, 0], [100, 0], [0, 100]], [[150, 150], [20, 150], [150, 20]]])
    mixed = np.concatenate([tris[:3], good[:1], tris[3:], good[1:]])
    rm = rasterise(mixed, 12, 10)
    m = masks_of(rm, len(mixed))
    assert np.array_equal(m[3], ref_mask(good[0], 12, 10).astype(np.int64))
    assert np.array_equal(m[-1], ref_mask(good[1], 12, 10).astype(np.int64))
    assert m[[0, 1, 2, 4, 5, 6, 7, 8, 9]].sum() == 0


# --------------------------------------------------------------------------
# clipping


@SETTINGS
@given(triangle_list(width=10, height=8, margin=6, max_tris=5))
def test_clipping_matches_shifted_larger_screen(tris):
    w, h, s = 10, 8, 7  # shift by 7 whole pixels: every vertex is >= 0 on the big screen
    small = masks_of(rasterise(tris, w, h), len(tris))
    shifted = tris + s * ONE  # integer-pixel shift: identical subpixel geometry
    assert shifted.min() >= 0
    big = masks_of(rasterise(shifted, w + 2 * s, h + 2 * s), len(tris))
    assert big.max(initial=0) <= 1
    assert np.array_equal(small, big[:, s:s + h, s:s + w])


def test_partly_off_screen_on_every_side():
    w, h, s = 10, 8, 6
    tris = np.array([
        [[-3 * ONE, -2 * ONE + 5], [8 * ONE, 2 * ONE], [2 * ONE + 3, 7 * ONE]],  # off top-left
        [[4 * ONE, -5 * ONE], [15 * ONE + 7, 3 * ONE], [6 * ONE, 12 * ONE]],  # off top/right/bottom
        [[-4 * ONE, 9 * ONE], [12 * ONE, 10 * ONE + HALF], [5 * ONE + HALF, HALF]],  # bottom
        [[-5 * ONE, -5 * ONE], [25 * ONE, -5 * ONE], [-5 * ONE, 25 * ONE]],  # the whole screen
    ])
    r = rasterise(tris, w, h)
    assert_raster_sane(r, len(tris))
    small = masks_of(r, len(tris))
    # a screen holding every triangle whole (coordinates up to 31 pixels after the shift)
    big = masks_of(rasterise(tris + s * ONE, w + 2 * s + 20, h + 2 * s + 20), len(tris))
    assert np.array_equal(small, big[:, s:s + h, s:s + w])
    for t in range(len(tris)):
        assert small[t].any()
        assert big[t].sum() > small[t].sum()  # some of each triangle is off screen
    assert small[3].all()  # the big one covers the whole screen


def test_wholly_off_screen_covers_nothing():
    w, h = 10, 8
    tris = np.array([
        [[-5 * ONE, 0], [-1, 4 * ONE], [-3 * ONE, 8 * ONE]],  # left (centres x >= 8)
        [[0, -5 * ONE], [9 * ONE, -1], [4 * ONE, -7 * ONE]],  # above
        [[w * ONE, 0], [(w + 5) * ONE, 4 * ONE], [w * ONE + HALF - 1, 7 * ONE]],  # right
        [[0, h * ONE], [9 * ONE, (h + 4) * ONE], [3 * ONE, h * ONE + 1]],  # below
        [[-9 * ONE, -9 * ONE], [-1, -9 * ONE], [-9 * ONE, -1]],  # above-left
        # just outside: the last centres are at x = w*16 - 8, and this triangle's
        # leftmost point is at x = w*16 - 7 (on the screen's bottom line)
        [[w * ONE - HALF + 1, h * ONE], [w * ONE + 40, h * ONE - 40],
         [w * ONE + 40, h * ONE + 40]],
    ])
    r = rasterise(tris, w, h)
    assert_raster_sane(r, len(tris))
    assert r.pixel_count == 0
    assert not r.coverage().any()
    # on a screen big enough to hold them, each does cover something
    s = 10
    big = masks_of(rasterise(tris + s * ONE, w + 2 * s, h + 2 * s), len(tris))
    assert all(big[t].any() for t in range(len(tris)))


# --------------------------------------------------------------------------
# watertight meshes


def jittered_grid_mesh(rng):
    """A mesh tiling the rectangle [X0, X1] x [Y0, Y1] (subpixel units).

    Returns (tris, (X0, X1, Y0, Y1), width, height). Lattice points are jittered;
    the boundary ones only along the boundary, so the union stays exactly the
    rectangle. Half the meshes put the lattice on pixel centres and jitter by
    whole pixels or zero, so that vertices sit on pixel centres and many edges
    are horizontal or vertical (a zero jitter shared by neighbours).
    """
    aligned = rng.random() < 0.5
    nx, ny = rng.integers(2, 7), rng.integers(2, 6)
    if aligned:
        cell = 3 * ONE
        x0 = int(rng.integers(0, 3)) * ONE + HALF
        y0 = int(rng.integers(0, 3)) * ONE + HALF
        jit = rng.choice(np.array([-ONE // 2, 0, 0, 0, ONE // 2]), size=(ny + 1, nx + 1, 2))
    else:
        cell = int(rng.integers(40, 57))
        x0, y0 = int(rng.integers(0, 3 * ONE)), int(rng.integers(0, 3 * ONE))
        jit = rng.integers(-8, 9, size=(ny + 1, nx + 1, 2))
        jit[rng.random(size=jit.shape) < 0.3] = 0
    gx = x0 + cell * np.arange(nx + 1)
    gy = y0 + cell * np.arange(ny + 1)
    pts = np.stack(np.meshgrid(gx, gy), axis=-1).astype(np.int64)  # (ny+1, nx+1, 2)
    jit[:, 0, 0] = jit[:, -1, 0] = 0  # left / right boundary: x fixed
    jit[0, :, 1] = jit[-1, :, 1] = 0  # top / bottom boundary: y fixed
    pts = pts + jit
    tris = []
    for j in range(ny):
        for i in range(nx):
            p00, p10, p01, p11 = pts[j, i], pts[j, i + 1], pts[j + 1, i], pts[j + 1, i + 1]
            if rng.random() < 0.5:
                tris += [[p00, p10, p11], [p00, p11, p01]]
            else:
                tris += [[p00, p10, p01], [p10, p11, p01]]
    tris = np.array(tris, dtype=np.int64)
    # every cell's two triangles are positively oriented (y down) as built: with
    # the boundary fixed, that makes the mesh a tiling (no fold, no overlap)
    assert np.all(signed_area2(tris) > 0)
    # random input order, vertex rotation and winding
    tris = tris[rng.permutation(len(tris))]
    for t in range(len(tris)):
        tris[t] = tris[t][rng.permutation(3)]
    bounds = (int(gx[0]), int(gx[-1]), int(gy[0]), int(gy[-1]))
    # the screen: sometimes smaller than the rectangle (clipped), sometimes larger
    width = int(rng.integers(max(1, bounds[1] // ONE - 2), bounds[1] // ONE + 4))
    height = int(rng.integers(max(1, bounds[3] // ONE - 2), bounds[3] // ONE + 4))
    return tris, bounds, width, height


def signed_area2(tris):
    a, b, c = tris[:, 0], tris[:, 1], tris[:, 2]
    return (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])


def expected_rectangle_coverage(bounds, width, height):
    """Centre (cx, cy) moved by (eps, eps**2) lies in [X0, X1] x [Y0, Y1] exactly
    when X0 <= cx < X1 and Y0 <= cy < Y1: every centre strictly inside is covered
    once, so is every centre on the left or top side (top-left corner included),
    and none on the right or bottom side or outside."""
    x0, x1, y0, y1 = bounds
    cx = ONE * np.arange(width) + HALF
    cy = ONE * np.arange(height) + HALF
    inx = (x0 <= cx) & (cx < x1)
    iny = (y0 <= cy) & (cy < y1)
    return (iny[:, None] & inx[None, :]).astype(np.int64)


@pytest.mark.parametrize("seed", range(40))
def test_jittered_grid_mesh_is_watertight(seed):
    rng = np.random.default_rng(seed)
    tris, bounds, width, height = jittered_grid_mesh(rng)
    # precondition (the orientation is checked in the generator): a tiling, so
    # the triangles' areas add up to the rectangle's
    area = np.abs(signed_area2(tris))
    assert np.all(area > 0)
    x0, x1, y0, y1 = bounds
    assert area.sum() == 2 * (x1 - x0) * (y1 - y0)
    r = rasterise(tris, width, height)
    assert_raster_sane(r, len(tris))
    cov = r.coverage()
    want = expected_rectangle_coverage(bounds, width, height)
    assert np.array_equal(cov, want)
    # the weaker statement of the brief, explicitly: exactly 1 strictly inside,
    # 0 strictly outside
    cx = ONE * np.arange(width) + HALF
    cy = ONE * np.arange(height) + HALF
    strict_in = ((y0 < cy) & (cy < y1))[:, None] & ((x0 < cx) & (cx < x1))[None, :]
    strict_out = ((cy < y0) | (cy > y1))[:, None] | ((cx < x0) | (cx > x1))[None, :]
    assert np.all(cov[strict_in] == 1)
    assert np.all(cov[strict_out] == 0)
    # and each triangle agrees with the reference
    m = masks_of(r, len(tris))
    for t in range(len(tris)):
        assert np.array_equal(m[t], ref_mask(tris[t], width, height).astype(np.int64))


def test_grid_mesh_exercises_the_special_cases():
    """The mesh generator does produce vertices on pixel centres, horizontal and
    vertical interior edges, and centres on the rectangle's sides."""
    on_centre = horizontal = vertical = side = 0
    for seed in range(40):
        tris, (x0, x1, y0, y1), _, _ = jittered_grid_mesh(np.random.default_rng(seed))
        v = tris.reshape(-1, 2)
        on_centre += int(np.sum((v[:, 0] % ONE == HALF) & (v[:, 1] % ONE == HALF)))
        for e in range(3):
            a, b = tris[:, e], tris[:, (e + 1) % 3]
            interior = (a[:, 0] > x0) & (a[:, 0] < x1) & (a[:, 1] > y0) & (a[:, 1] < y1)
            horizontal += int(np.sum(interior & (a[:, 1] == b[:, 1])))
            vertical += int(np.sum(interior & (a[:, 0] == b[:, 0])))
        side += int(x0 % ONE == HALF) + int(y0 % ONE == HALF)
    assert min(on_centre, horizontal, vertical, side) > 0


def fan(centre, ring):
    n = len(ring)
    return np.array([[centre, ring[i], ring[(i + 1) % n]] for i in range(n)], dtype=np.int64)


@pytest.mark.parametrize("seed", range(30))
def test_fan_around_a_pixel_centre_rectangle(seed):
    """Triangles fanned around a vertex exactly on a pixel centre, out to the
    boundary of a rectangle: every pixel of the rectangle covered exactly once."""
    rng = np.random.default_rng(1000 + seed)
    w, h = 14, 12
    c = (int(rng.integers(3, w - 3)) * ONE + HALF, int(rng.integers(3, h - 3)) * ONE + HALF)
    if rng.random() < 0.5:  # rectangle sides on pixel centres
        x0, y0 = (int(rng.integers(0, 2)) * ONE + HALF for _ in range(2))
        x1 = int(rng.integers(w - 2, w + 2)) * ONE + HALF
        y1 = int(rng.integers(h - 2, h + 2)) * ONE + HALF
    else:
        x0, y0 = int(rng.integers(0, c[0] - ONE)), int(rng.integers(0, c[1] - ONE))
        x1 = int(rng.integers(c[0] + ONE, (w + 2) * ONE))
        y1 = int(rng.integers(c[1] + ONE, (h + 2) * ONE))

    def along(lo, hi, extra):
        k = int(rng.integers(0, 5))
        pts = set(rng.integers(lo + 1, hi, size=k).tolist()) | set(extra)
        # pixel-centre positions too
        pts |= {p for p in (int(rng.integers(lo, hi)) // ONE * ONE + HALF,) if lo < p < hi}
        return sorted(pts)

    # clockwise in screen space (y down): top L->R, right T->B, bottom R->L, left B->T;
    # the spokes to (cx, y0), (x1, cy), (cx, y1), (x0, cy) are vertical / horizontal
    top = [(x, y0) for x in along(x0, x1, [c[0]])]
    right = [(x1, y) for y in along(y0, y1, [c[1]])]
    bottom = [(x, y1) for x in reversed(along(x0, x1, [c[0]]))]
    left = [(x0, y) for y in reversed(along(y0, y1, [c[1]]))]
    ring = [(x0, y0), *top, (x1, y0), *right, (x1, y1), *bottom, (x0, y1), *left]
    tris = fan(c, ring)
    tris = tris[rng.permutation(len(tris))]
    assert np.all(signed_area2(tris) > 0)
    r = rasterise(tris, w, h)
    cov = r.coverage()
    assert np.array_equal(cov, expected_rectangle_coverage((x0, x1, y0, y1), w, h))
    assert cov[c[1] // ONE, c[0] // ONE] == 1  # the shared vertex's own pixel: once


def convex_hull(points):
    """Andrew's monotone chain; strictly convex, no collinear points kept."""
    pts = sorted(set(points))

    def half(seq):
        out = []
        for p in seq:
            while len(out) >= 2 and _cross(out[-2], out[-1], *p) <= 0:
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(reversed(pts))
    return lower[:-1] + upper[:-1]


@pytest.mark.parametrize("seed", range(30))
def test_fan_around_a_pixel_centre_convex_polygon(seed):
    """A fan of triangles from a pixel-centre vertex to a random convex polygon
    around it covers each pixel as often as the rule says the polygon does --
    once inside, never outside -- and the centre's own pixel exactly once."""
    rng = np.random.default_rng(2000 + seed)
    w, h = 16, 14
    c = (8 * ONE + HALF, 7 * ONE + HALF)
    ang = np.sort(rng.uniform(0, 2 * np.pi, size=int(rng.integers(3, 14))))
    rad = rng.uniform(2 * ONE, 7 * ONE, size=ang.size)
    pts = [(int(c[0] + rr * np.cos(a)), int(c[1] + rr * np.sin(a)))
           for a, rr in zip(ang, rad, strict=True)]
    # points straight left/right/above/below: horizontal and vertical spokes
    pts += [(c[0] + 5 * ONE, c[1]), (c[0] - 4 * ONE, c[1]), (c[0], c[1] - 5 * ONE),
            (c[0], c[1] + 6 * ONE)]
    hull = convex_hull(pts)
    # keep the centre strictly inside
    assert all(_cross(hull[i], hull[(i + 1) % len(hull)], *c) != 0 for i in range(len(hull)))
    tris = fan(c, hull)
    r = rasterise(tris, w, h)
    cov = r.coverage()
    assert np.array_equal(cov, ref_convex_mask(hull, w, h).astype(np.int64))
    assert cov[c[1] // ONE, c[0] // ONE] == 1


# --------------------------------------------------------------------------
# stream order


@SETTINGS
@given(triangle_list(max_tris=8))
def test_pixels_stream_order(tris):
    r = rasterise(tris, 12, 10)
    s = stream(r)
    # triangles in input order, rows top to bottom, x ascending: the stream is
    # strictly increasing in (tri, y, x) ...
    assert all(a < b for a, b in zip(s, s[1:], strict=False))
    # ... and holds exactly each triangle's reference pixels, so it is determined
    for t, tri in enumerate(tris):
        want = ref_mask(tri, 12, 10)
        got = {(y, x) for tt, y, x in s if tt == t}
        assert got == {(int(y), int(x)) for y, x in zip(*np.nonzero(want), strict=True)}
    # the rows: grouped by triangle, consecutive rows within each
    assert np.all(np.diff(r.tri) >= 0)
    same = np.diff(r.tri) == 0
    assert np.all(np.diff(r.y)[same] == 1)
    assert r.pixel_count == len(s)


def test_pixels_order_follows_input_not_screen_position():
    low = [[0, 6 * ONE], [5 * ONE, 6 * ONE], [0, 9 * ONE]]  # lower on screen, first
    high = [[0, 0], [5 * ONE, 0], [0, 3 * ONE]]  # higher on screen, second
    over = [[0, 0], [4 * ONE, 0], [0, 8 * ONE]]  # overlaps both, third
    r = rasterise(np.array([low, high, over]), 8, 10)
    s = stream(r)
    tri_seq = [t for t, _, _ in s]
    assert tri_seq == sorted(tri_seq)
    assert tri_seq[0] == 0 and tri_seq[-1] == 2
    first_high = tri_seq.index(1)
    assert min(y for _, y, _ in s[:first_high]) == 6  # triangle 0's rows come first
    # a pixel covered by two triangles is emitted once for each
    cov = r.coverage()
    assert cov.max() == 2
    assert cov.sum() == len(s)
    # the first triangle, in pixels (0,6) (5,6) (0,9): centre (x+1/2, y+1/2) is
    # inside when 3(x+1/2) + 5(y-6+1/2) < 15 (= 15 is its right edge: out), so
    # row 6: 3x < 11 -> x 0..3; row 7: 3x < 6 -> x 0..1 (x = 2 on the edge); row
    # 8: 3x < 1 -> x = 0
    assert s[:first_high] == ([(0, 6, x) for x in range(4)] + [(0, 7, x) for x in range(2)]
                              + [(0, 8, 0)])
