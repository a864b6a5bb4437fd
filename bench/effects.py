"""What simulating only a scene's effects saves: each example scene with the
effects it calls for and with ``--effects all``, in the golden model and in
the Verilator harness, with yosys's word-level cell count of each design.

    python bench/effects.py [--scenes sphere,vase,...] [--skip verilator,cells]

Prints, per scene and for both effect sets: lanes, units, cycles, golden-model
time (best of five), Verilator time (the harness's own run, build excluded),
yosys word-level cells and multipliers of the whole pipeline and of the span
and shading units alone (the units the effects change); then each figure's
ratio all / scene, measured in this run. ``--json FILE`` also writes the
table there.
Builds (Verilog, Verilator, yosys) are cached; the first run of a
configuration pays for them (a few minutes each).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
from arcshade.model.config import PipelineConfig
from arcshade.model.cycles import pipeline_cycles
from arcshade.model.geometry import Frame
from arcshade.model.golden import golden
from arcshade.model.scene_file import load_scene, screen_triangles
from arcshade.model.subdivide import subdivide
from arcshade.sim.run import effects_for

SCENES = Path(__file__).resolve().parents[1] / "scenes"


def prepared(name: str):
    sc = load_scene(SCENES / f"{name}.toml")
    scene, _ = screen_triangles(sc)
    cfg = sc.config or PipelineConfig()
    scene, _ = subdivide(scene, cfg.method.subdivide_below, cfg.method.subdivide_depth,
                         cfg.formats.subpixel_bits)
    sb = cfg.formats.subpixel_bits
    verts = scene.quantised_verts(sb)
    frame = Frame.build(verts, scene.normals, scene.width, scene.height, sb)
    return scene, cfg, verts, frame


def measure(scene, cfg, verts, frame, skip, say) -> dict:
    best = np.inf
    for _ in range(5):
        t = time.perf_counter()
        gold = golden(frame, cfg)
        best = min(best, time.perf_counter() - t)
    cyc = pipeline_cycles(frame, cfg)
    row = {"lanes": cfg.effects.lane_count, "lane_names": cfg.effects.lane_names,
           "units": cfg.effects.units, "cycles": cyc.total, "golden_s": best}
    if "verilator" not in skip:
        from arcshade.sim.cosim import run_rtl

        res = run_rtl("verilator", frame, verts, scene.normals, cfg, gold, cyc, progress=say)
        if not (res.bit_exact and res.cycle_exact):
            raise SystemExit(f"verilator disagrees with the golden model: {res.mismatches}")
        row["verilator_s"] = res.sim_seconds
    if "cells" not in skip:
        from arcshade.sim.synth import word_cells

        cells = word_cells(cfg, scene.width, scene.height, say=say)
        row["cells"], row["mul"] = cells["cells"], cells["mul"]
        # the units the effects change: span unit and shading unit alone
        local = [word_cells(cfg, scene.width, scene.height, b, say=say)
                 for b in ("spans", "shading") if b == "spans" or cfg.effects.shade]
        row["span_shade_cells"] = sum(c["cells"] for c in local)
        row["span_shade_mul"] = sum(c["mul"] for c in local)
    return row


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", default="sphere,icosahedron,vase,normals,two-lights")
    ap.add_argument("--skip", default="", help="comma-separated: verilator, cells")
    ap.add_argument("--json", type=Path, help="also write the table here")
    args = ap.parse_args()
    skip = set(filter(None, args.skip.split(",")))

    def say(text):
        print(f"    {text}", file=sys.stderr, flush=True)

    table = {}
    for name in args.scenes.split(","):
        scene, cfg, verts, frame = prepared(name)
        rows = {}
        for which in ("scene", "all"):
            fx = effects_for(scene, cfg, which)
            if which == "all" and fx == rows["scene"]["effects"]:
                rows["all"] = rows["scene"]  # the scene calls for everything already
                continue
            say(f"{name}, effects {which}: {fx.lane_count} lanes, units {fx.units}")
            rows[which] = {"effects": fx, **measure(scene, cfg.replace(effects=fx), verts,
                                                    frame, skip, say)}
        table[name] = {k: {c: v for c, v in r.items() if c != "effects"}
                       for k, r in rows.items()}
        table[name]["pixels"] = int(frame.steps.sum())

    cols = [("lanes", "{:d}"), ("cycles", "{:d}"), ("golden_s", "{:.4f}"),
            ("verilator_s", "{:.3f}"), ("cells", "{:d}"), ("mul", "{:d}"),
            ("span_shade_cells", "{:d}"), ("span_shade_mul", "{:d}")]
    cols = [(c, f) for c, f in cols if any(c in t["scene"] for t in table.values())]
    print("| scene | effects | units | " + " | ".join(c for c, _ in cols) + " |")
    print("|---|---|---|" + "---|" * len(cols))
    for name, t in table.items():
        for which in ("scene", "all"):
            r = t[which]
            print(f"| {name} | {which} | {', '.join(r['units']) or 'none'} | "
                  + " | ".join(f.format(r[c]) for c, f in cols) + " |")
    print()
    print("ratios all / scene:")
    print("| scene | " + " | ".join(c for c, _ in cols) + " |")
    print("|---|" + "---|" * len(cols))
    for name, t in table.items():
        print(f"| {name} | " + " | ".join(
            f"{t['all'][c] / t['scene'][c]:.2f}" for c, _ in cols) + " |")
    if args.json:
        args.json.write_text(json.dumps(table, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
