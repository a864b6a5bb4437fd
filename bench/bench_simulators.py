"""Simulator benchmark: one workload through the golden model, the Amaranth
simulator, cocotb + Icarus Verilog and the Verilator harness; then a whole
1024 x 1024 frame of the default scene through Verilator, checked pixel for
pixel.

    python bench/bench_simulators.py [--triangles N] [--frame-size 1024]

Prints cycles/s and pixels/s of each simulator as ratios to the Amaranth
simulator, measured in this run. Builds (Verilog generation, Verilator and
Icarus compiles) are cached and timed apart from the runs; the first run of a
configuration pays for them.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
from arcshade.model.config import PipelineConfig
from arcshade.model.cycles import pipeline_cycles
from arcshade.model.geometry import Frame
from arcshade.model.golden import golden
from arcshade.model.scene_file import default_scene
from arcshade.model.scenes import ScreenTriangles
from arcshade.sim.cosim import run_rtl


def prepare(scene: ScreenTriangles, cfg: PipelineConfig):
    sb = cfg.formats.subpixel_bits
    verts = scene.quantised_verts(sb)
    frame = Frame.build(verts, scene.normals, scene.width, scene.height, sb)
    return verts, frame


def time_golden(scene, cfg, repeat=5):
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        verts, frame = prepare(scene, cfg)
        gold = golden(frame, cfg)
        cyc = pipeline_cycles(frame, cfg)
        best = min(best, time.perf_counter() - t)
    return best, verts, frame, gold, cyc


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--triangles", type=int, default=2,
                    help="the common workload: this many of the default scene's largest "
                    "triangles (default 2: 240 pixels, 300 cycles)")
    ap.add_argument("--frame-size", type=int, default=1024,
                    help="the full-frame Verilator check (default 1024; 0 to skip)")
    ap.add_argument("--skip", default="", help="comma-separated simulators to leave out")
    args = ap.parse_args()
    cfg = PipelineConfig()
    skip = set(filter(None, args.skip.split(",")))

    def say(text):
        print(f"    {text}", file=sys.stderr, flush=True)

    full = default_scene(256)
    # the workload: the largest triangles (long spans, as in a real frame),
    # few enough for the event-driven simulators
    v = full.verts
    area = np.abs((v[:, 1, 0] - v[:, 0, 0]) * (v[:, 2, 1] - v[:, 0, 1])
                  - (v[:, 1, 1] - v[:, 0, 1]) * (v[:, 2, 0] - v[:, 0, 0]))
    pick = np.sort(np.argsort(-area, kind="stable")[:args.triangles])
    scene = ScreenTriangles(full.width, full.height, v[pick], full.normals[pick],
                            name=f"{full.name}, {args.triangles} largest triangles")
    g_time, verts, frame, gold, cyc = time_golden(scene, cfg)
    pixels = gold.raw.shape[0]
    print(f"workload: {scene.name}, {len(scene.verts)} triangles, {pixels} pixels, "
          f"{cyc.total} cycles (default configuration)")
    rows = [("golden model", g_time, cyc.total, pixels, True, None)]
    for sim in ("pysim", "icarus", "verilator"):
        if sim in skip:
            continue
        build = None
        if sim in ("icarus", "verilator"):
            t = time.perf_counter()
            mod = __import__(f"arcshade.sim.{sim}", fromlist=["build"])
            mod.build(cfg, scene.width, scene.height, progress=say)
            build = time.perf_counter() - t
        say(f"running {sim}")
        t = time.perf_counter()
        res = run_rtl(sim, frame, verts, scene.normals, cfg, gold, cyc)
        wall = time.perf_counter() - t
        rows.append((sim, wall, res.cycles_rtl, pixels, res.bit_exact and res.cycle_exact,
                     build))
    ref = next((r for r in rows if r[0] == "pysim"), rows[-1])
    ref_rate = ref[2] / ref[1]
    print(f"\n{'simulator':<14}{'wall s':>9}{'cycles/s':>13}{'pixels/s':>13}"
          f"{'x pysim':>10}{'exact':>7}{'build s':>9}")
    for name, wall, cycles, px, exact, build in rows:
        rate = cycles / wall
        b = f"{build:9.1f}" if build is not None else f"{'-':>9}"
        print(f"{name:<14}{wall:9.3f}{rate:13.4g}{px / wall:13.4g}{rate / ref_rate:10.4g}"
              f"{str(exact):>7}{b}")
    print("(golden model: frame setup, model and cycle model; RTL rows: stimulus, simulation, "
          "read-back and comparison; pysim includes its elaboration, icarus its cocotb "
          "start-up; verilator on 300 cycles is mostly process start-up: see the full frame "
          "below)")

    if args.frame_size and "verilator" not in skip:
        n = args.frame_size
        from arcshade.sim import verilator

        t = time.perf_counter()
        verilator.build(cfg, n, n, progress=say)
        build = time.perf_counter() - t
        big = default_scene(n)
        t = time.perf_counter()
        verts, frame = prepare(big, cfg)
        gold = golden(frame, cfg)
        cyc = pipeline_cycles(frame, cfg)
        t_model = time.perf_counter() - t
        res = run_rtl("verilator", frame, verts, big.normals, cfg, gold, cyc)
        wall = time.perf_counter() - t
        print(f"\n{n} x {n} default scene in Verilator: {gold.raw.shape[0]} pixels, "
              f"{res.cycles_rtl} cycles, bit exact {res.bit_exact}, cycle exact "
              f"{res.cycle_exact}, mismatches {res.mismatches['count']}")
        print(f"  wall {wall:.1f} s: model {t_model:.1f} s, RTL run and check "
              f"{wall - t_model:.1f} s ({res.cycles_rtl / (wall - t_model):.4g} cycles/s), of "
              f"which the harness {res.sim_seconds:.1f} s "
              f"({res.cycles_rtl / res.sim_seconds:.4g} cycles/s, "
              f"{gold.raw.shape[0] / res.sim_seconds:.4g} pixels/s, "
              f"{res.cycles_rtl / res.sim_seconds / ref_rate:.4g} x pysim)")
        print(f"  build {build:.1f} s (cached after the first run)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
