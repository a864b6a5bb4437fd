"""``arcshade sweep``: what each accuracy knob costs, measured point by point.

A sweep varies one knob at a time around a base configuration, on each of a
set of scenes, and measures every point with the same job as ``arcshade
run``: the error budget (degrees of the normal, and 8-bit LSBs of the shaded
image), the exact cycle count and, with ``--synth spans``, area and fmax of
the span unit from the ECP5 flow (the unit that sets the clock; time per
frame is then cycles / fmax). The knobs (:data:`KNOBS`) and their values come
from a named grid (:data:`GRIDS`).

Every point is cached by its configuration, scene and the source, so an
interrupted sweep resumes where it stopped and a repeated one costs nothing.
Points run in ``--jobs N`` processes, or on an existing Dask cluster
(``--dask ADDRESS``); the same function evaluates a point everywhere, so
results and caches are identical.
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from arcshade.model.config import Interpolation, PipelineConfig
from arcshade.model.errors import InputError

__all__ = ["GRIDS", "KNOBS", "Point", "points", "evaluate", "run_sweep", "pareto",
           "write_sweep", "normal_error_lsb", "advise"]

#: knob -> (configuration section, key); ``subdivide_below = "none"`` turns
#: subdivision off (``subdivide_depth = 0``)
KNOBS = {
    "normal_frac": ("formats", "normal_frac"),
    "guard_bits": ("formats", "guard_bits"),
    "coef_bits": ("formats", "coef_bits"),
    "mode": ("method", "mode"),
    "setup": ("method", "setup"),
    "form": ("method", "form"),
    "subdivide_below": ("method", "subdivide_below"),
    # phases of the loop: clock rate against area (and a little error)
    "lookahead": ("method", "lookahead"),
    # the baselines (docs/baselines.md), each stepped per scanline
    "interpolation": ("method", "interpolation"),
    # throughput: what the setup's and the row unit's pace cost on a dense
    # mesh (cycles; with --cells, the multipliers they share or do not)
    "setup_interval": ("timing", "setup_interval"),
    "setup_queue": ("timing", "setup_queue"),
    "row_interval": ("timing", "row_interval"),
}

#: named grids: the values each knob takes, one knob at a time around the base
GRIDS = {
    # a few minutes on two cores: the README's test command runs it
    "reduced": {
        "normal_frac": [10, 12, 15],
        "guard_bits": [2, 8],
        "mode": ["per-triangle", "per-scanline"],
        "form": ["difference", "direct"],
        "interpolation": ["phong", "gouraud"],
    },
    # for --synth spans: the widths that change the span unit (each point is
    # minutes of synthesis, cached)
    "widths": {
        "normal_frac": [10, 12, 18],
        "guard_bits": [2],
        "coef_bits": [14, 24],
        "interpolation": ["phong", "gouraud"],
    },
    # for --synth spans: what a faster clock costs (the loop's phases)
    "clock": {
        "lookahead": [1, 4, 8],
    },
    # for --synth pixels --cells: knobs whose price is partly in the setup and
    # row unit (mode, setup formula, the baselines), beside two widths
    "area": {
        "normal_frac": [10, 12],
        "coef_bits": [14],
        "mode": ["per-scanline"],
        "setup": ["corrected"],
        "interpolation": ["phong", "gouraud"],
    },
    # on a dense mesh (scenes/dense.toml): the setup's interval (which sets
    # its units), the triangles it holds in flight (its latency is about 200
    # cycles) and the row unit's interval, whose price is cycles where the
    # setup bounds the frame; one at a time around the base, so a base of
    # --config sets the others
    "setup": {
        "setup_interval": [2, 4, 8],
        "setup_queue": [16, 48, 96],
        "row_interval": [1],
    },
    "full": {
        "normal_frac": [8, 10, 12, 13, 14, 15, 16, 18, 20],
        "guard_bits": [0, 2, 4, 6, 8, 10, 12],
        "coef_bits": [10, 12, 14, 16, 18, 20, 24],
        "mode": ["per-triangle", "per-scanline"],
        "setup": ["paper", "corrected"],
        "form": ["difference", "direct"],
        "subdivide_below": ["none", 0.9, 0.77, 0.5],
        "interpolation": ["phong", "gouraud"],
    },
}

#: bump when a point's measurement changes, to invalidate cached rows
ROW_VERSION = 7


@dataclass(frozen=True)
class Point:
    """One sweep point: a scene file and the configuration's changes.

    scene : path of the scene file (TOML)
    knob, value : the knob varied and its value (``"base"``, ``None`` for the
        base configuration itself)
    base : the base configuration, as :meth:`PipelineConfig.to_dict`
    synth : ``"spans"`` to synthesise the span unit, ``"pixels"`` the span
        unit and the units after it, or ``None``
    cells : also count the whole pipeline's word-level cells (yosys
        ``stat``: setup and row unit included, which nextpnr takes hours to
        place, where it can place them)
    """

    scene: str
    knob: str
    value: object
    base: dict
    synth: str | None = None
    cells: bool = False

    def config(self) -> PipelineConfig:
        cfg = PipelineConfig.from_dict(self.base)
        if self.knob == "base":
            return cfg
        section, key = KNOBS[self.knob]
        if self.knob == "subdivide_below" and self.value == "none":
            return cfg.replace(method={"subdivide_depth": 0})
        if self.knob == "interpolation" and self.value != "arc":
            return cfg.replace(method={"interpolation": self.value, "mode": "per-scanline"})
        return cfg.replace(**{section: {key: self.value}})

    @property
    def label(self) -> str:
        return "base" if self.knob == "base" else f"{self.knob}={self.value}"


def points(scenes, grid: str, base: PipelineConfig, synth: str | None = None,
           cells: bool = False) -> list[Point]:
    """The base point and one point per knob value, for every scene;
    values equal to the base's are not repeated."""
    if grid not in GRIDS:
        raise InputError(f"--grid: {grid!r} is not one of {', '.join(GRIDS)}")
    _has_normals(base, "sweep")
    out = []
    b = base.to_dict()
    for scene in scenes:
        path = _scene_path(scene)
        lit = _lit(path)
        out.append(Point(str(path), "base", None, b, synth, cells))
        for knob, values in GRIDS[grid].items():
            section, key = KNOBS[knob]
            for v in values:
                if b[section][key] == v or (v == "gouraud" and not lit):
                    continue  # the base itself; Gouraud needs lights to shade the vertices
                p = Point(str(path), knob, v, b, synth, cells)
                try:
                    p.config().validate(f"--grid {grid}: {p.label}")
                except InputError:
                    continue  # impossible widths (a narrow state and wide guards): skipped
                out.append(p)
    return out


