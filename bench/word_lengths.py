"""Quantisation error against each word length: the measurements behind the
default configuration (docs/word-lengths.md).

For two scenes -- the default sphere (short spans) and a long-span stress
frame (two triangles across a 1024-pixel screen, 30 degrees between vertex
normals) -- each word length is swept with the others at their defaults, and
the quantisation error (fixed point vs the float64 algorithm) is recorded.

    python bench/word_lengths.py [--out docs/img]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from arcshade.model.algorithm import float_method  # noqa: E402
from arcshade.model.config import ConfigError, PipelineConfig  # noqa: E402
from arcshade.model.geometry import Frame  # noqa: E402
from arcshade.model.golden import golden  # noqa: E402
from arcshade.model.reference import angle_deg  # noqa: E402
from arcshade.model.scene_file import default_scene  # noqa: E402
from arcshade.model.scenes import ScreenTriangles  # noqa: E402

SWEEPS = {
    "normal_frac": range(8, 21),
    "guard_bits": range(0, 13),
    "diff_guard_bits": range(0, 17, 2),
    "offset_frac": range(4, 17),
    "coef_bits": range(12, 31, 2),
}


def long_spans() -> ScreenTriangles:
    """Two triangles across 1024 x 256 pixels, vertex normals 30 deg apart."""
    def n(az, el):
        a, e = np.radians(az), np.radians(el)
        return [np.sin(a) * np.cos(e), np.sin(e), np.cos(a) * np.cos(e)]

    verts = np.array([[[2.3, 3.1], [1021.7, 10.4], [8.2, 250.6]],
                      [[1021.7, 10.4], [1015.9, 252.2], [8.2, 250.6]]])
    normals = np.array([[n(-15, 5), n(15, 5), n(-15, -5)], [n(15, 5), n(15, -5), n(-15, -5)]])
    return ScreenTriangles(1024, 256, verts, normals, "long-spans")


def measure(frame, cfg):
    err = angle_deg(golden(frame, cfg).normals(cfg), float_method(frame, cfg.method).values)
    return float(err.max()), float(err.mean()), float(np.percentile(err, 99))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("docs/img"))
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    base = PipelineConfig()
    scenes = {}
    for sc in (default_scene(), long_spans()):
        sb = base.formats.subpixel_bits
        scenes[sc.name] = Frame.build(sc.quantised_verts(sb), sc.normals, sc.width, sc.height, sb)
    results = {}
    for name, frame in scenes.items():
        results[name] = {"default": measure(frame, base)}
        for key, values in SWEEPS.items():
            rows = []
            for v in values:
                try:
                    cfg = base.replace(formats={key: v})
                except ConfigError:
                    continue
                rows.append((v, *measure(frame, cfg)))
            results[name][key] = rows
            print(name, key, " ".join(f"{v}:{mx:.2e}/{mn:.2e}" for v, mx, mn, _ in rows))
    (args.out / "word_lengths.json").write_text(json.dumps(results, indent=1))

    fig, axes = plt.subplots(2, len(SWEEPS), figsize=(4 * len(SWEEPS), 7.5), sharey="row")
    for r, (name, res) in enumerate(results.items()):
        for c, key in enumerate(SWEEPS):
            ax = axes[r, c]
            rows = np.array(res[key])
            ax.semilogy(rows[:, 0], rows[:, 1], "o-", label="max")
            ax.semilogy(rows[:, 0], rows[:, 3], "s--", label="p99")
            ax.semilogy(rows[:, 0], rows[:, 2], "^:", label="mean")
            ax.axvline(getattr(base.formats, key), color="grey", lw=1)
            ax.set_title(f"{name}: {key}", fontsize=10)
            ax.set_xlabel(f"formats.{key}")
            ax.grid(True, which="both", alpha=0.3)
            if c == 0:
                ax.set_ylabel("quantisation error (deg)")
            if r == 0 and c == 0:
                ax.legend()
    fig.suptitle("Quantisation error (fixed point vs float64 algorithm) against each word "
                 "length, the others at their defaults (grey line: the default)")
    fig.tight_layout()
    fig.savefig(args.out / "word_lengths.png", dpi=90)
    print(f"wrote {args.out}/word_lengths.png and word_lengths.json")


if __name__ == "__main__":
    main()
