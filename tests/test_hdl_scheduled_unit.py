"""Scheduled units (model/schedule.py, hdl/scheduled_unit.py): the schedule
keeps its promises, and its logic gives the graph's integers, in the cycle
the schedule says, under backpressure."""

from __future__ import annotations

import dataclasses
import shutil

import numpy as np
import pytest
from amaranth.back import verilog
from arcshade.hdl.scheduled_unit import ScheduledUnit
from arcshade.model.fixed import Rounding
from arcshade.model.opgraph import (
    Graph,
    ScaledNode,
    bitlen,
    div,
    divmod_floor,
    evaluate,
    isqrt_of,
    mux,
)
from arcshade.model.schedule import (
    BUDGET_NS,
    FEWEST,
    ScheduleError,
    Slot,
    Units,
    delay_ns,
    least_interval,
    mul_class,
    schedule,
    split_adder,
    split_rounding,
    unit_uses,
)
from arcshade.sim.verilog import LINT_WAIVERS

from .rtl_util import mismatches, run_unit

pytestmark = pytest.mark.rtl

BITS = 18


def every_kind() -> Graph:
    """A graph with every operation and unit kind: Scaled arithmetic (a
    quotient, a root, products, normalising shifts), products of one, two
    and four tiles, signed and unsigned, shifts of each rounding, adders and
    roundings split over two cycles, floor division and remainders, and an
    output that is an input."""
    g = Graph()
    x = ScaledNode(g.input("xm", 0, (1 << BITS) - 1), g.input("xe", -60, 10), BITS)
    y = ScaledNode(g.input("ym", 0, (1 << BITS) - 1), g.input("ye", -60, 10), BITS)
    v = g.input("v", -(1 << 26), 1 << 26)
    s = g.input("s", 0, 40)
    r = x.div(y).mul(x).sqrt()
    g.output("m", r.mant)
    g.output("e", r.exp)
    g.output("scaled", y.scale_fixed(v))
    g.output("quarter", x.one_minus_quarter().mant)
    g.output("square", v * v)  # 4 signed tiles
    g.output("wide", (v + (1 << 26)) * x.mant)  # 2 unsigned by 1
    for rnd in Rounding:
        g.output(f"shr_{rnd.value}", v.shr(s, rnd))
    g.output("shl", x.mant.shl_var(s, 50))
    g.output("root", isqrt_of((v + (1 << 26)) * 3))
    g.output("quotient", div(g.const(1 << 40), mux(y.mant.eq(0), 1, y.mant)))
    g.output("length", bitlen(x.mant))
    g.output("low_signed", (v >> 20).low(10))  # a negative word's low bits, sign-filled
    # words too wide for one cycle's carry chain: split adders and roundings
    big = g.input("big", -(2**58), 2**58)
    g.output("wide_sum", big + (big - v))
    g.output("wide_round", big.shr(s, Rounding.CONVERGENT))
    g.output("wide_half", big.shr(s, Rounding.HALF_UP))
    q, r = divmod_floor(v, mux(y.mant.eq(0), 1, y.mant))
    g.output("floor_q", q)
    g.output("floor_r", r)
    g.output("same", v)
    return g


def random_inputs(g: Graph, rng, count: int) -> dict:
    out = {}
    for name, n in g.inputs.items():
        out[name] = rng.integers(n.lo, n.hi + 1, size=count)
    for m, e in (("xm", "xe"), ("ym", "ye")):
        out[m] = np.where(rng.random(count) < 0.1, 0, out[m] | (1 << (BITS - 1)))
        out[e] = np.where(out[m] == 0, 0, out[e])
    return out


UNITS = [Units(1, 1, 1), Units(2, 1, 1), Units(3, 2, 2)]


@pytest.fixture(scope="module")
def graph():
    return every_kind()


@pytest.mark.parametrize("units", UNITS, ids=str)
def test_schedule_keeps_units_and_budget(graph, units):
    """No unit kind has more units than given, no unit two nodes in one
    cycle, no cycle more chained logic than the budget (``check``), and the
    outputs come in the schedule's length."""
    assert any(split_adder(n, BUDGET_NS) for n in graph.live())
    assert any(split_rounding(n, BUDGET_NS) for n in graph.live())
    sched = schedule(graph, units)
    sched.check()
    for kind in {s.unit[0] for s in sched.slots.values() if s.unit}:
        assert len({s.unit for s in sched.slots.values() if s.unit and s.unit[0] == kind}) \
            <= units.count(kind) == sched.counts[kind]
    assert max(s.arrival_ns for s in sched.slots.values()) <= BUDGET_NS
    assert sched.interval == sched.length + 1
    assert sched.length == 1 + max(sched.slots[n.index].cycle for n in graph.outputs.values())


def test_schedule_uses_the_units_it_is_given(graph):
    """Products of a class start on as many units at once as it has: one at
    a time with one multiplier a class, side by side with three."""
    def most_at_once(sched):
        starts: dict = {}
        for n in graph.live():
            if n.kind == "mul":
                s = sched.slots[n.index]
                starts.setdefault((mul_class(n), s.start), set()).add(s.unit)
        return max(len(units) for units in starts.values())

    assert most_at_once(schedule(graph, Units(1, 1, 1))) == 1
    assert 1 < most_at_once(schedule(graph, Units(3, 2, 2))) <= 3


