"""Property tests of the derived error bound (:mod:`arcshade.model.error_bound`)
on the golden model: for valid input no word wraps or saturates, every
pixel's error is within its triangle's bound, and the recurrence stays on the
unit sphere within the bound over the longest spans.

The number of cases comes from the hypothesis profile (``conftest.py``):
``ci`` in the README's test command, ``nightly`` for the long run
(``python -m pytest tests/test_error_bound.py --hypothesis-profile=nightly``).
"""

from __future__ import annotations

import numpy as np
import pytest
from arcshade.model.budget import error_budget
from arcshade.model.config import Form, PipelineConfig
from arcshade.model.error_bound import (
    ENDPOINT_GAIN,
    arc_quantisation_bound,
    direct_form_excess_rad,
    error_bound,
    recurrence_rounding_bound,
    span_sweep,
)
from arcshade.model.fixed import Rounding, Scaled
from arcshade.model.golden import golden
from arcshade.model.recurrence import FixedOps, run_arcs
from arcshade.model.reference import slerp
from arcshade.model.scenes import ScreenTriangles
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from .conftest import frame_of
from .hard_cases import CONFIGS, rotated

PROPERTY = settings(deadline=None, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

#: configurations the bound is checked in at every screen size (the narrow
#: one's 12-bit state is only meant for small screens: its own bound says so)
BOUND_CONFIGS = {
    **{k: c for k, (c, _) in CONFIGS.items() if k not in ("direct", "narrow")},
    "lookahead-1": PipelineConfig().replace(method={"lookahead": 1}),
    "lookahead-8-truncate": PipelineConfig().replace(
        method={"lookahead": 8}, formats={"rounding": "truncate"}),
    "per-scanline": PipelineConfig().replace(method={"mode": "per-scanline"}),
}


@st.composite
def triangles(draw, max_count=3):
    """A few screen triangles: log-uniform size (a fraction of a pixel to a
    few thousand), any shape, normals within log-uniform angles (1e-7 rad to
    45 deg) of an axis near the viewer."""
    count = draw(st.integers(1, max_count))
    size = draw(st.sampled_from([64, 512, 4096]))
    verts, normals = [], []
    for _ in range(count):
        scale = 2.0 ** draw(st.floats(-2.0, np.log2(size)))
        c = draw(st.tuples(st.floats(0, size), st.floats(0, size)))
        v = [[c[0] + scale * draw(st.floats(-1, 1)), c[1] + scale * draw(st.floats(-1, 1))]
             for _ in range(3)]
        spread = 10.0 ** draw(st.floats(-7.0, np.log10(np.radians(45.0))))
        axis = rotated(draw(st.floats(0, 360)), draw(st.floats(0, 0.6)))
        n = []
        for _ in range(3):
            off = rotated(draw(st.floats(0, 360)), spread * draw(st.floats(0, 1)))
            # rotate +z -> axis applied to off (Rodrigues about z x axis)
            k = np.cross([0.0, 0.0, 1.0], axis)
            s, cth = np.linalg.norm(k), axis[2]
            if s > 1e-12:
                k = k / s
                off = off * cth + np.cross(k, off) * s + k * np.dot(k, off) * (1 - cth)
            n.append(off / np.linalg.norm(off))
        verts.append(v)
        normals.append(n)
    return ScreenTriangles(size, size, np.array(verts), np.array(normals))


def _per_triangle_max(frame, values, row):
    out = np.zeros(frame.triangles)
    np.maximum.at(out, frame.raster.tri[row], values)
    return out


def _check_ranges(gold, cfg):
    """No word wrapped or saturated: outputs unsaturated, every recurrence
    state within the state word's range, coefficients below their limit."""
    assert gold.saturated == 0
    lim = 2 << cfg.formats.state_frac  # sfix(1, Fs) holds [-2, 2)
    for stage in gold.interp.arcs.values():
        used = stage.n > 0  # an edge of no rows is set up but never stepped
        assert np.abs(stage.n0[used]).max(initial=0) < lim
        assert np.abs(stage.d1[used]).max(initial=0) < lim
        if isinstance(stage.coef1, Scaled):  # k <= 4 = 2**2
            assert stage.coef1.to_float()[used].max(initial=0) <= 4.0
    assert np.abs(gold.state).max(initial=0) < lim


#: found by the random search: the longest scanline's arc (0.003 deg) is
#: under one rounding step of ``1 - cos`` in the 28-bit state, so the
#: polygon's increment is zero and each span holds its first normal
FLAT_POLYGON = ScreenTriangles(
    64, 64, np.array([[[0.0, 0.0], [0.0, 3.0], [4.0, 0.25]]]),
    np.array([[[0.0, 0.0, 1.0], [7.05899169e-4, 0.0, 0.999999751], [0.0, 0.0, 1.0]]]))


@PROPERTY
@given(triangles(), st.sampled_from(sorted(BOUND_CONFIGS)))
@example(FLAT_POLYGON, "wide")
def test_error_within_the_derived_bound(scene, name):
    cfg = BOUND_CONFIGS[name]
    frame = frame_of(scene, cfg.formats.subpixel_bits)
    gold = golden(frame, cfg)
    _check_ranges(gold, cfg)
    budget = error_budget(frame, cfg, gold)
    bound = error_bound(frame, cfg)
    row = gold.interp.row
    quant = _per_triangle_max(frame, budget.errors["quantisation"], row)
    approx = _per_triangle_max(frame, budget.errors["approximation"], row)
    total = _per_triangle_max(frame, budget.errors["total"], row)
    # the errors are float64 angles of unit-scale vectors: 1e-9 deg is far
    # above their rounding (1e-16 relative, ~1e-6 deg near zero by acos) and
    # far below any term of the bound (> 1e-4 deg)
    assert np.all(quant <= bound.quantisation_deg + 1e-9), (quant, bound.quantisation_deg)
    assert np.all(approx <= bound.approximation_deg + 1e-9), (approx, bound.approximation_deg)
    assert np.all(total <= bound.total_deg + 1e-9)


#: the best measured / bound ratio of any triangle of the default scene, per
#: part, as measured (quantisation 0.148, approximation 0.228, total 0.156),
#: less a fifth: a bound loosened by a quarter on its tightest triangle fails
NOT_VACUOUS = {"quantisation": 0.12, "approximation": 0.18, "total": 0.125}


def test_the_bound_is_not_vacuous_on_the_default_scene(default_frame, cfg):
    """Where it is tested, each part of the bound is within a known factor
    of the truth on some triangle, and small enough to mean something."""
    gold = golden(default_frame, cfg)
    budget = error_budget(default_frame, cfg, gold)
    bound = error_bound(default_frame, cfg)
    for part, floor in NOT_VACUOUS.items():
        got = _per_triangle_max(default_frame, budget.errors[part], gold.interp.row)
        b = getattr(bound, f"{part}_deg")
        assert np.all(got <= b + 1e-9), part
        assert (got / b).max() >= floor, (part, (got / b).max())
    # a fraction of a degree: meaningful for 8-bit shading
    assert bound.total_deg.max() < 0.25


@given(st.floats(1e-3, np.pi / 2), st.floats(0, 2 * np.pi), st.floats(0, 2 * np.pi),
       st.floats(1e-7, 1e-3), st.booleans())
def test_the_endpoint_gain_covers_how_far_slerp_moves_with_its_ends(theta, ta, tb, e, both):
    """:data:`ENDPOINT_GAIN` carries an edge's error into its spans: moving a
    span's end normals by up to ``e`` (a chord) moves its slerp by at most
    ``e`` per end it is weighted to (slerp is 1-Lipschitz in each end, and
    the weights of the two ends add up to at most ``1 / cos(theta / 2)``);
    at the span's ends the move is the end's own, so the gain is at least
    one. The constant increment of ``per-triangle`` mode may add one more
    through the direction towards the far end (not modelled here)."""
    a = np.array([[1.0, 0.0, 0.0]])
    b = np.array([[np.cos(theta), np.sin(theta), 0.0]])

    def moved(v, t):  # v moved by the chord e in a direction t around it
        u = np.cross(v, [[0.0, 0.0, 1.0]])
        u = u / np.linalg.norm(u)
        d = np.cos(t) * u + np.sin(t) * np.array([[0.0, 0.0, 1.0]])
        w = v + np.tan(2 * np.arcsin(e / 2)) * d
        return w / np.linalg.norm(w)

    a2, b2 = moved(a, ta), (moved(b, tb) if both else b)
    w = np.linspace(0.0, 1.0, 33)
    ones = np.ones((w.size, 1))
    move = np.linalg.norm(slerp(a2 * ones, b2 * ones, w) - slerp(a * ones, b * ones, w), axis=1)
    # 1e-12: float64 rounding of unit vectors, far below e
    assert move.max() <= ENDPOINT_GAIN * e + 1e-12
    assert move[0] == pytest.approx(np.linalg.norm(a2 - a), rel=1e-6, abs=1e-13)  # gain >= 1


# --------------------------------------------------------------------------
# the recurrence alone, over the longest spans


def _exact_arcs(psi, n, cfg, lookahead):
    """Arcs of ``n`` steps over ``psi`` in the state format: exact start
    values rounded once, exact ``k`` and ``k_p`` rounded once."""
    f = cfg.formats
    phi = psi / n
    axis = np.stack([np.ones_like(psi), np.zeros_like(psi), np.zeros_like(psi)], -1)
    tang = np.stack([np.zeros_like(psi), np.ones_like(psi), np.zeros_like(psi)], -1)

    def at(t):
        return np.cos(t * phi)[:, None] * axis + np.sin(t * phi)[:, None] * tang

    n0 = f.state.quantise(at(0.0))
    d1 = f.state.quantise(at(1.0)) - n0
    k1 = Scaled.from_float(2 * (1 - np.cos(phi)), f.coef_bits)
    kp = Scaled.from_float(2 * (1 - np.cos(lookahead * phi)), f.coef_bits)
    ops = FixedOps(f.state_frac, f.rounding, f.diff_guard_bits)
    vals = run_arcs(np.array([n]), n0, d1, Form.DIFFERENCE, k1, kp, lookahead, ops)
    return vals / float(1 << f.state_frac)


@PROPERTY
@given(st.floats(1e-6, np.pi / 2), st.sampled_from([1, 2, 3, 4, 17, 1000, 4096]),
       st.sampled_from([1, 2, 4, 8]), st.sampled_from(["default", "wide"]))
def test_recurrence_stays_on_the_unit_sphere(psi, n, lookahead, name):
    cfg = CONFIGS[name][0]
    f = cfg.formats
    vals = _exact_arcs(np.array([psi]), n, cfg, lookahead)
    t = np.arange(n)
    length_error = np.abs(np.linalg.norm(vals, axis=1) - 1.0)
    u = 2.0 ** -f.state_frac
    # the state's own rounding, the start values' (N(0) and D(1) rounded once:
    # D(1)'s error grows linearly) and k's relative rounding, which turns
    # the circle into an ellipse of eccentricity ~ 2**-coef_bits
    limit = (np.sqrt(3) * recurrence_rounding_bound(t, f, lookahead)
             + np.sqrt(3) * u * (1 + t) + 2.0 ** (2 - f.coef_bits))
    assert np.all(length_error <= limit)


@given(st.integers(1, 12), st.sampled_from(list(Rounding)), st.integers(0, 2**32 - 1))
def test_the_recurrence_rounds_within_its_bound_step_by_step(steps, rounding, seed):
    """:func:`recurrence_rounding_bound` against the one-step fixed-point
    loop and the same loop in exact rational arithmetic, from the same start
    words and the same ``k``: each value's error within the bound, per
    component. A truncating loop errs by up to a whole LSB a rounding
    (``r = 1``), a rounding one by half."""
    from fractions import Fraction

    f = PipelineConfig().replace(formats={"rounding": rounding.value}).formats
    rng = np.random.default_rng(seed)
    count = 16
    fs = f.state_frac
    n0 = rng.integers(-(1 << fs), 1 << fs, size=(count, 3))
    d1 = rng.integers(-(1 << (fs - 6)), 1 << (fs - 6), size=(count, 3))
    k = Scaled.from_float(10.0 ** rng.uniform(-7, -1, size=count), f.coef_bits)
    n = steps + 2
    ops = FixedOps(fs, rounding, f.diff_guard_bits)
    got = run_arcs(np.full(count, n), n0, d1, Form.DIFFERENCE, k, k, 1, ops).reshape(count, n, 3)
    bound = recurrence_rounding_bound(np.arange(n), f, 1) * 2.0**fs  # in state LSBs
    for a in range(count):
        kk = Fraction(int(k.mant[a])) * Fraction(2) ** int(k.exp[a])
        val = [[Fraction(int(c)) for c in n0[a]]]
        dd = [Fraction(int(c)) for c in d1[a]]
        val.append([x + y for x, y in zip(val[0], dd, strict=True)])
        for _ in range(2, n):  # the same recurrence, one step at a time, exactly
            dd = [y - kk * x for x, y in zip(val[-1], dd, strict=True)]
            val.append([x + y for x, y in zip(val[-1], dd, strict=True)])
        err = np.abs(got[a] - np.array([[float(c) for c in v] for v in val]))
        # 1e-6 LSB: the float conversion of exact values near 2**24 LSBs
        assert np.all(err.max(axis=1) <= bound + 1e-6), (err.max(axis=1), bound)


# --------------------------------------------------------------------------
# direct against difference form over long spans


def test_direct_form_breaks_the_bound_where_the_difference_form_holds():
    lengths = [16, 64, 256, 1024, 2048, 4000]
    diff = span_sweep(PipelineConfig(), lengths, psi_deg=20.0)
    direct = span_sweep(PipelineConfig().replace(method={"form": "direct"}), lengths,
                        psi_deg=20.0)
    assert np.all(diff["measured_deg"] <= diff["bound_deg"])
    # the bound is the same for both forms (it depends on the words, not the form)
    np.testing.assert_array_equal(diff["bound_deg"], direct["bound_deg"])
    broken = direct["measured_deg"] > direct["bound_deg"]
    assert broken[-2:].all(), direct  # 2048 pixels and beyond
    assert not broken[:3].any()
    # and the direct form's extra term says by how much it may
    excess = np.degrees(direct_form_excess_rad(np.radians(20.0), np.asarray(lengths),
                                               PipelineConfig().formats))
    assert np.all(direct["measured_deg"] <= direct["bound_deg"] + excess)


def test_arc_bound_grows_with_length_and_shrinks_with_words():
    f = PipelineConfig().formats
    m = PipelineConfig().method
    b = arc_quantisation_bound(0.2, np.array([1, 10, 100, 1000, 4096]), f, m)
    assert np.all(np.diff(b) > 0)
    wider = PipelineConfig().replace(formats={"guard_bits": 10, "diff_guard_bits": 10,
                                              "coef_bits": 22}).formats
    assert np.all(arc_quantisation_bound(0.2, 4096, wider, m) < b[-1])


@pytest.mark.parametrize("name", ["default", "wide"])
def test_hard_cases_within_the_bound(name):
    from .hard_cases import hard_cases

    cfg = CONFIGS[name][0]
    v, n = hard_cases(4096, long_span=True)
    frame = frame_of(ScreenTriangles(4096, 64, v, n))
    gold = golden(frame, cfg)
    _check_ranges(gold, cfg)
    budget = error_budget(frame, cfg, gold)
    bound = error_bound(frame, cfg)
    total = _per_triangle_max(frame, budget.errors["total"], gold.interp.row)
    assert np.all(total <= bound.total_deg)


def test_every_small_hard_case_has_the_pixels_it_is_named_for():
    from arcshade.model.hard_cases import catalogue, catalogue_scene

    names = [h.name for h in catalogue()]
    frame = frame_of(catalogue_scene(64, 28))
    r = frame.raster
    pixels = np.bincount(r.tri, weights=np.maximum(r.x1 - r.x0, 0), minlength=len(names))
    longest = np.zeros(len(names))
    np.maximum.at(longest, r.tri, np.maximum(r.x1 - r.x0, 0))
    by = dict(zip(names, zip(pixels, longest, strict=True), strict=True))
    assert by["one-pixel spans"][1] == 1 and by["one-pixel spans"][0] >= 3
    assert by["two-pixel spans"][1] == 2
    assert by["three-pixel spans"][1] == 3
    assert np.count_nonzero(r.tri[r.x1 > r.x0] == names.index("one row")) == 1
    assert by["wholly off screen"][0] == 0
    assert all(by[n][0] > 0 for n in names if n != "wholly off screen")
