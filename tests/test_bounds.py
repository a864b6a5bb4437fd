"""Tests of the closed-form error bounds in :mod:`arcshade.model.bounds`."""

from __future__ import annotations

import numpy as np
import pytest
from arcshade.model import bounds
from scipy.optimize import differential_evolution
from scipy.spatial import geometric_slerp

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


# --------------------------------------------------------------------------
# Delta and the cosine bound


def test_delta_published_values():
    assert bounds.delta_deg(30.0) == pytest.approx(0.532, abs=0.001)
    assert bounds.delta_deg(39.0) == pytest.approx(1.199, abs=0.01)
    assert bounds.delta_deg(60.0) == pytest.approx(4.78, abs=0.01)
    # radians and degrees agree
    assert np.degrees(bounds.delta_rad(np.radians(30.0))) == pytest.approx(
        float(bounds.delta_deg(30.0)), rel=1e-14
    )


def test_delta_is_vectorised():
    psi = np.radians(np.array([[10.0, 20.0], [30.0, 40.0]]))
    out = bounds.delta_rad(psi)
    assert out.shape == (2, 2) and out.dtype == np.float64
    assert out[1, 0] == pytest.approx(float(bounds.delta_rad(psi[1, 0])))


def test_delta_monotone_and_vanishing():
    psi = np.linspace(1e-4, np.radians(90.0), 20001)[:-1]
    d = bounds.delta_rad(psi)
    assert np.all(np.diff(d) > 0)
    assert float(bounds.delta_rad(0.0)) == 0.0
    assert 0.0 < float(bounds.delta_rad(1e-4)) < 1e-12


def test_delta_leading_terms():
    # sin(psi/4)/cos(psi/2) = psi/4 + 11 psi^3/384 + ..., asin adds (psi/4)^3/6
    # = psi^3/384, so alpha = psi/4 + psi^3/32 and Delta = 2 alpha - psi/2 ~ psi^3/16.
    psi = 1e-3
    assert bounds.delta_rad(psi) / (psi**3 / 16) == pytest.approx(1.0, abs=1e-5)
    # exact worst case: tan(psi/2)/2 = psi/4 + psi^3/48, asin adds psi^3/384,
    # so 2 asin(...) - psi/2 ~ 3 psi^3/64
    assert bounds.delta_equilateral_rad(psi) / (3 * psi**3 / 64) == pytest.approx(1.0, abs=1e-5)


def test_dcos_at_077():
    rel = float(bounds.dcos_rel(0.77))
    assert rel < 0  # the constant increment overestimates the midline cosine
    assert abs(rel) < 0.01
    assert abs(rel) == pytest.approx(0.0082, abs=0.0001)


