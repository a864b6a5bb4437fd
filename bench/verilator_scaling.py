"""What bounds the Verilator harness's rate: cycles/s against the size of
the design, over pipelines of different sizes, on the same frame.

    python bench/verilator_scaling.py [--size 1024]

For each configuration: yosys's word-level cell count of the whole pipeline
(``arcshade.sim.synth.word_cells``), then a ``size`` x ``size`` frame of the
default scene through the Verilator harness, checked pixel for pixel. Prints
cells, cycles/s of the harness, and their product: cell evaluations per
second. Verilator evaluates every cell of the design in every clock cycle
(the stage registers have no enable, so every cycle's inputs are new), so
where the product stays about the same across designs, the design's size
sets the rate, and ``product / 5e6`` is the most cells a design simulated
at 5e6 cycles/s may have. Builds are cached and timed apart from the runs.
"""

from __future__ import annotations

import argparse
import sys
import time

from arcshade.model.config import PipelineConfig
from arcshade.model.cycles import pipeline_cycles
from arcshade.model.geometry import Frame
from arcshade.model.golden import golden
from arcshade.model.scene_file import default_scene
from arcshade.sim import verilator
from arcshade.sim.cosim import run_rtl
from arcshade.sim.synth import word_cells

#: the pipelines: the two baselines, and the method's narrow,
#: per-scanline, default and wide configurations (the narrow and wide ones as the
#: test suite's co-simulations run them)
DESIGNS = {
    "gouraud": {"method": {"mode": "per-scanline", "interpolation": "gouraud"}},
    "phong": {"method": {"mode": "per-scanline", "interpolation": "phong"}},
    "arc, narrow": {
        "formats": {"normal_frac": 9, "guard_bits": 3, "diff_guard_bits": 2, "coef_bits": 12,
                    "offset_frac": 6, "rounding": "truncate"},
        "method": {"lookahead": 1}, "timing": {"row_interval": 1, "setup_interval": 3}},
    "arc, per-scanline": {"method": {"mode": "per-scanline"}},
    "arc, default": {},
    "arc, wide": {
        "formats": {"normal_frac": 18, "guard_bits": 10, "coef_bits": 24,
                    "rounding": "convergent"},
        "method": {"lookahead": 4}, "timing": {"row_fifo": 24, "setup_queue": 3}},
}

#: the harness rate the simulator benchmark aims at
TARGET = 5e6


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=1024, help="the frame (default 1024)")
    ap.add_argument("--only", default="", help="comma-separated designs to run (default all)")
    args = ap.parse_args()
    n = args.size
    only = set(filter(None, args.only.split(",")))

    def say(text):
        print(f"    {text}", file=sys.stderr, flush=True)

    scene = default_scene(n)
    rows = []
    for name, changes in DESIGNS.items():
        if only and name not in only:
            continue
        cfg = PipelineConfig().replace(**changes)
        say(f"{name}: word-level cells")
        cells = word_cells(cfg, n, n, say=say)["cells"]
        t = time.perf_counter()
        verilator.build(cfg, n, n, progress=say)
        build = time.perf_counter() - t
        sb = cfg.formats.subpixel_bits
        verts = scene.quantised_verts(sb)
        frame = Frame.build(verts, scene.normals, n, n, sb)
        gold = golden(frame, cfg)
        cyc = pipeline_cycles(frame, cfg)
        say(f"{name}: running {cyc.total} cycles")
        res = run_rtl("verilator", frame, verts, scene.normals, cfg, gold, cyc)
        rate = res.cycles_rtl / res.sim_seconds
        exact = res.bit_exact and res.cycle_exact
        rows.append((name, cells, res.cycles_rtl, res.sim_seconds, rate, exact, build))

    print(f"{n} x {n} default scene through the Verilator harness, one run\n")
    print(f"{'design':<20}{'cells':>8}{'cycles':>10}{'harness s':>11}{'cycles/s':>11}"
          f"{'cells x cycles/s':>18}{'exact':>7}{'build s':>9}")
    for name, cells, cycles, secs, rate, exact, build in rows:
        print(f"{name:<20}{cells:8d}{cycles:10d}{secs:11.2f}{rate:11.4g}{cells * rate:18.4g}"
              f"{str(exact):>7}{build:9.1f}")
    if rows:
        products = sorted(cells * rate for _, cells, _, _, rate, _, _ in rows)
        mid = products[len(products) // 2]
        print(f"\ncell evaluations/s: {products[0]:.3g} to {products[-1]:.3g} "
              f"(median {mid:.3g}); at {TARGET:.0e} cycles/s that median allows "
              f"{mid / TARGET:.0f} word-level cells")
    return 0


if __name__ == "__main__":
    sys.exit(main())
