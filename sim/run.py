"""The main job: a triangle stream through the golden model, with its error
budget, cycle count, images and per-pixel dump.

The output folder receives (formats in ``docs/formats.md``):
``report.json``, ``shaded.png``, ``reference.png``, ``error.png`` and
``pixels.npz``, all written at once by :func:`~arcshade.sim.outputs.staged_output`.
"""

from __future__ import annotations

import functools
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from arcshade.model.algorithm import float_method
from arcshade.model.budget import Budget, error_budget
from arcshade.model.config import PipelineConfig
from arcshade.model.cycles import CycleReport, cycle_model
from arcshade.model.geometry import Frame
from arcshade.model.golden import GoldenResult, golden
from arcshade.model.scene_file import Material
from arcshade.model.scenes import ScreenTriangles
from arcshade.model.subdivide import subdivide
from arcshade.model.visibility import visible

from arcshade import __version__

from .outputs import (
    staged_output,
    write_compare,
    write_heatmap,
    write_image,
    write_json,
    write_npz,
)

__all__ = ["Progress", "RunResult", "simulate", "write_run"]



class Progress:
    """Stage-by-stage progress on stderr (silent when ``quiet``)."""

    def __init__(self, quiet: bool = False):
        self.quiet = quiet
        self.times: dict[str, float] = {}
        self._t = time.perf_counter()

    def done(self, stage: str) -> None:
        now = time.perf_counter()
        self.times[stage] = round(now - self._t, 6)
        self._t = now
        if not self.quiet:
            print(f"  {stage:<12} {self.times[stage]:8.3f} s", file=sys.stderr, flush=True)


@dataclass
class RunResult:
    scene: ScreenTriangles
    cfg: PipelineConfig
    frame: Frame
    gold: GoldenResult
    budget: Budget
    cycles: CycleReport
    sim: dict = field(default_factory=lambda: {"name": "golden"})
    times: dict = field(default_factory=dict)
    rtl: object = None  # a CosimResult, when an RTL simulator ran
    front_end: dict | None = None  # triangle counts, for a scene file
    subdivision: dict = field(default_factory=dict)  # what subdivide() did

    @functools.cached_property
    def visible(self) -> np.ndarray:
        """(P,) bool: the pixels the depth test keeps."""
        i = self.gold.interp
        return visible(self.frame, self.scene.depth, i.row, i.x)

    def report(self) -> dict:
        f = self.frame
        b = self.budget.summary
        return {
            "arcshade": __version__,
            "scene": {"name": self.scene.name, "width": self.scene.width,
                      "height": self.scene.height},
            **({"front_end": self.front_end} if self.front_end is not None else {}),
            "triangles": f.triangles,
            "pixels": int(self.gold.raw.shape[0]),
            "pixels_visible": int(np.count_nonzero(self.visible)),
            "rows": int(f.raster.tri.size),
            "subdivision": self.subdivision,
            "subdivision_flagged": int(np.count_nonzero(self.gold.interp.subdivide)),
            "saturated_outputs": self.gold.saturated,
            "cycles": {**self.cycles.to_dict(), "model": self.cycles.total},
            **({"bit_exact": self.rtl.bit_exact, "mismatches": self.rtl.mismatches}
               if self.rtl is not None else {}),
            "error": b,
            "config": self.cfg.to_dict(),
            "sim": self.sim,
            "timing_s": self.times,
        }


def simulate(scene: ScreenTriangles, cfg: PipelineConfig, progress: Progress) -> RunResult:
    """Adaptive subdivision, then the golden model, float64 algorithm,
    references, budget and cycle model."""
    scene, split = subdivide(scene, cfg.method.subdivide_below, cfg.method.subdivide_depth)
    sb = cfg.formats.subpixel_bits
    frame = Frame.build(scene.quantised_verts(sb), scene.normals, scene.width, scene.height, sb)
    progress.done("raster")
    gold = golden(frame, cfg)
    progress.done("golden")
    algo = float_method(frame, cfg.method)
    progress.done("float")
    budget = error_budget(frame, cfg, gold, algo)
    progress.done("budget")
    cycles = cycle_model(frame, cfg.timing)
    progress.done("cycles")
    return RunResult(scene, cfg, frame, gold, budget, cycles, times=progress.times,
                     subdivision=split)


