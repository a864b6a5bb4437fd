"""The model's accuracy, term by term, held to what it measures today.

Two ceilings on every term of the budget, in each of the five test
configurations, on the default scene and on each hard case:

* the **record** (``tests/accuracy.json``, made by ``python -m tests.accuracy``):
  the largest and mean error of each term, within :data:`MARGIN`. It is
  two-sided: a less accurate model fails, and so does a more accurate one
  until its figures are re-recorded (so that the record, and the docs that
  quote it, stay true);
* the **derived bound** (:func:`arcshade.model.error_bound.error_bound`),
  per triangle, for the quantisation and the approximation parts apart: an
  independent ceiling that holds for every triangle, not only these.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
from arcshade.model.error_bound import direct_form_excess_rad

from .accuracy import MARGIN, RECORDED, TERMS, hard_case_names, load, measure
from .hard_cases import CONFIGS

#: absolute floor, degrees: terms that are zero or at float64 rounding
#: (a 1e-4 rad arc's approximation error is ~1e-12 deg, rounding itself)
#: compare within it. It is far below every nonzero term (> 1e-5 deg).
FLOOR_DEG = 1e-9


@pytest.fixture(scope="module", params=sorted(RECORDED))
def measured(request):
    return request.param, measured_once(request.param)


@functools.cache
def measured_once(name):
    return measure(name)


@pytest.fixture(scope="module")
def recorded():
    return load()


def test_every_term_is_as_accurate_as_recorded(measured, recorded):
    name, got = measured
    want = recorded[name]
    assert set(want) == {"default scene", *hard_case_names()}
    off = []
    for case, terms in want.items():
        for term in TERMS:
            for stat in ("max", "mean"):
                g, w = got[case][term][stat], terms[term][stat]
                if abs(g - w) > MARGIN * w + FLOOR_DEG:
                    off.append(f"{case}: {term} {stat} {g:.6g} deg, recorded {w:.6g}"
                               f" ({'less' if g > w else 'more'} accurate)")
    assert not off, f"{name}: " + "; ".join(off) + (
        " -- re-record with `python -m tests.accuracy > tests/accuracy.json` only if the"
        " change is meant")


def test_the_record_holds_every_term_somewhere(recorded):
    """No term of the record is vacuous: each is nonzero on at least one
    case of each configuration (a term that is zero everywhere could not
    show a regression)."""
    for name, cases in recorded.items():
        for term in TERMS:
            if name.startswith("per-scanline") and term == "increment":
                continue  # per scanline, each row's own increment: none to measure
            if name == "phong" and term in ("increment", "setup_formula", "start_step"):
                continue  # straight lines: no increment, setup formula or start series
            assert max(c[term]["max"] for c in cases.values()) > 1e-6, (name, term)


@pytest.mark.parametrize("name", sorted(CONFIGS))
def test_each_hard_case_is_within_its_derived_bound(name):
    """Per part: the quantisation bound is derived for the difference form;
    the direct form adds :func:`direct_form_excess_rad` over the case's
    longest span at the angle of its vertex normals."""
    got = measured_once(name)
    cfg = CONFIGS[name][0]
    for case, b in got["bound"].items():
        q_bound = b["quantisation"]
        if not b["covers_form"]:
            q_bound += float(np.degrees(direct_form_excess_rad(
                np.radians(b["psi_deg"]), b["longest_span"], cfg.formats)))
        q, a = got[case]["quantisation"]["max"], got[case]["approximation"]["max"]
        assert q <= q_bound + FLOOR_DEG, (case, q, q_bound)
        assert a <= b["approximation"] + FLOOR_DEG, (case, a, b["approximation"])
