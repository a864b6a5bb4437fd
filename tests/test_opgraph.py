"""The operation graph (model/opgraph.py): its integers against the model's
own arithmetic, its ranges against the values it takes."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from arcshade.model.fixed import Rounding, Scaled, WidthError, shift_round
from arcshade.model.opgraph import (
    Graph,
    GraphError,
    ScaledNode,
    div,
    divmod_floor,
    evaluate,
    isqrt_of,
    mux,
    rem,
)
from hypothesis import given
from hypothesis import strategies as st

BITS = 18
EXP = (-60, 10)


def scaled_inputs(g: Graph, name: str, bits: int = BITS) -> ScaledNode:
    return ScaledNode(g.input(f"{name}.m", 0, (1 << bits) - 1),
                      g.input(f"{name}.e", *EXP), bits)


def random_scaled(rng, count, bits=BITS):
    m = rng.integers(1 << (bits - 1), 1 << bits, size=count)
    m[: count // 10] = 0
    m[count // 10 : count // 5] = 1 << (bits - 1)  # powers of two
    m[count // 5 : count // 4] = (1 << bits) - 1  # the largest mantissa
    e = np.where(m == 0, 0, rng.integers(EXP[0], EXP[1] + 1, size=count))
    return Scaled(m.astype(np.int64), e.astype(np.int64), bits)


#: each graph operation beside the model's: (name, graph op, model op)
SCALED_OPS = [
    ("mul", lambda x, y: x.mul(y), lambda x, y: x.mul(y)),
    ("div", lambda x, y: x.div(y), lambda x, y: x.div(y)),
    ("recip", lambda x, y: x.recip(), lambda x, y: x.recip()),
    ("sqrt", lambda x, y: x.sqrt(), lambda x, y: x.sqrt()),
    ("one_minus_quarter", lambda x, y: x.one_minus_quarter(), lambda x, y: x.one_minus_quarter()),
    ("minimum_one", lambda x, y: x.minimum_one(), lambda x, y: x.minimum_one()),
    ("times_pow2", lambda x, y: x.times_pow2(-3), lambda x, y: x.times_pow2(-3)),
]


@functools.cache
def scaled_graph(name: str) -> Graph:
    graph_op = next(op for n, op, _ in SCALED_OPS if n == name)
    g = Graph()
    r = graph_op(scaled_inputs(g, "x"), scaled_inputs(g, "y"))
    g.output("m", r.mant)
    g.output("e", r.exp)
    return g


@pytest.mark.parametrize("name, graph_op, model_op", SCALED_OPS, ids=[o[0] for o in SCALED_OPS])
@given(seed=st.integers(0, 2**32 - 1))
def test_scaled_ops_equal_the_model(name, graph_op, model_op, seed):
    """Every Scaled operation, built as a graph and evaluated, gives the
    model's mantissas and exponents; every node stays within its range."""
    rng = np.random.default_rng(seed)
    g = scaled_graph(name)
    x, y = random_scaled(rng, 400), random_scaled(rng, 400)
    out = evaluate(g, {"x.m": x.mant, "x.e": x.exp, "y.m": y.mant, "y.e": y.exp}, check=True)
    want = model_op(x, y)
    assert np.array_equal(out["m"], want.mant)
    assert np.array_equal(out["e"], want.exp)


@given(seed=st.integers(0, 2**32 - 1), scale=st.integers(-80, 20), top=st.integers(1, 48))
def test_from_int_equals_the_model(seed, scale, top):
    """Normalisation of integers of any length up to ``top`` bits, zero and
    exact powers of two among them."""
    rng = np.random.default_rng(seed)
    g = Graph()
    v = g.input("v", 0, (1 << top) - 1)
    r = ScaledNode.from_int(v, scale, BITS)
    g.output("m", r.mant)
    g.output("e", r.exp)
    vals = rng.integers(0, 1 << top, size=300)
    vals[:3] = [0, 1, (1 << top) - 1]
    vals[3:10] = 1 << rng.integers(0, top, size=7)
    out = evaluate(g, {"v": vals}, check=True)
    want = Scaled.from_int(vals, scale, BITS)
    assert np.array_equal(out["m"], want.mant) and np.array_equal(out["e"], want.exp)


