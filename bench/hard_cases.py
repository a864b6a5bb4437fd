"""Each hard case against the derived error bound, and the two recurrence
forms over long spans (``docs/hard-cases.md``, ``docs/error-bound.md``).

    python bench/hard_cases.py [--out docs/img]

Prints, per hard case and configuration, the worst measured total and
quantisation error and their bounds; writes ``error_bound_forms.png``: the
measured quantisation error of the ``direct`` and ``difference`` forms
against span length, beside the bound.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from arcshade.model.budget import error_budget
from arcshade.model.config import PipelineConfig
from arcshade.model.error_bound import error_bound, span_sweep
from arcshade.model.geometry import Frame
from arcshade.model.golden import golden
from arcshade.model.hard_cases import catalogue, catalogue_scene

CONFIGS = {
    "default": PipelineConfig(),
    "per-scanline corrected": PipelineConfig().replace(
        method={"mode": "per-scanline", "setup": "corrected"}),
    "wide (18 bit, p = 4)": PipelineConfig().replace(
        formats={"normal_frac": 18, "guard_bits": 10, "coef_bits": 24,
                 "rounding": "convergent"}, method={"lookahead": 4}),
}


def table() -> None:
    cases = catalogue(4096, long_spans=True)
    scene = catalogue_scene(4096, 64, cases=cases)
    for name, cfg in CONFIGS.items():
        sb = cfg.formats.subpixel_bits
        frame = Frame.build(scene.quantised_verts(sb), scene.normals, 4096, 64, sb)
        gold = golden(frame, cfg)
        budget = error_budget(frame, cfg, gold)
        bound = error_bound(frame, cfg)
        tri = frame.raster.tri[gold.interp.row]
        worst = {}
        for k in ("total", "quantisation"):
            w = np.zeros(frame.triangles)
            np.maximum.at(w, tri, budget.errors[k])
            worst[k] = w
        pixels = np.bincount(tri, minlength=frame.triangles)
        print(f"\n{name}: saturated outputs {gold.saturated}")
        print("| case | pixels | longest span | total deg | bound | quantisation deg | bound |")
        print("|---|---|---|---|---|---|---|")
        for i, h in enumerate(cases):
            print(f"| {h.name} | {pixels[i]} | {bound.longest_span[i]:.0f} | "
                  f"{worst['total'][i]:.5f} | {bound.total_deg[i]:.4f} | "
                  f"{worst['quantisation'][i]:.5f} | {bound.quantisation_deg[i]:.4f} |")


def forms(out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lengths = np.unique(np.geomspace(4, 4000, 15).astype(int))
    res = {f: span_sweep(PipelineConfig().replace(method={"form": f}), lengths, 20.0)
           for f in ("difference", "direct")}
    print("\n| span | difference deg | direct deg | bound deg |")
    print("|---|---|---|---|")
    for i, m in enumerate(lengths):
        print(f"| {m} | {res['difference']['measured_deg'][i]:.5f} | "
              f"{res['direct']['measured_deg'][i]:.5f} | {res['difference']['bound_deg'][i]:.4f} |")
    fig, ax = plt.subplots(figsize=(6.4, 4.2), dpi=100)
    ax.loglog(lengths, res["difference"]["bound_deg"], "k-", label="derived bound")
    ax.loglog(lengths, res["difference"]["measured_deg"], "o-", label="difference form")
    ax.loglog(lengths, res["direct"]["measured_deg"], "s-", label="direct form")
    ax.set_xlabel("span length (pixels)")
    ax.set_ylabel("quantisation error (deg)")
    ax.set_title("one span, end normals 20 deg apart, default words")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / "error_bound_forms.png")
    print(f"wrote {out / 'error_bound_forms.png'}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("docs/img"))
    args = ap.parse_args()
    table()
    forms(args.out)


if __name__ == "__main__":
    main()
