"""Arc arithmetic in logic (hdl/arc.py) against the golden model's, as
integers: chords, coefficients, the start series and the prologue chain."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from amaranth.hdl import Signal, signed, unsigned
from arcshade.hdl.arc import ArcLogic
from arcshade.hdl.scaled import EXP_BITS, SValue
from arcshade.model.config import PipelineConfig, SetupFormula
from arcshade.model.fixed import Scaled
from arcshade.model.golden import FixedArith
from arcshade.model.recurrence import arc_prologue, phase_states

from .conftest import random_cone_normals
from .rtl_util import comb, evaluate

pytestmark = pytest.mark.rtl

CFGS = {
    "default": PipelineConfig(),
    "corrected-direct-p4": PipelineConfig().replace(
        method={"setup": "corrected", "form": "direct", "lookahead": 4}),
    "narrow-convergent-p1": PipelineConfig().replace(
        formats={"normal_frac": 10, "guard_bits": 4, "coef_bits": 14, "rounding": "convergent",
                 "diff_guard_bits": 3}, method={"lookahead": 1}),
}


@pytest.mark.parametrize("name", list(CFGS))
def test_arc_start_and_prologue_match_model(name):
    cfg = CFGS[name]
    f = cfg.formats
    fa = FixedArith(cfg)
    rng = np.random.default_rng(len(name))
    count = 60
    nrm = random_cone_normals(rng, count, 15.0)
    st = f.state
    na = st.quantise(nrm[:, 0])
    nb = st.quantise(nrm[:, 1])
    nb[:5] = na[:5]  # identical normals: T = 0
    d = rng.integers(0, 1 << f.offset_frac, size=count)
    inv = Scaled.from_float(np.exp(rng.uniform(np.log(1e-3), 0, size=count)), f.coef_bits)
    inv = inv.where(np.arange(count) % 7 != 0, Scaled.from_float(np.full(count, 3.0), f.coef_bits))
    # the model, array-at-a-time
    x = fa.chord_x(na, nb)
    k = fa.arc_coefficient(x, fa.clamp_step(inv), cfg.method)
    dd = fa.short_offset(d, inv)
    n0, d1 = fa.arc_start(na, nb, dd, k, cfg.method)
    c1, _ = fa.recurrence_coefficients(k, cfg.method)
    first = arc_prologue(n0, d1, cfg.method.form, c1, cfg.method.lookahead, fa.ops)
    _, phase = phase_states(first, cfg.method.form, fa.ops)
    want = np.concatenate([n0, d1, first.reshape(count, -1), phase.reshape(count, -1)], axis=1)

    sw = st.width
    sa = [Signal(signed(sw), name=f"a{i}") for i in range(3)]
    sb = [Signal(signed(sw), name=f"b{i}") for i in range(3)]
    sd = Signal(unsigned(f.offset_frac + 1))
    sim_, sie = Signal(unsigned(f.coef_bits)), Signal(signed(EXP_BITS))

    def build(m):
        al = ArcLogic(m, cfg)
        inv_s = SValue(sim_, sie, f.coef_bits)
        xk = al.chord_x(sa, sb)
        kk = al.arc_coefficient(xk, inv_s.minimum_one())
        o0, o1 = al.arc_start(sa, sb, al.short_offset(sd, inv_s), kk)
        cc1, _ = al.recurrence_coefficients(kk)
        fst, ph = al.prologue(o0, o1, cc1)
        outs = o0 + o1 + [v for lanes in fst for v in lanes] + [v for lanes in ph for v in lanes]
        return [comb(m, v, signed(64)) for v in outs]

    inputs = {**{f"a{i}": sa[i] for i in range(3)}, **{f"b{i}": sb[i] for i in range(3)},
              "d": sd, "im": sim_, "ie": sie}
    cases = [{**{f"a{i}": int(na[c, i]) for i in range(3)},
              **{f"b{i}": int(nb[c, i]) for i in range(3)},
              "d": int(d[c]), "im": int(inv.mant[c]), "ie": int(inv.exp[c])} for c in range(count)]
    got = np.array(evaluate(build, inputs, cases))
    np.testing.assert_array_equal(got, want)


def test_the_corrected_polynomial_changes_the_coefficients_compared():
    """On the arcs the comparison above draws, the corrected setup's ``k``
    differs from formula (1)'s: the polynomial's logic is compared, not a
    path that happens to give formula (1)'s words."""
    cfg = CFGS["corrected-direct-p4"]
    assert cfg.method.setup is SetupFormula.CORRECTED
    fa = FixedArith(cfg)
    rng = np.random.default_rng(len("corrected-direct-p4"))
    nrm = random_cone_normals(rng, 60, 15.0)
    na, nb = cfg.formats.state.quantise(nrm[:, 0]), cfg.formats.state.quantise(nrm[:, 1])
    x = fa.chord_x(na, nb)
    inv = Scaled.from_float(np.full(60, 0.1), cfg.formats.coef_bits)
    paper = dataclasses.replace(cfg.method, setup=SetupFormula.PAPER)
    k_c = fa.arc_coefficient(x, inv, cfg.method)
    k_p = fa.arc_coefficient(x, inv, paper)
    assert np.count_nonzero(k_c.mant != k_p.mant) > 50


