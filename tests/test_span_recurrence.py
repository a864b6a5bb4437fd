"""The span unit in the Amaranth simulator: every pixel equal to the golden
model as integers, and in the cycle the timing contract says."""

from __future__ import annotations

import numpy as np
import pytest
from arcshade.hdl.span_recurrence import SpanRecurrence
from arcshade.model.config import PipelineConfig
from arcshade.model.golden import golden
from arcshade.sim.pysim import run_stream
from arcshade.sim.stimulus import expected_pixels, span_starts

from .conftest import frame_of, random_triangles

pytestmark = pytest.mark.rtl


def small_frame(seed=3, count=6, width=48, max_size=30):
    rng = np.random.default_rng(seed)
    return frame_of(random_triangles(rng, count, width, 32, min_size=3, max_size=max_size))


def frame_for(cfg, seed=3, max_size=30):
    """:func:`small_frame` with spans longer than the prologue's ``2p``
    steps, so that the loop runs."""
    p = cfg.method.lookahead
    return small_frame(seed, width=max(48, 6 * p), max_size=max(max_size, 5 * p))


def check(cfg, frame, tmp_path, ready=1.0, seed=0):
    gold = golden(frame, cfg)
    recs = span_starts(frame, cfg, gold)
    want = expected_pixels(frame, gold)
    dut = SpanRecurrence(cfg)
    vcd = tmp_path / "span_recurrence.vcd"
    run = run_stream(dut, recs, ready=ready, seed=seed, expect=len(want))
    got = np.array([[o["tri"], o["x"], o["y"], *o["lanes"]] for o in run.outputs]).reshape(-1, 6)
    if got.shape != want.shape or not np.array_equal(got, want):
        run_stream(SpanRecurrence(cfg), recs, ready=ready, seed=seed, expect=len(want), vcd=vcd)
        bad = np.flatnonzero((got != want[: len(got)]).any(axis=1)) if len(got) else [0]
        pytest.fail(f"{len(got)} of {len(want)} pixels; first mismatch at {bad[:5]}; "
                    f"waveform in {vcd}")
    return run, recs


CONFIGS = {
    "default": PipelineConfig(),
    "narrow": PipelineConfig().replace(formats={"normal_frac": 9, "guard_bits": 3,
                                                "diff_guard_bits": 2, "coef_bits": 12}),
    "wide": PipelineConfig().replace(formats={"normal_frac": 18, "guard_bits": 10,
                                              "coef_bits": 24, "rounding": "convergent"}),
    "direct": PipelineConfig().replace(method={"form": "direct"}),
    "p1": PipelineConfig().replace(method={"lookahead": 1}),
    "p4": PipelineConfig().replace(method={"lookahead": 4}, timing={"pixel_latency": 1}),
    # the prologue from shift registers, with spans shorter and longer than it
    "p8": PipelineConfig().replace(method={"lookahead": 8}),
    "p8-direct": PipelineConfig().replace(method={"lookahead": 8, "form": "direct"}),
    # the loop's multiply in 2 x 2 partial products (30-bit lanes, 24-bit k)
    "p8-wide": PipelineConfig().replace(method={"lookahead": 8},
                                        formats={"normal_frac": 18, "guard_bits": 10,
                                                 "coef_bits": 24}),
    "p16-convergent": PipelineConfig().replace(method={"lookahead": 16},
                                               formats={"rounding": "convergent"}),
}


@pytest.mark.parametrize("name", list(CONFIGS))
def test_span_unit_is_bit_exact(name, tmp_path):
    check(CONFIGS[name], frame_for(CONFIGS[name]), tmp_path)


#: the timing contract at every form of the control: plain (default), and
#: registered a step ahead (p4 with the rounding in the first output stage,
#: p8 with it in the second, at pixel latency 2 and 4, and p16)
TIMED = {**{k: CONFIGS[k] for k in ("default", "p4", "p8", "p16-convergent")},
         "p8-latency-2": PipelineConfig().replace(method={"lookahead": 8},
                                                  timing={"pixel_latency": 2})}


@pytest.mark.parametrize("name", list(TIMED))
def test_span_unit_timing(name, tmp_path):
    """Span starts always available: step t of span s happens in cycle
    1 + (steps of the spans before s) + t, and its pixel leaves
    pixel_latency cycles later."""
    cfg = TIMED[name]
    run, recs = check(cfg, frame_for(cfg), tmp_path)
    want = []
    begin = 1
    for r in recs:
        want += [begin + t + cfg.timing.pixel_latency for t in range(r["hidden"], r["steps"])]
        begin += r["steps"]
    assert run.out_cycles == want


@pytest.mark.parametrize("name", ["default", "p4", "p8", "p16-convergent"])
def test_backpressure_loses_nothing(name, tmp_path):
    """o.ready at random (40 % of cycles): the same pixels, in order (from
    lookahead 4 with the control registered and a skid register)."""
    check(CONFIGS[name], frame_for(CONFIGS[name], seed=5, max_size=40), tmp_path,
          ready=0.4, seed=11)
