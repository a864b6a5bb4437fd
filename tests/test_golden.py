"""The bit-accurate golden model: ranges, determinism, and how its error
scales with the word lengths."""

from __future__ import annotations

import numpy as np
import pytest
from arcshade.model.algorithm import float_method
from arcshade.model.config import ConfigError, Form, Method, PipelineConfig
from arcshade.model.error_bound import direct_form_excess_rad, error_bound
from arcshade.model.fixed import Scaled
from arcshade.model.golden import golden
from arcshade.model.recurrence import FixedOps, FloatOps, run_arcs
from arcshade.model.reference import angle_deg
from arcshade.model.scalar import difference_arcs

from .conftest import frame_of, random_triangles


def test_outputs_are_in_range_and_deterministic(default_frame, cfg):
    a = golden(default_frame, cfg)
    b = golden(default_frame, cfg)
    assert a.raw.dtype == np.int64 and a.raw.shape == (default_frame.raster.pixel_count, 3)
    np.testing.assert_array_equal(a.raw, b.raw)
    assert a.saturated == 0
    fmt = cfg.formats.normal
    assert a.raw.min() >= fmt.min_int and a.raw.max() <= fmt.max_int
    # unnormalised outputs stay near the unit sphere: by the triangle
    # inequality | |N| - 1 | <= |N - A| + | |A| - 1 | for the float64
    # algorithm's A, and |N - A| is within the derived quantisation bound
    # (a chord, in radians), per triangle
    algo = float_method(default_frame, cfg.method).values
    chord = np.radians(error_bound(default_frame, cfg).quantisation_deg)
    chord = chord[default_frame.raster.tri[a.interp.row]]
    length = np.linalg.norm(a.normals(cfg), axis=1)
    assert np.all(np.abs(length - 1) <= chord + np.abs(np.linalg.norm(algo, axis=1) - 1))


def _within_the_derived_bound(frame, cfg):
    """Every pixel's quantisation error within its triangle's derived bound;
    for the direct form, with its excess over the triangle's longest span."""
    gold = golden(frame, cfg)
    err = angle_deg(gold.normals(cfg), float_method(frame, cfg.method).values)
    eb = error_bound(frame, cfg)
    bound = eb.quantisation_deg
    if not eb.covers_form:
        bound = bound + np.degrees(direct_form_excess_rad(np.radians(eb.psi_deg),
                                                          eb.longest_span, cfg.formats))
    bound = bound[frame.raster.tri[gold.interp.row]]
    # 1e-9 deg: float64 rounding of the angles (test_error_bound.py)
    assert np.all(err <= bound + 1e-9), (err.max(), bound.min())
    return gold


def _quantisation(frame, cfg):
    gold = golden(frame, cfg)
    algo = float_method(frame, cfg.method)
    return angle_deg(gold.normals(cfg), algo.values)


def test_quantisation_error_halves_per_fraction_bit(default_frame):
    """Add one fraction bit to every word (normals and state, offsets, the
    coefficient mantissa): the error the hardware adds should halve.

    Single steps scatter (1.7x to 2.2x measured: the mean of a rounding-error
    field depends on where its LSBs fall against the geometry), so each ratio
    is held to [1.4, 2.9] and the fitted slope of log2(mean error) to
    -1 +- 0.15. (With offsets and mantissa held fixed the error floors at
    their LSBs instead: docs/word-lengths.md.)
    """
    bits = np.arange(8, 19)
    means = np.array([
        _quantisation(default_frame, PipelineConfig().replace(formats={
            "normal_frac": int(fn), "guard_bits": 4, "offset_frac": int(fn) - 2,
            "coef_bits": int(fn) + 8})).mean()
        for fn in bits
    ])
    ratios = means[:-1] / means[1:]
    assert np.all((ratios > 1.4) & (ratios < 2.9)), ratios
    slope = np.polyfit(bits, np.log2(means), 1)[0]
    assert -1.15 < slope < -0.85, slope


def test_guard_bits_reduce_quantisation_error(default_frame):
    """Guard bits shrink the recurrence's rounding until the input normals'
    own LSB (2**-16) sets the floor: on the sphere's short spans, by 4 guard
    bits; beyond 8 nothing changes."""
    means = [
        _quantisation(default_frame, PipelineConfig().replace(formats={"guard_bits": g})).mean()
        for g in (0, 2, 4, 8, 12)
    ]
    assert means[0] > 1.5 * means[1] > 1.5 * 1.5 * means[2]
    assert abs(means[4] - means[3]) < 0.05 * means[3]


@pytest.mark.parametrize("method", [
    Method(form=Form.DIRECT), Method(lookahead=1), Method(lookahead=4),
    Method(mode="per-scanline"), Method(setup="corrected"),
])
def test_every_method_is_within_the_derived_bound_of_its_float_twin(default_frame, method):
    _within_the_derived_bound(default_frame, PipelineConfig(method=method))