def test_dcos_matches_delta():
    # Dcos(cos psi) = cos(psi/2 + Delta(psi)) - cos(psi/2)
    psi = np.radians(np.linspace(1.0, 89.0, 89))
    c = np.cos(psi)
    expect = np.cos(psi / 2 + bounds.delta_rad(psi)) - np.cos(psi / 2)
    np.testing.assert_allclose(bounds.dcos_abs(c), expect, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(bounds.dcos_rel(c), expect / np.cos(psi / 2), rtol=1e-9, atol=1e-15)
    # the exact worst case in cosines
    expect = np.cos(psi / 2 + bounds.delta_equilateral_rad(psi)) - np.cos(psi / 2)
    np.testing.assert_allclose(bounds.dcos_equilateral_abs(c), expect, rtol=1e-9, atol=1e-15)
    assert np.all(np.abs(bounds.dcos_equilateral_abs(c)) < np.abs(bounds.dcos_abs(c)))


# --------------------------------------------------------------------------
# formula (1) and the corrected series


def test_formula1_cos_definition():
    psi, m = 0.7, 13
    assert bounds.formula1_cos(psi, m) == pytest.approx((np.cos(psi) - 1) / m**2 + 1, rel=1e-15)
    x = 1 - np.cos(psi)
    assert bounds.corrected_cos(psi, m) == pytest.approx(
        1 - (x + x**2 / 6 + 2 * x**3 / 45) / m**2, rel=1e-15
    )
    # step error as defined, from the plain arc cosine
    step = np.degrees(np.arccos(bounds.formula1_cos(psi, m)) - psi / m)
    assert bounds.formula1_step_error_deg(psi, m) == pytest.approx(step, rel=1e-9)
    assert bounds.formula1_span_error_deg(psi, m) == pytest.approx(m * step, rel=1e-9)


def test_formula1_span_error_tends_to_psi3_over_24():
    psi, m = 0.1, 1000
    shortfall = -np.radians(bounds.formula1_span_error_deg(psi, m))
    assert shortfall == pytest.approx(psi**3 / 24, rel=0.05)
    # m acos(c) -> 2 sin(psi/2): the shortfall tends to psi - 2 sin(psi/2)
    for deg in (10.0, 30.0, 60.0, 90.0):
        p = np.radians(deg)
        far = -np.radians(bounds.formula1_span_error_deg(p, 1e7))
        assert far == pytest.approx(p - 2 * np.sin(p / 2), rel=1e-9)


def test_formula1_span_error_values():
    r30, r40 = np.radians(30.0), np.radians(40.0)
    for m in (256, 1000):
        assert bounds.formula1_span_error_deg(r30, m) == pytest.approx(-0.34, abs=0.005)
        assert bounds.formula1_span_error_deg(r40, m) == pytest.approx(-0.81, abs=0.005)
    # nearly independent of m for long spans
    e = bounds.formula1_span_error_deg(r30, np.array([64, 256, 1000, 10**6]))
    assert np.ptp(e) < 0.002


def test_corrected_span_error():
    r30 = np.radians(30.0)
    assert abs(float(bounds.corrected_span_error_deg(r30, 1000))) < 0.001
    assert abs(float(bounds.corrected_span_error_deg(r30, 256))) < 0.001
    # and far smaller than formula (1)
    psi = np.radians(np.linspace(1.0, 60.0, 60))
    assert np.all(
        np.abs(bounds.corrected_span_error_deg(psi, 256))
        < 0.05 * np.abs(bounds.formula1_span_error_deg(psi, 256))
    )


# --------------------------------------------------------------------------
# independent cross-check of the worst case against the spherical geometry


def _equal_angle_normals(psi):
    """Three unit normals pairwise ``psi`` apart, symmetric about +z."""
    theta = np.arcsin(2 * np.sin(psi / 2) / np.sqrt(3))
    az = np.radians([0.0, 120.0, 240.0])
    return np.stack(
        [np.sin(theta) * np.cos(az), np.sin(theta) * np.sin(az), np.full(3, np.cos(theta))],
        axis=1,
    )


def _angle(u, v):
    return float(np.arctan2(np.linalg.norm(np.cross(u, v)), np.dot(u, v)))


def _midline_error_3d(na, nb, nc):
    n_ab = geometric_slerp(na, nb, 0.5)
    n_bc = geometric_slerp(nb, nc, 0.5)
    return _angle(n_ab, n_bc) - _angle(na, nc) / 2


@pytest.mark.parametrize("deg", [5.0, 15.0, 30.0, 39.0, 40.0, 60.0])
def test_equal_angle_geometry(deg):
    psi = np.radians(deg)
    na, nb, nc = _equal_angle_normals(psi)
    for u, v in ((na, nb), (nb, nc), (na, nc)):
        assert _angle(u, v) == pytest.approx(psi, abs=1e-12)
    geom = _midline_error_3d(na, nb, nc)
    # the geometry gives the exact worst case ...
    assert geom == pytest.approx(float(bounds.delta_equilateral_rad(psi)), abs=1e-9)
    assert geom == pytest.approx(float(bounds.midline_error_rad(psi, psi, psi)), abs=1e-9)
    # ... which the published Delta bounds from above, by about 4/3 (not equal to it)
    delta = float(bounds.delta_rad(psi))
    assert delta > geom + 1e-9
    assert geom / delta == pytest.approx(0.75, abs=0.01)


def test_midline_error_matches_geometry():
    rng = np.random.default_rng(7)
    for _ in range(200):
        center = rng.normal(size=3)
        center /= np.linalg.norm(center)
        pts = center + 0.35 * rng.normal(size=(3, 3))
        na, nb, nc = pts / np.linalg.norm(pts, axis=1, keepdims=True)
        p1, p2, p3 = _angle(na, nb), _angle(nb, nc), _angle(na, nc)
        assert float(bounds.midline_error_rad(p1, p2, p3)) == pytest.approx(
            _midline_error_3d(na, nb, nc), abs=1e-9
        )


@pytest.mark.parametrize("deg", [10.0, 30.0, 40.0, 60.0])
def test_worst_case_is_equal_angles(deg):
    """Search all sides <= psi: the maximum is at psi1 = psi2 = psi3 = psi."""
    psi = np.radians(deg)

    def neg_error(v):
        p1, p2, p3 = v
        slack = min(p1 + p2 - p3, p2 + p3 - p1, p1 + p3 - p2)
        return -float(bounds.midline_error_rad(p1, p2, p3)) + 10.0 * max(0.0, -slack)

    res = differential_evolution(neg_error, [(0.0, psi)] * 3, seed=1, tol=1e-12, polish=True)
    worst = -res.fun
    assert worst == pytest.approx(float(bounds.delta_equilateral_rad(psi)), rel=1e-6)
    np.testing.assert_allclose(res.x, psi, rtol=1e-4)
    assert worst < float(bounds.delta_rad(psi))

    # brute force on a grid agrees and never exceeds the equal-angle value
    g = np.linspace(0.0, psi, 61)
    p1, p2, p3 = np.meshgrid(g, g, g, indexing="ij")
    ok = (p3 <= p1 + p2) & (p1 <= p2 + p3) & (p2 <= p1 + p3)
    err = bounds.midline_error_rad(p1[ok], p2[ok], p3[ok])
    assert err.max() == pytest.approx(float(bounds.delta_equilateral_rad(psi)), rel=1e-12)


# --------------------------------------------------------------------------
# figures


def test_paper_figures(tmp_path):
    numbers = bounds.paper_figures(tmp_path)
    for name in ("fig2_formula1_error.png", "fig7_delta.png", "fig8_cosine_error.png"):
        data = (tmp_path / name).read_bytes()
        assert len(data) > 1000
        assert data[:8] == PNG_SIGNATURE
    assert numbers["delta_30_deg"] == pytest.approx(0.532, abs=0.001)
    assert numbers["delta_39_deg"] == pytest.approx(1.199, abs=0.01)
    assert numbers["delta_60_deg"] == pytest.approx(4.78, abs=0.01)
    assert abs(numbers["dcos_rel_077_percent"]) == pytest.approx(0.82, abs=0.01)
    assert numbers["formula1_span_error_30_deg_m256"] == pytest.approx(-0.34, abs=0.005)
    assert numbers["formula1_span_error_40_deg_m256"] == pytest.approx(-0.81, abs=0.005)
    assert abs(numbers["corrected_span_error_30_deg_m256"]) < 0.001
    assert all(isinstance(v, float) for v in numbers.values())
