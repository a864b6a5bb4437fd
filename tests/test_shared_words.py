"""Everything the RTL takes from the model, checked against exact arithmetic.

The RTL co-simulation compares the RTL with the golden model; it cannot see
an error in the words both of them are given. Those words are checked here,
each against :class:`fractions.Fraction` arithmetic written from its
documented definition: the front end's normal and vertex words (each
rounding mode, saturation), the triangle and span-start records the
testbenches feed, and the tables and constants the RTL is elaborated with
(the reciprocal square root seeds, the lane and term vectors, the shading
weights, the corrected setup polynomial's constants).
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from arcshade.model.config import PipelineConfig
from arcshade.model.effects import WEIGHT_FRAC, Effects, Term
from arcshade.model.fixed import FixedFormat, Overflow, Rounding
from arcshade.model.golden import FixedArith, golden, quantise_normals
from arcshade.model.normalise import rsqrt_table
from arcshade.model.scenes import ScreenTriangles
from arcshade.sim.stimulus import span_starts, triangle_records
from hypothesis import given
from hypothesis import strategies as st

from .conftest import frame_of, random_cone_normals
from .exact import ref_round, ref_word
from .hard_cases import CONFIGS, stream

# --------------------------------------------------------------------------
# the front end's words

FRACS = st.integers(4, 24)
ROUNDINGS = st.sampled_from(list(Rounding))


@st.composite
def normal_words_case(draw):
    """Components near unit size, exact ties of every parity among them,
    and values beyond the format's range (which saturate)."""
    frac = draw(FRACS)
    kind = draw(st.sampled_from(["any", "tie", "beyond"]))
    if kind == "tie":  # (k + 1/2) LSB exactly
        k = draw(st.integers(-(1 << frac) - 3, (1 << frac) + 3))
        x = (k + 0.5) * 2.0**-frac
    elif kind == "beyond":
        x = draw(st.floats(2.0 - 2.0**-frac, 1e6)) * draw(st.sampled_from([-1, 1]))
    else:
        x = draw(st.floats(-1.0, 1.0))
    return frac, x, draw(ROUNDINGS)


@given(normal_words_case())
def test_normal_words_are_exactly_rounded_and_saturated(case):
    """``quantise_normals``: each component to ``sfix(1, normal_frac)`` (a
    signed word of ``normal_frac + 2`` bits) in the configured rounding."""
    frac, x, rounding = case
    cfg = PipelineConfig().replace(formats={"normal_frac": frac, "rounding": rounding.value,
                                            "guard_bits": min(8, 28 - frac)})
    got = quantise_normals(np.array([[[x, 0.0, -x]]]), cfg)
    want = ref_word(x, frac, frac + 2, rounding)
    assert got[0, 0].tolist() == [want, 0, ref_word(-x, frac, frac + 2, rounding)]


@given(st.integers(0, 8), st.floats(-4095.96, 4095.96))
def test_vertex_words_are_exactly_rounded(subpixel_bits, x):
    """Screen coordinates to the subpixel grid: nearest, ties up."""
    scene = ScreenTriangles(8, 8, np.full((1, 3, 2), x), np.tile([0.0, 0.0, 1.0], (1, 3, 1)))
    got = scene.quantised_verts(subpixel_bits)
    assert got.dtype == np.int64
    assert np.all(got == ref_round(Fraction(x) * 2**subpixel_bits, Rounding.HALF_UP))


def test_vertex_ties_round_up():
    scene = ScreenTriangles(8, 8, np.array([[[0.03125, -0.03125], [1.5 / 16, -1.5 / 16],
                                             [0.0, 0.0]]]), np.tile([0.0, 0.0, 1.0], (1, 3, 1)))
    assert scene.quantised_verts(4)[0].tolist() == [[1, 0], [2, -1], [0, 0]]


# --------------------------------------------------------------------------
# the records the testbenches feed


@pytest.mark.parametrize("name", sorted(CONFIGS))
def test_triangle_records_hold_the_exact_words(name):
    cfg = CONFIGS[name][0]
    f = cfg.formats
    scene = stream(64, 28, False, seed=4, count=8)
    verts = scene.quantised_verts(f.subpixel_bits)
    records = triangle_records(verts, scene.normals, cfg)
    assert [r["tri"] for r in records] == list(range(len(scene.verts)))
    for r, v, n in zip(records, scene.verts, scene.normals, strict=True):
        assert [[c["x"], c["y"]] for c in r["v"]] == [
            [ref_round(Fraction(float(a)) * 2**f.subpixel_bits, Rounding.HALF_UP)
             for a in corner] for corner in v]
        assert r["n"] == [[ref_word(float(a), f.normal_frac, f.normal_frac + 2, f.rounding)
                           for a in corner] for corner in n]


