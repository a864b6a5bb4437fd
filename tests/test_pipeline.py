"""The whole RTL pipeline in the Amaranth simulator: every pixel equal to the
golden model as integers, every pixel in the cycle the cycle model predicts,
on random and hard-case streams, for several configurations."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from arcshade.model.config import PipelineConfig
from arcshade.model.cycles import cycle_model, pipeline_cycles
from arcshade.model.geometry import Frame
from arcshade.model.golden import golden
from arcshade.model.row_graph import row_latency
from arcshade.model.scenes import ScreenTriangles
from arcshade.model.setup_graph import setup_latency
from arcshade.sim.cosim import compare, run_pysim

from .conftest import random_cone_normals
from .hard_cases import CONFIGS, stream

pytestmark = pytest.mark.rtl


def check(cfg, scene, tmp_path, ready=1.0):
    sb = cfg.formats.subpixel_bits
    verts = scene.quantised_verts(sb)
    frame = Frame.build(verts, scene.normals, scene.width, scene.height, sb)
    gold = golden(frame, cfg)
    cyc = pipeline_cycles(frame, cfg)
    res = run_pysim(frame, verts, scene.normals, cfg, gold, cyc, ready=ready, seed=3)
    if not res.bit_exact or (ready >= 1 and not res.cycle_exact):
        vcd = tmp_path / "pipeline.vcd"
        run_pysim(frame, verts, scene.normals, cfg, gold, cyc, ready=ready, seed=3, vcd=vcd)
        pytest.fail(f"bit exact {res.bit_exact}, cycle exact {res.cycle_exact} "
                    f"({res.cycles_rtl} vs {res.cycles_model}); {res.mismatches}; "
                    f"waveform in {vcd}")
    assert gold.raw.shape[0] > 100
    return frame, res


@pytest.mark.parametrize("name", list(CONFIGS))
def test_pipeline_bit_and_cycle_exact(name, tmp_path):
    cfg, long_span = CONFIGS[name]
    width = 1040 if long_span else 64
    frame, res = check(cfg, stream(width, 28, long_span, seed=len(name), count=3), tmp_path)
    if long_span:
        assert frame.steps.max() >= 1024


def test_latencies_beyond_the_schedules_are_bit_and_cycle_exact(tmp_path):
    """A setup or row latency beyond its schedule's holds the records that
    much longer, in registers after the schedule's last cycle."""
    cfg = CONFIGS["narrow"][0]
    timing = {"setup_cycles": setup_latency(cfg, 64, 28) + 3,
              "row_latency": row_latency(cfg, 64, 28) + 2}
    check(cfg.replace(timing=timing), stream(64, 28, False, seed=2, count=2), tmp_path)


#: the span unit with its control registered, its loop in seven stages and
#: a skid register at its output (docs/rtl.md)
LOOKAHEAD_8 = PipelineConfig().replace(method={"lookahead": 8})


def with_wide_triangles(scene: ScreenTriangles, seed: int, count: int) -> ScreenTriangles:
    """``scene`` and ``count`` random triangles up to 60 pixels wide."""
    rng = np.random.default_rng(seed)
    centre = rng.uniform([20, 10], [44, 18], size=(count, 1, 2))
    verts = centre + rng.uniform([-30, -10], [30, 10], size=(count, 3, 2))
    return ScreenTriangles(scene.width, scene.height, np.concatenate([scene.verts, verts]),
                           np.concatenate([scene.normals, random_cone_normals(rng, count, 20.0)]))


def test_pipeline_at_lookahead_8_bit_and_cycle_exact(tmp_path):
    scene = with_wide_triangles(stream(64, 28, False, seed=4, count=3), seed=4, count=3)
    frame, _ = check(LOOKAHEAD_8, scene, tmp_path)
    assert frame.steps.max() > 2 * 8  # spans past the prologue: the loop runs


@pytest.mark.parametrize("cfg", [PipelineConfig(), LOOKAHEAD_8], ids=["default", "lookahead-8"])
def test_pipeline_under_backpressure(cfg, tmp_path):
    """o.ready at random: the same pixels, in order (cycle counts differ)."""
    scene = stream(64, 28, False, seed=9, count=4)
    if cfg.method.lookahead > 2:
        scene = with_wide_triangles(scene, seed=9, count=2)
    check(cfg, scene, tmp_path, ready=0.5)


def test_a_corrupted_expectation_is_caught():
    want = np.arange(12).reshape(2, 6)
    got = want.copy()
    got[1, 4] += 1
    assert compare(want, got)["count"] == 1
    assert compare(want, got[:1])["count"] == 1


@pytest.mark.parametrize("interval", [12, 6])
def test_setup_flags_the_triangles_the_model_flags(interval):
    """The subdivision criterion (cos psi below the threshold) of the setup
    stage equals the golden model's, triangle by triangle, including a
    triangle exactly at the threshold, at the default interval and at half
    of it (twice the units)."""
    from arcshade.hdl.pipeline import TriangleSetup
    from arcshade.hdl.records import pack
    from arcshade.hdl.triangle_setup import triangle_layout
    from arcshade.sim.stimulus import triangle_records

    from .rtl_util import run_clocked

    cfg = PipelineConfig().replace(timing={"setup_interval": interval})
    scene = stream(64, 28, False, seed=2, count=8)
    rng = np.random.default_rng(2)
    wide = random_cone_normals(rng, 8, 30.0)  # some beyond the 0.77 threshold
    scene = ScreenTriangles(scene.width, scene.height, scene.verts,
                            np.concatenate([scene.normals[:-8], wide]))
    verts = scene.quantised_verts(4)
    frame = Frame.build(verts, scene.normals, scene.width, scene.height, 4)
    want = golden(frame, cfg).interp.subdivide
    words = [pack(triangle_layout(cfg), r) for r in triangle_records(verts, scene.normals, cfg)]
    dut = TriangleSetup(cfg, scene.width, scene.height)
    got = {}

    async def tb(ctx):
        sent = 0
        ctx.set(dut.o.ready, 1)
        while len(got) < len(words):
            ctx.set(dut.i.valid, sent < len(words))
            if sent < len(words):
                ctx.set(dut.i.payload.as_value(), words[sent])
            if ctx.get(dut.o.valid):
                got[ctx.get(dut.o.payload.tri)] = ctx.get(dut.o.payload.subdivide)
            if sent < len(words) and ctx.get(dut.i.ready):
                sent += 1
            await ctx.tick()

    run_clocked(dut, tb)
    assert [got[t] for t in range(len(words))] == want.astype(int).tolist()
    assert 0 < want.sum() < want.size