def _scene_path(scene: str) -> Path:
    from .examples import scene_path

    return scene_path(scene, "--scenes")


def _has_normals(base: PipelineConfig, command: str) -> None:
    """Sweeps and the advisor measure the normal's error around their base:
    a Gouraud base has none (it is a point of the grids instead)."""
    if base.method.interpolation is Interpolation.GOURAUD:
        raise InputError(f"{command}: the base configuration is the Gouraud baseline, which "
                         "has no normals to measure (it is a point of the grids; use an "
                         "'arc' or 'phong' base)")


def _lit(path: Path) -> bool:
    from arcshade.model.scene_file import load_scene

    return len(load_scene(path).lights) > 0


def _key(point: Point) -> str:
    from .build_cache import config_key

    text = Path(point.scene).read_text(encoding="utf-8")
    cfg = point.config()  # its errors and cycles depend on the front end's splits too
    return config_key(cfg, None, None, run_config=cfg.to_dict(), scene=text, synth=point.synth,
                      kind="sweep", row_version=ROW_VERSION,
                      **({"cells": True} if point.cells else {}))


def evaluate(point: Point) -> dict:
    """Measure one point (cached): its configuration, errors and cycles,
    and with ``synth`` the span unit's area and fmax and the frame time."""
    from .build_cache import cached_dir

    def build(d: Path):
        (d / "point.json").write_text(json.dumps(_measure(point), indent=1) + "\n")

    return json.loads((cached_dir("sweep", _key(point), build) / "point.json").read_text())