@given(seed=st.integers(0, 2**32 - 1), rounding=st.sampled_from(list(Rounding)))
def test_scale_fixed_and_to_fixed_equal_the_model(seed, rounding):
    rng = np.random.default_rng(seed)
    g = Graph()
    x = scaled_inputs(g, "x")
    v = g.input("v", -(1 << 26), 1 << 26)
    g.output("scaled", x.scale_fixed(v, rounding))
    g.output("fixed", x.to_fixed(23, 40, rounding))
    s = random_scaled(rng, 400)
    vals = rng.integers(-(1 << 26), (1 << 26) + 1, size=400)
    out = evaluate(g, {"x.m": s.mant, "x.e": s.exp, "v": vals}, check=True)
    assert np.array_equal(out["scaled"], s.scale_fixed(vals, rounding))
    small = s.to_float() < 2.0**16  # what 40 bits of 23 fraction bits hold
    assert np.array_equal(out["fixed"][small], s.to_fixed(23, rounding)[small])


@given(a=st.integers(-(2**30), 2**30), b=st.integers(-(2**30), 2**30),
       k=st.integers(0, 40), rounding=st.sampled_from(list(Rounding)))
def test_primitive_ops_and_their_ranges(a, b, k, rounding):
    """Each primitive against Python's integers, and its range containing
    its value, on inputs whose range is the single value or a wide one."""
    for lo_a, hi_a in ((a, a + 1), (-(2**31), 2**31)):
        g = Graph()
        x = g.input("x", lo_a, hi_a)
        y = g.input("y", -(2**31), 2**31)
        s = g.input("s", 0, 62)
        nonneg = g.input("n", 0, 2**40)
        pos = g.input("p", 1, 2**20)
        outs = {
            "add": x + y, "sub": x - y, "neg": -x, "mul": x * y, "lt": x.lt(y), "eq": x.eq(y),
            "shr": x.shr(k, rounding), "shl": x << 3, "bit": x.bit(k),
            "shr_var": x.shr(s, rounding), "shl_var": nonneg.shl_var(s, 50),
            "div": div(nonneg, pos), "isqrt": isqrt_of(nonneg), "mux": mux(x.lt(0), y, 7),
            "rem": rem(nonneg, pos), "floor_q": divmod_floor(x, pos)[0],
            "floor_r": divmod_floor(x, pos)[1],
        }
        for name, n in outs.items():
            g.output(name, n)
        n_val, p_val = abs(a) * 1000, abs(b) % (2**20) + 1
        got = evaluate(g, {"x": a, "y": b, "s": k, "n": n_val, "p": p_val}, check=True)
        want = {
            "add": a + b, "sub": a - b, "neg": -a, "mul": a * b, "lt": int(a < b),
            "eq": int(a == b), "shr": int(shift_round(np.int64(a), k, rounding)),
            "shl": a << 3, "bit": (a >> k) & 1, "shr_var": int(shift_round(np.int64(a), k,
                                                                               rounding)),
            "shl_var": (n_val << k) % (1 << 50), "div": n_val // p_val,
            "isqrt": math.isqrt(n_val), "mux": b if a < 0 else 7,
            "rem": n_val % p_val, "floor_q": a // p_val, "floor_r": a % p_val,
        }
        assert {k_: int(v) for k_, v in got.items()} == want


def test_nodes_are_formed_once_and_constants_fold():
    g = Graph()
    x = g.input("x", 0, 100)
    assert (x + 1) is (x + 1)
    assert (g.const(3) * 4).op == "const" and (g.const(3) * 4).lo == 12
    assert x.shr(0) is x and (x << 0) is x


def test_refuses_what_hardware_cannot_do():
    g = Graph()
    x = g.input("x", -5, 100)
    with pytest.raises(GraphError, match="divisor"):
        div(g.input("n", 0, 10), x)
    with pytest.raises(GraphError, match="negative"):
        isqrt_of(x)
    with pytest.raises(GraphError, match="shift"):
        x.shr(x)
    with pytest.raises(WidthError, match="int64"):
        big = g.input("big", 0, 2**40)
        _ = big * big
    with pytest.raises(GraphError, match="outside its range"):
        g.output("y", x + 1)
        evaluate(g, {"x": 101, "n": 0, "big": 0})


def test_a_divisor_guarded_against_zero_is_at_least_one():
    """``mux(m == 0, 1, m)``: the range of the selected ``m`` excludes 0."""
    g = Graph()
    m = g.input("m", 0, 255)
    guarded = mux(m.eq(0), 1, m)
    assert (guarded.lo, guarded.hi) == (1, 255)
    assert div(g.const(1 << 16), guarded).hi == 1 << 16
