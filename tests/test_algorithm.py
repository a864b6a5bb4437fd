"""The float64 method against the float64 references, within derived bounds."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from arcshade.model.algorithm import float_method
from arcshade.model.bounds import delta_rad
from arcshade.model.config import Form, Method, Mode, SetupFormula, StartStep
from arcshade.model.reference import angle_deg, classic_phong, ideal_equal_angle, slerp

from .conftest import frame_of, random_triangles

EXACT = Method(setup=SetupFormula.EXACT, start=StartStep.EXACT)

# float64 rounding of the recurrence: each step adds at most a few ulps
# (2.2e-16) to N and D; D's errors accumulate linearly and N's quadratically,
# so after n steps the error is below about n**2 * 1e-15 rad. Spans here stay
# below 500 pixels: 500**2 * 1e-15 rad = 1.4e-8 deg; 1e-7 deg leaves margin.
FLOAT_SLACK_DEG = 1e-7


def test_slerp_endpoints_and_midpoint():
    a = np.array([[1.0, 0.0, 0.0]])
    b = np.array([[0.0, 1.0, 0.0]])
    np.testing.assert_allclose(slerp(a, b, np.array([0.0])), a, atol=1e-15)
    np.testing.assert_allclose(slerp(a, b, np.array([1.0])), b, atol=1e-15)
    h = np.sqrt(0.5)
    np.testing.assert_allclose(slerp(a, b, np.array([0.5])), [[h, h, 0.0]], atol=1e-15)


def test_per_scanline_exact_is_the_ideal_interpolation(default_frame):
    """With its own angle and length per row, exact coefficient and exact
    start, the recurrence *is* slerp at the pixel centres."""
    m = dataclasses.replace(EXACT, mode=Mode.PER_SCANLINE)
    res = float_method(default_frame, m)
    ref = ideal_equal_angle(default_frame, res.row, res.x)
    assert angle_deg(res.values, ref).max() < FLOAT_SLACK_DEG


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_constant_increment_error_within_delta(seed):
    """The paper's claim: a constant per-polygon increment errs by at most
    Delta(psi), psi the largest angle between the triangle's vertex normals
    (here up to 40 degrees)."""
    rng = np.random.default_rng(seed)
    scene = random_triangles(rng, 400, 512, 512, half_angle_deg=20.0)
    frame = frame_of(scene)
    res = float_method(frame, EXACT)
    ref = ideal_equal_angle(frame, res.row, res.x)
    err = angle_deg(res.values, ref)
    psi = np.arccos(np.clip(res.cos_psi, -1, 1))
    assert np.degrees(psi).max() <= 40.0 + 1e-9
    bound = np.degrees(delta_rad(psi))[frame.raster.tri[res.row]]
    assert res.values.shape[0] > 50_000
    assert np.all(err <= bound + FLOAT_SLACK_DEG), (err - bound).max()


@pytest.mark.parametrize("form", list(Form))
@pytest.mark.parametrize("lookahead", [1, 2, 4])
def test_forms_and_lookahead_agree_in_float(default_frame, form, lookahead):
    """In exact arithmetic the direct and difference forms, and every
    lookahead, are the same recurrence."""
    base = float_method(default_frame, Method()).values
    other = float_method(default_frame, Method(form=form, lookahead=lookahead)).values
    # the direct form's 2c - cancellation costs about 1/k ulps per step:
    # k >= 1e-6 here, so < 1e-9 rad per step over < 300 steps
    assert angle_deg(base, other).max() < 1e-4


def test_budget_chain_obeys_the_triangle_inequality(default_frame):
    """The approximation error is at most the sum of its three parts (each an
    angle between successive variants), and the increment part stays within
    Delta of each triangle's psi."""
    m = Method()
    algo = float_method(default_frame, m)
    ref = ideal_equal_angle(default_frame, algo.row, algo.x)
    incr = float_method(default_frame, EXACT).values
    setup = float_method(default_frame, dataclasses.replace(m, start=StartStep.EXACT)).values
    total = angle_deg(algo.values, ref)
    parts = angle_deg(incr, ref) + angle_deg(setup, incr) + angle_deg(algo.values, setup)
    assert np.all(total <= parts + FLOAT_SLACK_DEG)
    psi = np.arccos(np.clip(algo.cos_psi, -1, 1))
    bound = np.degrees(delta_rad(psi))[default_frame.raster.tri[algo.row]]
    assert np.all(angle_deg(incr, ref) <= bound + FLOAT_SLACK_DEG)


def test_classic_phong_agrees_at_vertices_scale(default_frame):
    """Phong and equal-angle interpolation differ by O(psi^3): tiny on the
    sphere (< 0.01 deg for psi < 8 deg)."""
    res = float_method(default_frame, Method())
    ref = ideal_equal_angle(default_frame, res.row, res.x)
    ph = classic_phong(default_frame, res.row, res.x)
    assert angle_deg(ref, ph).max() < 0.01
    np.testing.assert_allclose(np.linalg.norm(ph, axis=1), 1.0, atol=1e-12)