def _measure(point: Point) -> dict:
    from arcshade.model.scene_file import load_scene, screen_triangles

    from .run import Progress, images, intensity_error, simulate

    cfg = point.config()
    sc = load_scene(point.scene)
    scene, _ = screen_triangles(sc)
    res = simulate(scene, cfg, Progress(quiet=True))
    # the Gouraud baseline has no normals: its error is the image's alone
    e = res.budget.summary if res.budget is not None else None

    def deg(part, stat):
        return e[part][stat] if e is not None else None

    lsb = intensity_error(*images(res))
    f, m = cfg.formats, cfg.method
    row = {
        "scene": Path(point.scene).stem,
        "point": point.label,
        "knob": point.knob,
        "value": point.value,
        "normal_frac": f.normal_frac, "guard_bits": f.guard_bits, "coef_bits": f.coef_bits,
        "mode": m.mode.value, "setup": m.setup.value, "form": m.form.value,
        "subdivide_below": "none" if m.subdivide_depth == 0 else m.subdivide_below,
        "lookahead": m.lookahead,
        "interpolation": m.interpolation.value,
        "lanes": res.cfg.effects.lane_count,
        "error_max_deg": deg("total", "max_deg"),
        "error_p99_deg": deg("total", "p99_deg"),
        "quantisation_max_deg": deg("quantisation", "max_deg"),
        "approximation_max_deg": deg("approximation", "max_deg"),
        # what the normal's worst error can move a unit-weight diffuse term
        # by, in 8-bit LSBs: |dN.L| <= 2 sin(theta / 2) <= theta
        "error_max_lsb": None if e is None else normal_error_lsb(deg("total", "max_deg")),
        "image_error_max_lsb": lsb["max"],
        "image_error_mean_lsb": lsb["mean"],
        "cycles": res.cycles.total,
        "pixels": res.cycles.pixels,
        "triangles": res.frame.triangles,
        "setup_interval": cfg.timing.setup_interval,
        "setup_queue": cfg.timing.setup_queue,
        "row_interval": cfg.timing.row_interval,
        "cycles_per_pixel": res.cycles.to_dict()["per_pixel"],
        "bound_by": res.cycles.bound_by,
    }
    if point.synth:
        from .synth import synthesise

        rec = synthesise(res.cfg, scene.width, scene.height, block=point.synth)
        row.update({"synth_block": point.synth, "lut4": rec["lut4"], "ff": rec["ff"],
                    "mult18x18d": rec["mult18x18d"], "bram": rec["bram"],
                    "fmax_mhz": rec["fmax_mhz"], "speed_grade": rec["device"]["speed"],
                    "frame_us": res.cycles.total / rec["fmax_mhz"]})
    if point.cells:
        from .synth import multiplier_demand, word_cells

        c = word_cells(res.cfg, scene.width, scene.height, "pipeline")
        row.update({"pipeline_cells": c["cells"], "pipeline_mul": c["mul"],
                    "pipeline_mult18x18d": multiplier_demand(res.cfg, scene.width,
                                                             scene.height, "pipeline")})
    return row


def normal_error_lsb(deg: float) -> float:
    """A normal error of ``deg`` degrees in 8-bit LSBs of a unit-weight
    diffuse term: ``255 * 2 sin(theta / 2)``, the most it moves ``N.L``."""
    return float(255.0 * 2.0 * np.sin(np.radians(deg) / 2.0))


def _evaluate_indexed(item: tuple[int, Point]) -> tuple[int, dict]:
    i, point = item
    return i, evaluate(point)


def run_sweep(pts: list[Point], jobs: int = 1, dask: str | None = None,
              progress=None) -> list[dict]:
    """Evaluate every point, in ``jobs`` processes or on the Dask cluster at
    ``dask``; rows in the order of ``pts``. ``progress(done, total, row)``
    is called as points finish."""
    total = len(pts)
    rows: list = [None] * total

    def done(i, row):
        rows[i] = row
        if progress is not None:
            progress(sum(r is not None for r in rows), total, row)

    if dask:
        from distributed import Client, as_completed

        with Client(dask) as client:
            futures = {client.submit(evaluate, p, pure=False): i for i, p in enumerate(pts)}
            for fut in as_completed(futures):
                done(futures[fut], fut.result())
    elif jobs > 1:
        import multiprocessing

        # a Pool, not a ProcessPoolExecutor: leaving it terminates its workers,
        # so an interrupted sweep stops at once instead of finishing its points
        with multiprocessing.Pool(jobs) as pool:
            for i, row in pool.imap_unordered(_evaluate_indexed, enumerate(pts)):
                done(i, row)
    else:
        for i, p in enumerate(pts):
            done(i, evaluate(p))
    return rows


def pareto(*objectives) -> np.ndarray:
    """``(K,)`` bool: the points no other point beats, every objective
    ``(K,)`` lower-better (at least as good in all, better in one)."""
    v = np.stack([np.asarray(o, float) for o in objectives], axis=-1)  # (K, M)
    no_worse = (v[None, :, :] <= v[:, None, :]).all(axis=-1)  # [i, j]: j no worse than i
    better = (v[None, :, :] < v[:, None, :]).any(axis=-1)
    return ~(no_worse & better).any(axis=1)