def corrupted(sched, index, **change):
    bad = dataclasses.replace(sched, slots=dict(sched.slots))
    bad.slots[index] = dataclasses.replace(bad.slots[index], **change)
    return bad


def test_check_refuses_a_broken_schedule(graph):
    sched = schedule(graph, Units(1, 1, 1))
    live = graph.live()
    s = sched.slots
    product = next(n for n in live if n.kind == "mul" and s[n.args[0].index].cycle > 0)

    def pushed(n):  # chained logic the budget pushed into the next cycle
        c = s[n.index].start - 1
        return n.kind == "alu" and c >= 0 and all(s[a.index].cycle <= c for a in n.args) and any(
            s[a.index].cycle == c for a in n.args)

    chained = next(n for n in live if pushed(n))
    early = s[chained.index].start - 1
    arrival = max(sched.read_ns(a, early) for a in chained.args) + delay_ns(chained)
    divide = next(n for n in live if n.op == "div")
    other = next(n for n in live if n.op == "div" and n is not divide)
    with pytest.raises(ScheduleError, match="before it is formed"):
        corrupted(sched, product.index, start=s[product.args[0].index].cycle - 1,
                  cycle=s[product.args[0].index].cycle + 1).check()
    with pytest.raises(ScheduleError, match="over"):
        corrupted(sched, chained.index, start=early, cycle=early, arrival_ns=arrival).check()
    with pytest.raises(ScheduleError, match="taken"):
        o = s[other.index]
        shift = s[divide.index].start - o.start
        corrupted(sched, other.index, start=o.start + shift, cycle=o.cycle + shift,
                  busy=tuple(c + shift for c in o.busy)).check()
    with pytest.raises(ScheduleError, match="reservation is not its start"):
        corrupted(sched, divide.index, start=s[divide.index].start + 1,
                  cycle=s[divide.index].cycle + 1).check()
    with pytest.raises(ScheduleError, match="not one of the units"):
        corrupted(sched, divide.index, unit=("div", 5)).check()
    assert isinstance(s[divide.index], Slot)


@pytest.mark.parametrize("units", UNITS[:2], ids=str)
def test_unit_gives_the_graphs_integers_in_the_scheduled_cycle(graph, units):
    """Every output word equals :func:`evaluate` on every run, under random
    stalls of both streams; each run's outputs are first offered
    ``length + 1`` cycles after its inputs are taken, the latency the cycle
    model reads; and a corrupted expectation is caught."""
    sched = schedule(graph, units)
    count = 24
    cases = random_inputs(graph, np.random.default_rng(7), count)
    want = evaluate(graph, cases)
    got, starts, offered = run_unit(sched, cases, count, seed=3)
    assert mismatches(got, want) == []
    assert [o - s for s, o in zip(starts, offered, strict=True)] == [sched.length + 1] * count
    bad = {k: v.copy() for k, v in want.items()}
    bad["m"][5] ^= 1
    assert mismatches(got, bad) == ["m"]


@pytest.mark.skipif(shutil.which("verilator") is None, reason="verilator not installed")
def test_unit_verilog_lints_clean(graph, tmp_path):
    import subprocess

    path = tmp_path / "unit.v"
    dut = ScheduledUnit(schedule(graph, Units(1, 1, 1)))
    path.write_text(verilog.convert(dut, name="unit"))
    waivers = [f"-Wno-{w}" for w in LINT_WAIVERS]
    r = subprocess.run(["verilator", "--lint-only", "-Wall", *waivers, "--top-module", "unit",
                        str(path)], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


@pytest.mark.parametrize("extra", [0, 3], ids=["least", "least+3"])
def test_modulo_schedule_overlaps_runs_bit_exact(graph, extra):
    """A modulo schedule at its least interval (and a longer one): unit
    reservations never meet modulo the interval (``check``); runs overlap,
    start on the interval's grid, one every interval when nothing stalls;
    under stalls every word still equals :func:`evaluate`, offered
    ``length + 1`` cycles after its run's input transfer or, queued, once
    the earlier runs' are taken."""
    units = Units(2, 1, 1)
    ii = least_interval(graph, units) + extra
    sched = schedule(graph, units, interval=ii)
    sched.check()
    assert sched.interval == ii < sched.length
    with pytest.raises(ScheduleError, match="need"):
        schedule(graph, units, interval=least_interval(graph, units) - 1)
    count = 16
    cases = random_inputs(graph, np.random.default_rng(8), count)
    want = evaluate(graph, cases)
    queue = -(-(sched.length + 1) // ii) + 1
    got, starts, offered = run_unit(sched, cases, count, seed=4, valid_p=1.0, ready_p=1.0,
                                    queue=queue)
    assert mismatches(got, want) == []
    assert np.all(np.diff(starts) == ii) and starts[0] % ii == 0
    assert [o - s for s, o in zip(starts, offered, strict=True)] == [sched.length + 1] * count
    fewest = schedule(graph, FEWEST, interval=ii)
    assert all(fewest.counts[k] == -(-u // ii) for k, u in unit_uses(graph).items())
    got, starts, offered = run_unit(sched, cases, count, seed=6, queue=2)
    assert mismatches(got, want) == []
    assert all(s % ii == 0 for s in starts)
    # queued behind an earlier run's outputs, a run's are offered later
    waits = [o - s for s, o in zip(starts, offered, strict=True)]
    assert min(waits) == sched.length + 1
