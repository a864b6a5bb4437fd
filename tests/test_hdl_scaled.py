"""Scaled-word logic (hdl/scaled.py) against the model's Scaled operations,
as integers."""

from __future__ import annotations

import math
import random
import zlib

import numpy as np
import pytest
from amaranth.hdl import Signal, signed, unsigned
from arcshade.hdl.scaled import EXP_BITS, SValue, isqrt
from arcshade.model.fixed import Scaled
from arcshade.model.fixed import isqrt as model_isqrt

from .rtl_util import comb, evaluate

pytestmark = pytest.mark.rtl

BITS = 18


def random_scaled(rng, count, bits=BITS, lo=-60, hi=10):
    m = rng.integers(1 << (bits - 1), 1 << bits, size=count)
    m[: count // 10] = 0
    m[count // 10 : count // 5] = 1 << (bits - 1)  # exact powers of two
    e = rng.integers(lo, hi, size=count)
    e = np.where(m == 0, 0, e)
    return Scaled(m.astype(np.int64), e.astype(np.int64), bits)


def run_op(op_model, op_hdl, nargs, rng, count=300):
    args = [random_scaled(rng, count) for _ in range(nargs)]
    sigs = [(Signal(unsigned(BITS), name=f"m{k}"), Signal(signed(EXP_BITS), name=f"e{k}"))
            for k in range(nargs)]

    def build(m):
        r = op_hdl(m, *[SValue(a, b, BITS) for a, b in sigs])
        return [comb(m, r.mant, unsigned(BITS)), comb(m, r.exp, signed(EXP_BITS))]

    inputs = {}
    for k, (a, b) in enumerate(sigs):
        inputs[f"m{k}"], inputs[f"e{k}"] = a, b
    cases = [{**{f"m{k}": int(args[k].mant[i]) for k in range(nargs)},
              **{f"e{k}": int(args[k].exp[i]) for k in range(nargs)}} for i in range(count)]
    got = np.array(evaluate(build, inputs, cases))
    want = op_model(*args)
    np.testing.assert_array_equal(got[:, 0], want.mant)
    np.testing.assert_array_equal(got[:, 1], want.exp)


@pytest.mark.parametrize("name", ["mul", "div", "recip", "sqrt", "one_minus_quarter",
                                  "minimum_one", "times_pow2"])
def test_scaled_op_matches_model(name):
    # a seed of the name's bytes: str hashes change from process to process
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    model = {
        "mul": lambda a, b: a.mul(b), "div": lambda a, b: a.div(b),
        "recip": lambda a: a.recip(), "sqrt": lambda a: a.sqrt(),
        "one_minus_quarter": lambda a: a.one_minus_quarter(),
        "minimum_one": lambda a: a.minimum_one(), "times_pow2": lambda a: a.times_pow2(-3),
    }[name]
    hdl = {
        "mul": lambda m, a, b: a.mul(m, b), "div": lambda m, a, b: a.div(m, b),
        "recip": lambda m, a: a.recip(m), "sqrt": lambda m, a: a.sqrt(m),
        "one_minus_quarter": lambda m, a: a.one_minus_quarter(m),
        "minimum_one": lambda m, a: a.minimum_one(), "times_pow2": lambda m, a: a.times_pow2(-3),
    }[name]
    run_op(model, hdl, 2 if name in ("mul", "div") else 1, rng)


EXHAUSTIVE_OPS = {  # name: (model, RTL, operands)
    "mul": (lambda a, b: a.mul(b), lambda m, a, b: a.mul(m, b), 2),
    "div": (lambda a, b: a.div(b), lambda m, a, b: a.div(m, b), 2),
    "recip": (lambda a: a.recip(), lambda m, a: a.recip(m), 1),
    "sqrt": (lambda a: a.sqrt(), lambda m, a: a.sqrt(m), 1),
}


@pytest.mark.parametrize("bits", [3, 4, 7])
@pytest.mark.parametrize("name", sorted(EXHAUSTIVE_OPS))
def test_normalising_ops_match_model_on_every_mantissa(name, bits):
    """Every normalised mantissa and zero (every pair, for two operands), at
    an odd and an even exponent: results at both of the bit lengths that
    ``from_int_of_length`` selects between, and those whose rounding carries
    into a new bit."""
    model, hdl, nargs = EXHAUSTIVE_OPS[name]
    mants = np.array([0, *range(1 << (bits - 1), 1 << bits)], dtype=np.int64)
    grid = np.meshgrid(*([mants] * nargs), np.array([5, -8]), indexing="ij")
    ms, exps = [g.ravel() for g in grid[:-1]], grid[-1].ravel()
    args = [Scaled(mt, np.where(mt == 0, 0, exps - 3 * k), bits) for k, mt in enumerate(ms)]
    want = model(*args)
    sigs = [(Signal(unsigned(bits), name=f"m{k}"), Signal(signed(EXP_BITS), name=f"e{k}"))
            for k in range(nargs)]

    def build(m):
        r = hdl(m, *[SValue(a, e, bits) for a, e in sigs])
        return [comb(m, r.mant, unsigned(bits)), comb(m, r.exp, signed(EXP_BITS))]

    inputs = {label: sig for k, (mant, exp) in enumerate(sigs)
              for label, sig in ((f"m{k}", mant), (f"e{k}", exp))}
    cases = [{**{f"m{k}": int(a.mant[i]) for k, a in enumerate(args)},
              **{f"e{k}": int(a.exp[i]) for k, a in enumerate(args)}} for i in range(len(exps))]
    got = np.array(evaluate(build, inputs, cases))
    np.testing.assert_array_equal(got[:, 0], want.mant)
    np.testing.assert_array_equal(got[:, 1], want.exp)


def test_from_int_matches_model():
    rng = np.random.default_rng(4)
    v = rng.integers(0, 1 << 50, size=400) >> rng.integers(0, 50, size=400)
    scale = rng.integers(-40, 10, size=400)
    sv, ss = Signal(unsigned(50)), Signal(signed(8))

    def build(m):
        r = SValue.from_int(m, sv, ss, BITS)
        return [comb(m, r.mant, unsigned(BITS)), comb(m, r.exp, signed(EXP_BITS))]

    got = np.array(evaluate(build, {"v": sv, "s": ss},
                            [{"v": int(a), "s": int(b)} for a, b in zip(v, scale, strict=True)]))
    want = Scaled.from_int(v, scale, BITS)
    np.testing.assert_array_equal(got[:, 0], want.mant)
    np.testing.assert_array_equal(got[:, 1], want.exp)


def test_to_fixed_and_scale_fixed_match_model():
    rng = np.random.default_rng(5)
    a = random_scaled(rng, 300, lo=-50, hi=-10)
    v = rng.integers(-(1 << 24), 1 << 24, size=300)
    sm, se, sv = Signal(unsigned(BITS)), Signal(signed(EXP_BITS)), Signal(signed(25))

    def build(m):
        s = SValue(sm, se, BITS)
        return [comb(m, s.to_fixed(30), signed(64)), comb(m, s.scale_fixed(sv), signed(64))]

    got = np.array(evaluate(build, {"m": sm, "e": se, "v": sv},
                            [{"m": int(a.mant[i]), "e": int(a.exp[i]), "v": int(v[i])}
                             for i in range(300)]))
    np.testing.assert_array_equal(got[:, 0], a.to_fixed(30))
    np.testing.assert_array_equal(got[:, 1], a.scale_fixed(v))


@pytest.mark.parametrize("bits", [126, 130])
def test_isqrt_wider_than_a_node_is_exact(bits):
    """Roots of words wider than a node's cap at ``WORD_BITS``: each step's
    difference, whose sign is its comparison, keeps its whole width."""
    rng = random.Random(bits)
    vals = [rng.getrandbits(bits) for _ in range(30)] + [(1 << bits) - 1, 0, 1]
    vals += [r * r + e for r in (rng.getrandbits(bits // 2) for _ in range(4)) for e in (-1, 0)]
    sv = Signal(unsigned(bits))
    got = evaluate(lambda m: comb(m, isqrt(m, sv), unsigned(bits // 2)), {"v": sv},
                   [{"v": x} for x in vals])
    assert got == [math.isqrt(x) for x in vals]


def test_isqrt_matches_model():
    rng = np.random.default_rng(6)
    v = rng.integers(0, 1 << 40, size=300)
    v[:20] = np.arange(20) ** 2
    sv = Signal(unsigned(40))
    got = evaluate(lambda m: comb(m, isqrt(m, sv), unsigned(20)), {"v": sv},
                   [{"v": int(x)} for x in v])
    assert got == model_isqrt(v).tolist()