def write_sweep(rows: list[dict], out: Path) -> list[str]:
    """``sweep.csv``, ``sweep.json`` and one Pareto plot per scene into
    ``out`` (written at once); returns the file names."""
    from .outputs import staged_output, write_json

    names = ["sweep.csv", "sweep.json", "report.md"]
    with staged_output(out) as stage:
        (stage / "report.md").write_text(report_markdown(rows), encoding="utf-8")
        keys = list(dict.fromkeys(k for r in rows for k in r))
        with open(stage / "sweep.csv", "w", newline="", encoding="utf-8") as f:
            w = csv.DictWriter(f, fieldnames=keys + ["pareto"])
            w.writeheader()
            for r, p in zip(rows, _pareto_flags(rows), strict=True):
                w.writerow({**r, "pareto": int(p)})
        write_json(stage / "sweep.json", {"rows": rows})
        for scene in dict.fromkeys(r["scene"] for r in rows):
            name = f"pareto_{scene}.png"
            _plot(stage / name, [r for r in rows if r["scene"] == scene], scene)
            names.append(name)
    return names


def _bits(r) -> int:
    return int(r["normal_frac"]) + int(r["guard_bits"]) + int(r["coef_bits"])


def report_markdown(rows: list[dict], max_lsb: float = 0.5) -> str:
    """The sweep's findings, each from a row of its table: per scene the
    points, what each knob buys and costs, the cheapest point within
    ``max_lsb`` and per-triangle against per-scanline."""
    timed = all("frame_us" in r for r in rows)
    cost_name = f"{_block_name(rows)} LUT4" if timed else "word bits (normal + guard + coef)"
    cost = _area

    cols = ["point", "error_max_deg", "error_p99_deg", "quantisation_max_deg", "error_max_lsb",
            "image_error_max_lsb", "cycles"] + (
        ["lut4", "ff", "mult18x18d", "bram", "fmax_mhz", "frame_us"] if timed else []) + (
        ["pipeline_cells", "pipeline_mul", "pipeline_mult18x18d"]
        if all("pipeline_cells" in r for r in rows) else [])
    lines = ["# Sweep report", "",
             f"{len(rows)} points. Error: the total normal error (fixed point against the "
             "ideal equal-angle reference), its maximum over the frame, also in 8-bit LSBs of "
             "a unit-weight diffuse term. Cost: " + cost_name + "." + (
                 "" if timed else " Without synthesis every point takes the same cycles per "
                 "frame (the pipeline steps one pixel per clock whatever the widths), so the "
                 "widths' price is area and clock rate: run with --synth spans. The "
                 "baselines' extra units (Phong's normalisation) are not word bits, so "
                 "without synthesis of the pixel units their points are shown but not "
                 "ranked."), ""]
    flags = _pareto_flags(rows)
    for scene in dict.fromkeys(r["scene"] for r in rows):
        sel = [(r, f) for r, f in zip(rows, flags, strict=True) if r["scene"] == scene]
        lines += [f"## {scene}", "", "| " + " | ".join(cols) + " | Pareto |",
                  "|" + "---|" * (len(cols) + 1)]
        for r, f in sel:
            lines.append("| " + " | ".join(_cell(r.get(c)) for c in cols)
                         + f" | {'yes' if f else ''} |")
        base = next((r for r, _ in sel if r["point"] == "base"), None)
        lines.append("")
        if base is not None:
            for knob in dict.fromkeys(r["knob"] for r, _ in sel
                                      if r["knob"] not in ("base", "interpolation")):
                pts = [base] + [r for r, _ in sel if r["knob"] == knob]
                pts.sort(key=lambda r, k=knob: (isinstance(r[k], str), r[k]))
                text = "; ".join(f"{r['point']}: {r['error_max_deg']:.4g} deg"
                                 + (f", {r['frame_us']:.1f} us" if timed else "")
                                 for r in pts)
                lines.append(f"- **{knob}**: {text}.")
        baselines = [r for r, _ in sel if r["knob"] == "interpolation"]
        if base is not None and baselines:
            text = "; ".join(
                f"{r['interpolation']}: {r['image_error_max_lsb']:.0f} LSB max, "
                f"{r['image_error_mean_lsb']:.3f} mean"
                + (f", {r['error_max_deg']:.4g} deg" if r["error_max_deg"] is not None else "")
                + f", {r['cycles']} cycles"
                + (f", {r['lut4']} LUT4, {r['mult18x18d']} MULT18X18D, "
                   f"{r['fmax_mhz']:.1f} MHz, {r['frame_us']:.1f} us" if timed else "")
                for r in [base] + baselines)
            lines.append(f"- **baselines** (the shaded image against float64 shading of the "
                         f"ideal normals): {text}.")
        # only points whose whole price was measured (see _error)
        ok = [r for r, _ in sel if np.isfinite(_error(r)) and r["error_max_lsb"] <= max_lsb]
        if ok:
            best = min(ok, key=cost)
            lines.append(f"- **Cheapest within {max_lsb} LSB**: {best['point']} "
                         f"({cost_name} {cost(best):.4g}; {best['error_max_deg']:.4g} deg, "
                         f"{best['error_max_lsb']:.3f} LSB).")
        else:
            lines.append(f"- No point keeps the error within {max_lsb} LSB.")
        pt = [r for r, _ in sel if r["mode"] == "per-triangle" and r["knob"] in ("base",)]
        ps = [r for r, _ in sel if r["point"] == "mode=per-scanline"]
        if pt and ps:
            a, b = pt[0], ps[0]
            verdict = "beats" if a["error_max_deg"] < b["error_max_deg"] else "does not beat"
            lines.append(f"- **per-triangle {verdict} per-scanline** here: "
                         f"{a['error_max_deg']:.4g} against {b['error_max_deg']:.4g} deg, "
                         f"{a['cycles']} against {b['cycles']} cycles"
                         + (f", {a['frame_us']:.1f} against {b['frame_us']:.1f} us"
                            if timed else "") + ".")
        lines.append("")
    return "\n".join(lines)