def _shade(normals, scene: ScreenTriangles):
    """Float preview shading of ``(P, 3)`` normals: ambient, Lambert diffuse and
    Blinn specular per light (the viewer along +z), 8-bit ``(P,)``; a scene
    without lights shows its normals as colours, ``(P, 3)``."""
    mat = scene.material if scene.material is not None else Material()
    n = normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    if len(scene.lights) == 0:
        return np.clip(np.floor(127.5 * (n + 1.0) + 0.5), 0, 255)
    i = np.full(len(n), mat.ambient)
    for light, strength in zip(scene.lights, scene.intensities, strict=True):
        i += strength * mat.diffuse * np.maximum(n @ light, 0.0)
        if mat.specular > 0:
            h = light + np.array([0.0, 0.0, 1.0])
            h = h / np.linalg.norm(h)
            i += strength * mat.specular * np.maximum(n @ h, 0.0) ** mat.shininess
    return np.clip(np.floor(255.0 * i + 0.5), 0, 255)


def _image(frame: Frame, row, x, values, fill=0.0):
    r = frame.raster
    img = np.full((r.height, r.width, *np.shape(values)[1:]), fill, dtype=np.float64)
    img[r.y[row], x] = values
    return img


def write_run(res: RunResult, out_dir: str | Path, progress: Progress) -> dict:
    """Write every output of a run into ``out_dir`` at once; return the report."""
    f, b = res.frame, res.budget
    row, x = res.gold.interp.row, res.gold.interp.x
    vis = res.visible
    vr, vx = row[vis], x[vis]
    shaded = _image(f, vr, vx, _shade(b.fixed[vis], res.scene))
    reference = _image(f, vr, vx, _shade(b.reference[vis], res.scene))
    covered = _image(f, vr, vx, np.ones(vr.size)) > 0
    with staged_output(out_dir) as stage:
        write_image(stage / "shaded.png", shaded)
        write_image(stage / "reference.png", reference)
        write_compare(stage / "compare.png", shaded, reference, covered,
                      f"{res.scene.name} ({res.sim['name']})")
        write_heatmap(
            stage / "error.png",
            _image(f, vr, vx, b.errors["total"][vis], fill=np.nan),
            f"total normal error, {res.scene.name} ({res.sim['name']})",
            "degrees (fixed point vs ideal equal-angle)",
        )
        write_npz(
            stage / "pixels.npz",
            x=x.astype(np.int32),
            y=f.raster.y[row].astype(np.int32),
            tri=f.raster.tri[row].astype(np.int32),
            raw=res.gold.raw.astype(np.int32),
            normal=b.fixed,
            algorithm=b.algorithm,
            reference=b.reference,
            cycle=res.cycles.pixel_cycle,
            visible=vis,
        )
        progress.done("images")
        report = res.report()
        lsb = np.abs(shaded - reference)
        lsb = lsb.max(axis=2) if lsb.ndim == 3 else lsb
        report["error"]["intensity_lsb"] = {
            "max": float(lsb[covered].max(initial=0)),
            "mean": float(lsb[covered].mean()) if covered.any() else 0.0,
            "pixels_off_by_one_or_more": int(np.count_nonzero(lsb[covered] >= 1)),
        }
        if res.rtl is not None:
            report["cycles"]["total"] = res.rtl.cycles_rtl  # measured on the RTL
        report["timing_s"] = dict(progress.times)
        write_json(stage / "report.json", report)
    return report


def summary_lines(report: dict) -> list[str]:
    """The short summary printed after a run."""
    e = report["error"]
    c = report["cycles"]

    def stat(k):
        s = e[k]
        return f"max {s['max_deg']:.4f}  mean {s['mean_deg']:.5f}  p99 {s['p99_deg']:.4f} deg"

    comp = e["approximation"]["components"]
    lines = [
        f"scene {report['scene']['name']}: {report['triangles']} triangles, "
        f"{report['pixels']} pixels, {report['rows']} rows",
        f"cycles {c['total']} ({c['per_pixel']} per pixel), sim {report['sim']['name']}",
        f"approximation  {stat('approximation')}",
        *(f"  {k:<14} {stat_c}" for k, stat_c in (
            (k, f"max {comp[k]['max_deg']:.4f}  mean {comp[k]['mean_deg']:.5f} deg")
            for k in comp)),
        f"quantisation   {stat('quantisation')}",
        f"total          {stat('total')}",
        f"vs Phong       {stat('vs_phong')}",
    ]
    bd = e.get("bounds") or {}
    if bd:
        lines.append(
            f"psi max {bd['psi_max_deg']:.2f} deg: Delta {bd['delta_at_psi_max_deg']:.4f} deg, "
            f"increment error / Delta <= {bd['increment_error_over_delta_max']:.3f}"
        )
    if "bit_exact" in report:
        lines.append(f"bit exact: {report['bit_exact']}")
    return lines