@pytest.mark.parametrize("lane_shape, factor_shape, form", [
    (signed(25), unsigned(18), "difference"),  # the default: 17 + 8 bits by 17 + 1
    (signed(30), unsigned(24), "difference"),  # wide: 2 x 2 chunks
    (signed(36), unsigned(27), "difference"),  # three lane chunks; 64 bits, as int64 holds
    (signed(18), unsigned(17), "difference"),  # one chunk each: one multiplier
    (signed(19), unsigned(1), "difference"),  # a one-bit factor selects
    (signed(25), signed(26), "direct"),  # the direct form's signed 2c
], ids=lambda v: str(v))
def test_partial_products_sum_to_the_product(lane_shape, factor_shape, form):
    """The loop's multiply in two stages (lookahead >= 8): every lane times
    every factor, extremes and chunk boundaries included, equals the product."""
    cfg = PipelineConfig().replace(method={"form": form, "lookahead": 8})
    lane, factor = Signal(lane_shape), Signal(factor_shape)

    def build(m):
        al = ArcLogic(m, cfg)
        words, layout = al.partial_products([lane], {"c2" if form == "direct" else "mant": factor})
        # the register between the stages: the packed word as the loop holds it
        held = Signal(len(words[0]))
        m.d.comb += held.eq(words[0])
        out = Signal(signed(len(lane) + len(factor) + 1))
        m.d.comb += out.eq(al.sum_partials([held], layout)[0])
        return out

    def edges(shape):
        lo, hi = (-(1 << (shape.width - 1)), (1 << (shape.width - 1)) - 1) if shape.signed \
            else (0, (1 << shape.width) - 1)
        near = [(1 << b) + d for b in (16, 17, 18, 34, 35) for d in (-1, 0, 1)]
        return [v for v in [lo, hi, 0, 1, -1, *near, *(-x for x in near)] if lo <= v <= hi], lo, hi

    rng = np.random.default_rng(lane_shape.width * 64 + factor_shape.width)
    (la, llo, lhi), (fa, flo, fhi) = edges(lane_shape), edges(factor_shape)
    cases = [{"lane": a, "factor": b} for a in la for b in fa]
    cases += [{"lane": int(a), "factor": int(b)} for a, b in zip(
        rng.integers(llo, lhi, size=300, endpoint=True),
        rng.integers(flo, fhi, size=300, endpoint=True), strict=True)]
    got = evaluate(build, {"lane": lane, "factor": factor}, cases)
    assert got == [c["lane"] * c["factor"] for c in cases]