def _block_name(rows) -> str:
    block = rows[0].get("synth_block") if rows else None
    return "span unit" if block == "spans" else "span unit and the units after it"


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _time(r) -> float:
    """Time per frame when synthesised, else cycles per frame."""
    return r["frame_us"] if "frame_us" in r else float(r["cycles"])


def _area(r) -> float:
    """The span unit's LUT4 when synthesised, else the word bits."""
    return float(r["lut4"]) if "lut4" in r else float(_bits(r))


def _pareto_flags(rows):
    """Per scene, the points on the front of error, time and area."""
    flags = np.zeros(len(rows), dtype=bool)
    for scene in dict.fromkeys(r["scene"] for r in rows):
        idx = [i for i, r in enumerate(rows) if r["scene"] == scene]
        sub = [rows[i] for i in idx]
        flags[idx] = pareto([_error(r) for r in sub], [_time(r) for r in sub],
                            [_area(r) for r in sub]) & np.isfinite([_error(r) for r in sub])
    return flags


def _error(r) -> float:
    """The total normal error, max (deg), of a point the fronts compare:
    infinite for the Gouraud baseline, which has no normals, and for both
    baselines unless ``--synth pixels`` counted their extra units (word bits
    and the span unit alone leave Phong's normaliser out)."""
    if r["error_max_deg"] is None or (r["interpolation"] != "arc"
                                      and r.get("synth_block") != "pixels"):
        return np.inf
    return float(r["error_max_deg"])