#: shading effects on the hard-case stream: one diffuse lane; two lanes
#: (diffuse and specular, shininess 5 = 0b101: a squaring stage that does
#: not multiply); normal lanes with per-pixel dot products and every unit
def _effects(kind):
    from arcshade.model.effects import Effects, Term

    light = np.array([0.3, -0.4, 0.866])
    light = tuple((light / np.linalg.norm(light)).tolist())
    half = np.array(light) + [0.0, 0.0, 1.0]
    half = tuple((half / np.linalg.norm(half)).tolist())
    diffuse = Term("diffuse", 0, light, 0.8, 1)
    specular = Term("specular", 0, half, 0.5, 5)
    return {
        "one-lane": Effects(True, "dots", 0.1, (diffuse,)),
        "two-lanes": Effects(True, "dots", 0.05, (diffuse, specular)),
        "normal-lanes": Effects(True, "normal", 0.1, (diffuse, specular)),
    }[kind]


# one lane alone: the Icarus CLI test in test_simulators.py shades its stream
@pytest.mark.parametrize("kind", ["two-lanes", "normal-lanes"])
def test_pipeline_with_shading_bit_and_cycle_exact(kind, tmp_path):
    """Lanes and intensities both equal the golden model's, pixel for pixel,
    and the shading unit's latency is in the cycle model."""
    cfg = PipelineConfig().replace(effects=_effects(kind), method={"lookahead": 2})
    frame, res = check(cfg, stream(64, 28, False, seed=5, count=2), tmp_path)
    timing = dataclasses.replace(cfg.timing, setup_cycles=setup_latency(cfg, 64, 28),
                                 row_latency=row_latency(cfg, 64, 28))
    assert res.cycles_model == cycle_model(frame, timing).total + cfg.effects.shade_latency


def test_a_reset_mid_stream_leaves_nothing_behind():
    """The data registers have no reset (what reads them waits for a valid
    bit, a count or a busy flag, which do): so a reset in the middle of a
    stream, with triangles in the setup, rows queued and spans running,
    must leave nothing that shows. After it the same stream gives the golden
    model's pixels, each in the cycle the cycle model predicts, counted from
    the reset."""
    from amaranth import Signal
    from amaranth.hdl import ResetInserter
    from amaranth.sim import Simulator
    from arcshade.hdl.pipeline import Pipeline
    from arcshade.hdl.records import pack, unpack
    from arcshade.sim.stimulus import expected_pixels, triangle_records

    # a setup queue of 4: triangles are still waiting to enter when a
    # quarter of the pixels are out (with the default 24 all of them are in)
    cfg = PipelineConfig().replace(timing={"setup_queue": 4})
    scene = stream(64, 28, False, seed=11, count=4)
    sb = cfg.formats.subpixel_bits
    verts = scene.quantised_verts(sb)
    frame = Frame.build(verts, scene.normals, scene.width, scene.height, sb)
    want = expected_pixels(frame, golden(frame, cfg))
    pixel_cycle = pipeline_cycles(frame, cfg).pixel_cycle
    dut = Pipeline(cfg, scene.width, scene.height)
    words = [pack(dut.i.payload.shape(), r) for r in triangle_records(verts, scene.normals, cfg)]
    restart = Signal()
    got, cycles, before = [], [], []

    async def bench(ctx):
        ctx.set(dut.o.ready, 1)
        for phase in ("before", "after"):
            k, c = 0, 0
            # before: stop once a quarter of the pixels are out, mid-stream
            while len(got) < len(want) and (phase == "after" or len(before) < len(want) // 4):
                ctx.set(dut.i.valid, k < len(words))
                if k < len(words):
                    ctx.set(dut.i.payload.as_value(), words[k])
                took = k < len(words) and ctx.get(dut.i.ready)
                if ctx.get(dut.o.valid):
                    (before if phase == "before" else got).append(
                        unpack(dut.o.payload.shape(), ctx.get(dut.o.payload.as_value())))
                    if phase == "after":
                        cycles.append(c)
                await ctx.tick()
                k, c = k + took, c + 1
                assert c < 4 * pixel_cycle[-1] + 500, "the pipeline stopped"
            if phase == "before":
                assert k < len(words)  # triangles still to come: the reset is mid-stream
                ctx.set(dut.i.valid, 0)
                ctx.set(restart, 1)
                await ctx.tick()
                ctx.set(restart, 0)

    sim = Simulator(ResetInserter(restart)(dut))
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    sim.run()
    rows = np.array([[o["tri"], o["x"], o["y"], *o["lanes"]] for o in got], dtype=np.int64)
    assert compare(want, rows)["count"] == 0
    np.testing.assert_array_equal(cycles, pixel_cycle)
