"""The method against the baselines: errors, cycles and (with --synth) area
and fmax of the blocks the baselines change.

    python bench/baselines.py [--synth] [--scenes sphere,vase,icosahedron]

Per scene and variant (the method per triangle and per scanline, classic
Phong, Gouraud), from the golden model: the normal error (degrees; Gouraud
has none), the shaded image's error against float64 shading of the ideal
normals (8-bit LSBs) and cycles per frame. With ``--synth``, for the first
scene: the ECP5 flow on the span unit with the units after it (``--block
pixels``), and yosys's word-level cell count of every block and the whole
pipeline (not placed and routed: docs/synthesis.md#what-fits); cached, so a
second run prints at once. Ratios are to the method per triangle, from this
one run.
"""

from __future__ import annotations

import argparse
import sys

from arcshade.model.config import PipelineConfig
from arcshade.model.scene_file import load_scene, screen_triangles
from arcshade.sim.examples import scene_path
from arcshade.sim.run import Progress, images, intensity_error, simulate

VARIANTS = {
    "arc, per-triangle": {},
    "arc, per-scanline": {"mode": "per-scanline"},
    "phong": {"mode": "per-scanline", "interpolation": "phong"},
    "gouraud": {"mode": "per-scanline", "interpolation": "gouraud"},
}


def measure(scene_name: str, changes: dict) -> tuple[dict, object]:
    sc = load_scene(scene_path(scene_name))
    scene, _ = screen_triangles(sc)
    cfg = PipelineConfig().replace(method=changes)
    res = simulate(scene, cfg, Progress(quiet=True))
    lsb = intensity_error(*images(res))
    deg = res.budget.summary["total"]["max_deg"] if res.budget is not None else None
    return {"deg": deg, "lsb_max": lsb["max"], "lsb_mean": lsb["mean"],
            "cycles": res.cycles.total}, (res.cfg, scene)


def _dividers(cells: dict) -> int:
    t = cells["by_type"]
    return sum(t.get(k, 0) for k in ("$div", "$divfloor", "$mod", "$modfloor"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", default="sphere,vase,icosahedron")
    ap.add_argument("--synth", action="store_true")
    args = ap.parse_args(argv)
    scenes = [s for s in args.scenes.split(",") if s]

    print("| scene | variant | normal error max (deg) | image error max / mean (LSB) "
          "| cycles | cycles / arc |")
    print("|---|---|---|---|---|---|")
    designs = {}
    for name in scenes:
        base = None
        for variant, changes in VARIANTS.items():
            row, design = measure(name, changes)
            if name == scenes[0]:
                designs[variant] = design
            base = base or row
            deg = "none" if row["deg"] is None else f"{row['deg']:.4f}"
            print(f"| {name} | {variant} | {deg} | {row['lsb_max']:.0f} / "
                  f"{row['lsb_mean']:.3f} | {row['cycles']} | "
                  f"{row['cycles'] / base['cycles']:.4f} |", flush=True)
    if not args.synth:
        return 0

    from arcshade.sim.synth import synthesise, word_cells

    def say(text):
        print(f"  {text}", file=sys.stderr, flush=True)

    print()
    print(f"ECP5 flow, the span unit and the units after it (--block pixels), {scenes[0]}'s "
          "own effects (LFE5U-85F, speed grade 6):")
    print()
    print("| variant | LUT4 | FF | MULT18X18D | DP16KD | fmax (MHz) | LUT4 / arc | MULT / arc |")
    print("|---|---|---|---|---|---|---|---|")
    ref = None
    for variant, (cfg, scene) in designs.items():
        if variant == "arc, per-scanline":
            continue  # the mode changes the row unit only
        rec = synthesise(cfg, scene.width, scene.height, block="pixels", progress=say)
        ref = ref or rec
        print(f"| {variant} | {rec['lut4']} | {rec['ff']} | {rec['mult18x18d']} | {rec['bram']} "
              f"| {rec['fmax_mhz']:.1f} | {rec['lut4'] / ref['lut4']:.2f} "
              f"| {rec['mult18x18d'] / ref['mult18x18d']:.2f} |", flush=True)

    blocks = ("setup", "rows", "pixels", "pipeline")
    print()
    print("yosys word-level cells (`proc; flatten; opt -fast; wreduce; stat`), each block, "
          "cells (of them multipliers, dividers):")
    print()
    print("| variant | " + " | ".join(blocks) + " | pipeline / arc |")
    print("|---|" + "---|" * (len(blocks) + 1))
    ref = None
    for variant, (cfg, scene) in designs.items():
        cells = {b: word_cells(cfg, scene.width, scene.height, b, say=say) for b in blocks}
        ref = ref or cells
        text = " | ".join(
            f"{c['cells']} ({c['mul']}, {_dividers(c)})" for c in cells.values())
        print(f"| {variant} | {text} | "
              f"{cells['pipeline']['cells'] / ref['pipeline']['cells']:.2f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