def _plot(path: Path, rows: list[dict], scene: str) -> None:
    """Error against time per frame and against area, each panel's own
    Pareto front drawn and ringed."""
    from arcshade.model.plotting import pyplot

    plt = pyplot()
    rows = [r for r in rows if r["error_max_deg"] is not None]  # Gouraud: no normals
    synth = all("frame_us" in r for r in rows)
    err = np.array([r["error_max_deg"] for r in rows])
    axes_of = [
        (np.array([_time(r) for r in rows]),
         f"time per frame (us: cycles / fmax of the {_block_name(rows)})" if synth
         else "cycles per frame"),
        (np.array([_area(r) for r in rows]),
         f"{_block_name(rows)} LUT4" if synth else "word bits (normal + guard + coef)"),
    ]
    cells = bool(rows) and all("pipeline_cells" in r for r in rows)
    if cells:  # --cells: the whole pipeline too, setup and row unit included
        axes_of.append((np.array([float(r["pipeline_cells"]) for r in rows]),
                        "whole pipeline, yosys word-level cells"))
    fig, axes = plt.subplots(1, len(axes_of), figsize=(6.0 * len(axes_of), 4.8), dpi=100)
    knobs = list(dict.fromkeys(r["knob"] for r in rows))
    # the baselines' whole-pipeline cells are measured, so they rank there
    ranked_all = np.array([r["error_max_deg"] is not None for r in rows])
    ranked = np.isfinite([_error(r) for r in rows])
    for i, (ax, (cost, label)) in enumerate(zip(axes, axes_of, strict=True)):
        ok = ranked_all if i == 2 else ranked
        front = pareto(cost, np.where(ok, err, np.inf)) & ok
        for k, knob in enumerate(knobs):
            sel = np.array([r["knob"] == knob for r in rows])
            ax.scatter(cost[sel], err[sel], s=26, label=knob, color=f"C{k % 10}", zorder=3)
        order = np.argsort(cost[front])
        ax.step(cost[front][order], err[front][order], "k--", lw=1, where="post",
                label="Pareto front", zorder=2)
        ax.scatter(cost[front], err[front], s=90, facecolors="none", edgecolors="k", zorder=4)
        for r, c, e, f in zip(rows, cost, err, front, strict=True):
            if f:
                ax.annotate(r["point"], (c, e), fontsize=6, xytext=(3, 3),
                            textcoords="offset points")
        ax.set_yscale("log")
        ax.set_xlabel(label)
        ax.set_ylabel("total error, max (deg)")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle(f"{scene}: what accuracy costs (Pareto points ringed)", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, format="png")
    plt.close(fig)


# --------------------------------------------------------------------------
# the word-length advisor

#: the widths the advisor searches, smallest first
ADVISE_RANGES = {"normal_frac": range(6, 25), "guard_bits": range(0, 13),
                 "coef_bits": range(10, 27)}


def _meets(row, max_lsb, max_deg) -> bool:
    if max_deg is not None and row["error_max_deg"] > max_deg:
        return False
    return max_lsb is None or row["error_max_lsb"] <= max_lsb


def _at(scene, base: PipelineConfig, synth, **formats) -> dict:
    cfg = base.replace(formats=formats)
    return evaluate(Point(str(scene), "base", None, cfg.to_dict(), synth))


def advise(scene: str, base: PipelineConfig, *, max_lsb=None, max_deg=None, synth=None,
           progress=None) -> dict:
    """The smallest ``normal_frac``, ``guard_bits`` and ``coef_bits`` that keep
    ``scene``'s total error within the target, measured point by point.

    Each width is searched upwards from its smallest value with the others at
    their largest, then fixed, in the order ``normal_frac``, ``guard_bits``,
    ``coef_bits`` (the error falls monotonically with each, measured on the
    sweeps of ``docs/sweep.md``). The uniform design it is set against holds
    every word to one width ``W``: ``normal_frac = coef_bits = W`` and no guard
    bits, the smallest ``W`` that meets the same target."""
    if max_lsb is None and max_deg is None:
        raise InputError("advise: give --max-lsb or --max-deg")
    _has_normals(base, "advise")
    path = _scene_path(scene)
    tried = []

    def measure(**widths):
        try:
            row = _at(path, base, synth, **widths)
        except InputError:
            return None  # an impossible combination (too wide for int64)
        tried.append(row)
        if progress is not None:
            progress(row)
        return row

    top = {k: max(r) for k, r in ADVISE_RANGES.items()}
    chosen = dict(top)
    for knob in ("normal_frac", "guard_bits", "coef_bits"):
        for v in ADVISE_RANGES[knob]:
            row = measure(**{**chosen, knob: v})
            if row is not None and _meets(row, max_lsb, max_deg):
                chosen[knob] = v
                break
        else:
            raise InputError(f"advise: {Path(scene).stem}: no {knob} up to {top[knob]} meets "
                             "the target")
    best = measure(**chosen)
    uniform = None
    for w in range(8, 25):
        row = measure(normal_frac=w, guard_bits=0, coef_bits=w)
        if row is not None and _meets(row, max_lsb, max_deg):
            uniform = row
            break
    out = {"scene": Path(path).stem, "target": {"max_lsb": max_lsb, "max_deg": max_deg},
           "advised": best, "uniform": uniform, "points_measured": len(tried)}
    if synth and uniform is not None:
        out["saved"] = {k: uniform[k] - best[k] for k in ("lut4", "ff", "mult18x18d")}
        out["saved"]["fmax_mhz"] = best["fmax_mhz"] - uniform["fmax_mhz"]
    return out