@pytest.mark.parametrize("name", sorted(CONFIGS))
def test_span_start_records_are_the_rows_the_model_emits(name):
    """One record per row with pixels, in stream order: its triangle, row,
    first covered pixel, its steps and hidden steps are those of the pixels
    the golden model emits on that row, and its first state word is the
    state of the span's first pixel (when it is on screen)."""
    cfg = CONFIGS[name][0]
    scene = stream(64, 28, False, seed=5, count=8)
    frame = frame_of(scene, cfg.formats.subpixel_bits)
    gold = golden(frame, cfg)
    records = span_starts(frame, cfg, gold)
    r = frame.raster
    row_of_pixel = gold.interp.row
    xs = gold.interp.x
    rows = [int(row) for row in np.unique(row_of_pixel)]
    assert len(records) == len(rows)
    assert [(rec["tri"], rec["y"]) for rec in records] == [
        (int(r.tri[row]), int(r.y[row])) for row in rows]
    start = 0
    for rec, row in zip(records, rows, strict=True):
        on_row = np.flatnonzero(row_of_pixel == row)
        assert on_row[0] == start  # stream order: rows one after another
        start = on_row[-1] + 1
        x = xs[on_row]
        np.testing.assert_array_equal(x, np.arange(x[0], x[0] + x.size))
        assert rec["x"] + rec["hidden"] == x[0]
        assert rec["steps"] == rec["hidden"] + x.size
        assert len(rec["init"]) == 2 * cfg.method.lookahead
        if rec["hidden"] == 0:
            assert rec["init"][0] == gold.state[on_row[0]].tolist()
    assert start == gold.raw.shape[0]


# --------------------------------------------------------------------------
# tables and constants of the RTL


@pytest.mark.parametrize("table_bits", [4, 7, 12])
@pytest.mark.parametrize("state_frac", [12, 23, 30])
def test_rsqrt_seeds_are_exact(table_bits, state_frac):
    """Entry ``i``: ``1/sqrt(c)`` of the centre ``c = (2i + 1) 2**-T`` of its
    bin (held at ``c = 1/4`` below it), rounded half up to ``Fs`` bits.
    With ``X = 2**(2 Fs) / c``, the entry is the largest ``y`` with
    ``(2y - 1)**2 <= 4X``: ``(isqrt(floor(4X)) + 1) // 2``."""
    got = rsqrt_table(table_bits, state_frac)
    want = []
    for i in range(1 << table_bits):
        c = max(Fraction(2 * i + 1, 2**table_bits), Fraction(1, 4))
        x4 = 4 * Fraction(2 ** (2 * state_frac)) / c
        want.append((math.isqrt(math.floor(x4)) + 1) // 2)
    assert got.tolist() == want


def test_lane_term_and_weight_words_are_exact():
    """The shading unit's constants: lane and term vectors in the normal
    format (half up, as every constant), ``255 w`` with ``WEIGHT_FRAC``
    fraction bits, ``255 a`` with ``normal_frac + WEIGHT_FRAC``."""
    rng = np.random.default_rng(11)
    v = random_cone_normals(rng, 4, 60.0).reshape(-1, 3)[:6]
    terms = tuple(Term("diffuse" if i % 2 else "specular", i, tuple(float(c) for c in v[i]),
                       float(w), 1 if i % 2 else 8)
                  for i, w in enumerate(rng.uniform(0, 2, size=6)))
    fx = Effects(True, "dots", 0.173, terms)
    fmt = FixedFormat(True, 1, 15)
    for words, vecs in ((fx.lane_words(fmt), fx.lane_vectors),
                        (fx.term_words(fmt), [t.vector for t in terms])):
        assert words.tolist() == [[ref_word(float(c), 15, 17, Rounding.HALF_UP) for c in vec]
                                  for vec in np.asarray(vecs).tolist()]
    assert fx.weight_words().tolist() == [
        ref_round(255 * Fraction(t.weight) * 2**WEIGHT_FRAC, Rounding.HALF_UP)
        for t in terms]
    assert fx.ambient_word(15) == ref_round(255 * Fraction(0.173) * 2 ** (15 + WEIGHT_FRAC),
                                              Rounding.HALF_UP)


@pytest.mark.parametrize("name", sorted(CONFIGS))
def test_corrected_setup_constants_are_exact(name):
    """``1/6`` and ``2/45`` of the corrected polynomial in the state format,
    rounded half up (the same words the RTL's arc logic is built with)."""
    cfg = CONFIGS[name][0]
    fs = cfg.formats.state_frac
    fx = FixedArith(cfg)
    assert int(fx.c6) == ref_round(Fraction(1, 6) * 2**fs, Rounding.HALF_UP)
    assert int(fx.c45) == ref_round(Fraction(2, 45) * 2**fs, Rounding.HALF_UP)


def test_saturation_is_at_the_format_ends():
    fmt = FixedFormat(True, 1, 15)
    got = fmt.quantise(np.array([2.0, -2.0, -2.0 - 2**-15, 1e300, -np.inf]),
                       Rounding.HALF_UP, Overflow.SATURATE)
    assert got.tolist() == [(1 << 16) - 1, -(1 << 16), -(1 << 16), (1 << 16) - 1, -(1 << 16)]