def test_random_triangles_do_not_saturate(cfg):
    rng = np.random.default_rng(7)
    frame = frame_of(random_triangles(rng, 300, 400, 300, half_angle_deg=20.0))
    assert _within_the_derived_bound(frame, cfg).saturated == 0


@pytest.mark.parametrize("g", [0, 8])
@pytest.mark.parametrize("p", [1, 2, 4])
def test_vectorised_recurrence_equals_a_scalar_loop(p, g):
    """run_arcs (prefix-sliced numpy, phases interleaved) against a plain
    Python loop per pixel of the same integer arithmetic."""
    rng = np.random.default_rng(p)
    a = 60
    n = rng.integers(0, 70, size=a)
    n[:3] = [0, 1, 2 * p + 1]
    frac = 23
    n0 = rng.integers(-(1 << frac), 1 << frac, size=(a, 3))
    d1 = rng.integers(-(1 << 14), 1 << 14, size=(a, 3))
    k = Scaled.from_float(rng.uniform(1e-7, 1e-2, size=a), 24)
    kp = k.mul(k.one_minus_quarter()).times_pow2(2) if p > 1 else k
    for _ in range(int(np.log2(p)) - 1):
        kp = kp.mul(kp.one_minus_quarter()).times_pow2(2)
    got = run_arcs(n, n0, d1, Form.DIFFERENCE, k, kp, p, FixedOps(frac, "half_up", g))
    want = difference_arcs(
        n.tolist(), n0.tolist(), d1.tolist(),
        list(zip(k.mant.tolist(), k.exp.tolist(), strict=True)),
        list(zip(kp.mant.tolist(), kp.exp.tolist(), strict=True)), p, g)
    np.testing.assert_array_equal(got, np.array(want, dtype=np.int64).reshape(-1, 3))


def test_float_recurrence_runs_the_same_driver():
    n = np.array([5, 0, 3])
    n0 = np.array([[1.0, 0, 0]] * 3)
    d1 = np.array([[0.0, 0.1, 0]] * 3)
    k = np.zeros(3)
    out = run_arcs(n, n0, d1, Form.DIFFERENCE, k, k, 2, FloatOps())
    # k = 0: straight-line stepping
    np.testing.assert_allclose(out[:5, 1], [0, 0.1, 0.2, 0.3, 0.4])
    assert out.shape == (8, 3)


def test_impossible_word_lengths_are_refused():
    with pytest.raises(ConfigError, match="guard_bits"):
        PipelineConfig().replace(formats={"normal_frac": 24, "guard_bits": 12})
    with pytest.raises(ConfigError, match="coef_bits"):
        PipelineConfig().replace(formats={"coef_bits": 40})
    with pytest.raises(ConfigError, match="lookahead"):
        PipelineConfig().replace(method={"lookahead": 3})


def test_distinct_rows_equal_numpy_unique():
    """The reference's row grouping, in stream order or not."""
    from arcshade.model.reference import _distinct

    rng = np.random.default_rng(7)
    for row in (np.sort(rng.integers(0, 50, 400)), rng.integers(0, 50, 400),
                np.zeros(0, dtype=np.int64), np.array([3])):
        rows, inverse = _distinct(row)
        want_rows, want_inverse = np.unique(row, return_inverse=True)
        np.testing.assert_array_equal(rows, want_rows)
        np.testing.assert_array_equal(inverse, want_inverse)
        np.testing.assert_array_equal(rows[inverse], row)


def test_passes_side_by_side_give_what_they_give_one_after_the_other(monkeypatch):
    """The budget's passes on threads: the same floats as in turn, and a
    pass's exception still raised."""
    import arcshade.model.concurrent as conc
    from arcshade.model.budget import error_budget
    from arcshade.model.scene_file import default_scene

    cfg = PipelineConfig()
    frame = frame_of(default_scene(320))  # 65 000 pixels: above MIN_VALUES
    gold = golden(frame, cfg)
    assert gold.raw.shape[0] >= conc.MIN_VALUES
    monkeypatch.setattr(conc, "WORKERS", 2)
    side = error_budget(frame, cfg, gold)
    monkeypatch.setattr(conc, "WORKERS", 1)
    turn = error_budget(frame, cfg, gold)
    assert side.summary == turn.summary
    for k in side.errors:
        np.testing.assert_array_equal(side.errors[k], turn.errors[k])
    monkeypatch.setattr(conc, "WORKERS", 2)

    def fails():
        raise ValueError("pass failed")

    with pytest.raises(ValueError, match="pass failed"):
        conc.concurrently(lambda: 1, fails)
