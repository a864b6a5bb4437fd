"""The main job: a triangle stream through the golden model, with its error
budget, cycle count, images and per-pixel dump.

The output folder receives (formats in ``docs/formats.md``):
``report.json``, ``shaded.png``, ``reference.png``, ``error.png`` and
``pixels.npz``, all written at once by :func:`~arcshade.sim.outputs.staged_output`.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from arcshade.model.algorithm import float_method
from arcshade.model.budget import Budget, error_budget
from arcshade.model.concurrent import concurrently
from arcshade.model.config import Interpolation, PipelineConfig
from arcshade.model.cycles import CycleReport, output_latency, pipeline_cycles
from arcshade.model.effects import (
    INTENSITY_OUTPUT,
    Effects,
    LaneMode,
    all_effects,
    scene_effects,
    shade_float,
    vertex_intensities,
)
from arcshade.model.errors import InputError
from arcshade.model.geometry import Frame
from arcshade.model.golden import GoldenResult, golden
from arcshade.model.reference import ideal_equal_angle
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
from .progress import Progress

__all__ = ["Progress", "RUN_FILES", "RunResult", "simulate", "write_run"]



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
    #: the stream's triangles (after subdivision) dropped for covering no
    #: pixel centre on screen
    no_pixels: int = 0
    subdivision: dict = field(default_factory=dict)  # what subdivide() did
    effects: dict = field(default_factory=dict)  # what was simulated, what skipped
    gold_normals: GoldenResult | None = None  # the normal lanes, when gold steps dot lanes
    #: (T, 3, 3) what the triangle records carry, input order: the scene's
    #: normals, or the Gouraud baseline's vertex intensities ``(I, 0, 0)``
    vertex_vectors: np.ndarray | None = None
    #: the scene's shading terms (``cfg.effects`` but for Gouraud, whose
    #: pipeline shades at the vertices and only scales at the pixels)
    lighting: Effects | None = None
    #: (P, 3) ideal equal-angle normals, for a run without a budget (Gouraud)
    reference: np.ndarray | None = None

    @property
    def reference_normals(self) -> np.ndarray:
        """(P, 3) float64 the ideal normals the reference image shades."""
        return self.budget.reference if self.budget is not None else self.reference

    @property
    def normal_words(self) -> np.ndarray:
        """(P, 3) int64 the normal lanes' output words (of the analysis run
        when the simulated pipeline steps dot-product lanes)."""
        return (self.gold_normals or self.gold).raw

    @functools.cached_property
    def visible(self) -> np.ndarray:
        """(P,) bool: the pixels the depth test keeps."""
        i = self.gold.interp
        return visible(self.frame, self.scene.depth, i.row, i.x)

    def report(self) -> dict:
        f = self.frame
        # the Gouraud baseline has no normals: its error is the image's alone
        b = self.budget.summary if self.budget is not None else {}
        return {
            "arcshade": __version__,
            "scene": {"name": self.scene.name, "width": self.scene.width,
                      "height": self.scene.height},
            "front_end": {**(self.front_end or {}), "no_pixels": self.no_pixels},
            "triangles": f.triangles,
            "pixels": int(self.gold.raw.shape[0]),
            "pixels_visible": int(np.count_nonzero(self.visible)),
            "rows": int(f.raster.tri.size),
            "effects": self.effects,
            "subdivision": self.subdivision,
            # the setup's flags read the records' vectors: Gouraud's are intensities
            "subdivision_flagged": None if self.budget is None else
            int(np.count_nonzero(self.gold.interp.subdivide)),
            "saturated_outputs": self.gold.saturated,
            "cycles": {**self.cycles.to_dict(), "model": self.cycles.total},
            **({"bit_exact": self.rtl.bit_exact, "mismatches": self.rtl.mismatches}
               if self.rtl is not None else {}),
            "error": b,
            "config": self.cfg.to_dict(),
            "sim": self.sim,
            "timing_s": self.times,
        }


#: the files of a run, as :func:`write_run` writes them
RUN_FILES = ("report.json", "shaded.png", "reference.png", "error.png", "compare.png",
             "pixels.npz")


def effects_for(scene: ScreenTriangles, cfg: PipelineConfig, which: str = "scene") -> Effects:
    """The effects a run elaborates: a configuration's own ``[effects]``
    table when it has one, else derived from ``scene`` (``which="scene"``)
    or the full set (``"all"``)."""
    return _pipeline_effects(scene, cfg, lighting_for(scene, cfg, which))


def _pipeline_effects(scene: ScreenTriangles, cfg: PipelineConfig, lighting: Effects) -> Effects:
    """The scene's ``lighting`` as the pipeline elaborates it: as it is, or
    for the Gouraud baseline (which shades at the vertices) its intensity
    output."""
    if cfg.method.interpolation is not Interpolation.GOURAUD:
        return lighting
    if not lighting.terms:
        raise InputError(f"{scene.name}: method.interpolation = 'gouraud' interpolates "
                         "shaded intensities, and the scene has no lit shading terms")
    return INTENSITY_OUTPUT


def lighting_for(scene: ScreenTriangles, cfg: PipelineConfig, which: str = "scene") -> Effects:
    """The scene's shading terms as :func:`effects_for` derives them; for
    the Gouraud baseline, what its front end shades the vertices with."""
    if cfg.effects != Effects() and cfg.effects != INTENSITY_OUTPUT:
        return cfg.effects
    fx = all_effects(scene) if which == "all" else scene_effects(scene)
    if cfg.method.interpolation is Interpolation.PHONG and fx.lanes is LaneMode.DOTS:
        # the baseline normalises the normal, so it steps all three components
        fx = dataclasses.replace(fx, lanes=LaneMode.NORMAL)
    return fx


def _effects_report(fx: Effects, full: Effects, split: dict, forced: bool) -> dict:
    """``effects`` of ``report.json``: what the run simulated and what it
    skipped, against the full set ``full``."""
    simulated, skipped = [], []
    lanes = (f"{fx.lane_count} lane{'s' if fx.lane_count > 1 else ''} "
             f"({', '.join(fx.lane_names)})")
    simulated.append(f"lanes: {', '.join(fx.lane_names)}")
    if fx.lanes is LaneMode.DOTS:
        skipped.append(f"normal lanes: {3 - fx.lane_count} of 3 (the lanes step N.V directly)")
    if fx.shade and fx.lanes is LaneMode.NORMAL and fx.terms:
        simulated.append("per-pixel dot products")
    elif full.shade and full.lanes is LaneMode.NORMAL and full.terms:
        skipped.append("per-pixel dot products")
    for unit in ("ambient", "diffuse", "specular"):
        (simulated if unit in fx.units else skipped).append(f"{unit} shading")
    needed = split.get("flagged", 0) > 0
    (simulated if needed or forced else skipped).append("subdivision")
    return {"mode": "all" if forced else "scene", "simulated": simulated, "skipped": skipped,
            "summary": lanes, **fx.describe(),
            "budget_lanes": "normal" if fx.lanes is LaneMode.NORMAL else
            "normal (an analysis run beside the simulated lanes)"}


def simulate(scene: ScreenTriangles, cfg: PipelineConfig, progress: Progress,
             effects: str = "scene") -> RunResult:
    """Adaptive subdivision, then the golden model with the scene's effects
    (``effects``: one of :data:`~arcshade.model.effects.EFFECT_CHOICES`), the float64 algorithm,
    references, budget and cycle model.

    The error budget is in degrees of the normal, so when the effects step
    dot-product lanes the golden model also runs the three normal lanes for
    it (an analysis beside the simulated pipeline, timed on its own)."""
    lighting = lighting_for(scene, cfg, effects)
    fx = _pipeline_effects(scene, cfg, lighting)
    gouraud = cfg.method.interpolation is Interpolation.GOURAUD
    cfg = cfg.replace(effects=fx)
    sb = cfg.formats.subpixel_bits
    progress.expect("raster", "golden", *(
        ("reference",) if gouraud else
        ("float" if fx.lanes is LaneMode.NORMAL else "normals", "budget")), "cycles", first=True)
    scene, split = subdivide(scene, cfg.method.subdivide_below, cfg.method.subdivide_depth, sb)
    # a triangle that covers no pixel centre takes no setup slot: the front
    # end drops it before the pipeline (the RTL is fed the same stream)
    frame = Frame.build(scene.quantised_verts(sb), scene.normals, scene.width, scene.height, sb)
    scene, no_pixels = scene.covering(sb, frame.raster)
    if no_pixels:  # the stream without them: its own frame
        frame = Frame.build(scene.quantised_verts(sb), scene.normals, scene.width,
                            scene.height, sb)
    progress.done("raster")
    if gouraud:  # the front end shades the vertices; the pipeline interpolates that
        vectors = vertex_intensities(scene.normals, lighting)
        frame_n = frame  # the same vectors in the frame's sorted vertex order
        frame = dataclasses.replace(frame, normals=np.take_along_axis(
            vectors, frame.order[:, :, None], axis=1))
        gold = golden(frame, cfg)
        progress.done("golden")
        reference = ideal_equal_angle(frame_n, gold.interp.row, gold.interp.x)
        progress.done("reference")
        cycles = pipeline_cycles(frame, cfg)
        progress.done("cycles")
        report = _effects_report(fx, fx, split, effects == "all")
        report.update({
            "simulated": ["lanes: I (the intensity, shaded at the vertices)",
                          "vertex shading in the front end: "
                          f"{', '.join(lighting.units) or 'none'}"]
            + [x for x in report["simulated"] if x == "subdivision"],
            "skipped": ["normal lanes: 3 of 3 (Gouraud steps the intensity)",
                        "per-pixel shading (the shading unit only scales to 8 bits)"]
            + [x for x in report["skipped"] if x == "subdivision"],
            "budget_lanes": "none (Gouraud has no normals; its error is the image's)",
            "vertex_shading": lighting.describe(),
        })
        return RunResult(scene, cfg, frame, gold, None, cycles, times=progress.times,
                         subdivision=split, effects=report, vertex_vectors=vectors,
                         lighting=lighting, reference=reference, no_pixels=no_pixels)
    gold = golden(frame, cfg)
    progress.done("golden")
    if fx.lanes is LaneMode.NORMAL:
        gold_n, cfg_n = gold, cfg
        algo = float_method(frame, cfg.method)
        progress.done("float")
    else:  # the analysis run of the normal lanes, beside the float64 algorithm
        cfg_n = cfg.replace(effects=Effects())
        gold_n, algo = concurrently(lambda: golden(frame, cfg_n),
                                    lambda: float_method(frame, cfg.method),
                                    values=int(frame.steps.sum()))
        progress.done("normals")
    budget = error_budget(frame, cfg_n, gold_n, algo)
    progress.done("budget")
    cycles = pipeline_cycles(frame, cfg)
    progress.done("cycles")
    full = effects_for(scene, PipelineConfig(), "all")
    report = _effects_report(fx, full, split, effects == "all")
    # against the full set: its lanes, and its cycles (only the shading
    # unit's stages differ)
    full_cycles = cycles.total_at(output_latency(cfg.replace(effects=full)) - output_latency(cfg))
    report["vs_all"] = {"lanes": full.lane_count, "units": full.units,
                        "cycles": full_cycles, "cycles_saved": full_cycles - cycles.total}
    return RunResult(scene, cfg, frame, gold, budget, cycles, times=progress.times,
                     subdivision=split, effects=report,
                     gold_normals=None if gold_n is gold else gold_n,
                     vertex_vectors=scene.normals, lighting=fx, no_pixels=no_pixels)


def _shade(normals, res: RunResult):
    """Float shading of ``(P, 3)`` normals by the run's shading terms, 8-bit
    ``(P,)``; a run without shading shows its normals as colours, ``(P, 3)``."""
    if not res.lighting.shade:
        n = normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
        return np.clip(np.floor(127.5 * (n + 1.0) + 0.5), 0, 255)
    return shade_float(normals, res.lighting)


def _image(frame: Frame, row, x, values, fill=0.0):
    r = frame.raster
    img = np.full((r.height, r.width, *np.shape(values)[1:]), fill, dtype=np.float64)
    img[r.y[row], x] = values
    return img


def images(res: RunResult):
    """The run's pipeline image, reference image and covered mask
    (``(H, W)`` or ``(H, W, 3)`` float64, ``(H, W)`` bool): the pipeline's
    own intensities when it shades, else its normals as colours; the
    reference shades the ideal normals the same way."""
    f, b = res.frame, res.budget
    row, x = res.gold.interp.row, res.gold.interp.x
    vis = res.visible
    vr, vx = row[vis], x[vis]
    own = res.gold.intensity[vis] if res.gold.intensity is not None else _shade(b.fixed[vis], res)
    shaded = _image(f, vr, vx, own)
    reference = _image(f, vr, vx, _shade(res.reference_normals[vis], res))
    covered = _image(f, vr, vx, np.ones(vr.size)) > 0
    return shaded, reference, covered


def intensity_error(shaded, reference, covered) -> dict:
    """``error.intensity_lsb``: the images' difference in 8-bit LSBs."""
    lsb = np.abs(shaded - reference)
    lsb = lsb.max(axis=2) if lsb.ndim == 3 else lsb
    return {
        "max": float(lsb[covered].max(initial=0)),
        "mean": float(lsb[covered].mean()) if covered.any() else 0.0,
        "pixels_off_by_one_or_more": int(np.count_nonzero(lsb[covered] >= 1)),
    }


def write_run(res: RunResult, out_dir: str | Path, progress: Progress,
              extra: dict | None = None) -> dict:
    """Write every output of a run into ``out_dir`` at once; return the report.
    ``extra``: more text files to write beside them, by name."""
    extra = extra or {}
    f, b = res.frame, res.budget
    row, x = res.gold.interp.row, res.gold.interp.x
    vis = res.visible
    vr, vx = row[vis], x[vis]
    shaded, reference, covered = images(res)
    with staged_output(out_dir) as stage:
        write_image(stage / "shaded.png", shaded)
        write_image(stage / "reference.png", reference)
        write_compare(stage / "compare.png", shaded, reference, covered,
                      f"{res.scene.name} ({res.sim['name']})")
        if b is not None:
            write_heatmap(
                stage / "error.png",
                _image(f, vr, vx, b.errors["total"][vis], fill=np.nan),
                f"total normal error, {res.scene.name} ({res.sim['name']})",
                "degrees (fixed point vs ideal equal-angle)",
            )
        else:
            write_heatmap(
                stage / "error.png",
                np.where(covered, np.abs(shaded - reference), np.nan),
                f"intensity error, {res.scene.name} ({res.sim['name']})",
                "8-bit LSBs (pipeline vs float64 shading of the ideal normals)",
            )
        normals = {"raw": res.normal_words.astype(np.int32), "normal": b.fixed,
                   "algorithm": b.algorithm} if b is not None else {}
        write_npz(
            stage / "pixels.npz",
            x=x.astype(np.int32),
            y=f.raster.y[row].astype(np.int32),
            tri=f.raster.tri[row].astype(np.int32),
            lanes=res.gold.raw.astype(np.int32),
            **({"intensity": res.gold.intensity.astype(np.uint8)}
               if res.gold.intensity is not None else {}),
            **normals,
            reference=res.reference_normals,
            cycle=res.cycles.pixel_cycle,
            visible=vis,
        )
        progress.done("images")
        report = res.report()
        report["error"]["intensity_lsb"] = intensity_error(shaded, reference, covered)
        if res.rtl is not None:
            report["cycles"]["total"] = res.rtl.cycles_rtl  # measured on the RTL
        write_json(stage / "report.json", report)
        for name, text in extra.items():
            (stage / name).write_text(text)
        assert sorted(f.name for f in stage.iterdir()) == sorted((*RUN_FILES, *extra))
    return report


#: what the front end drops a scene's triangles for (``report.json`` ``front_end``)
FRONT_END_DROPS = ("behind_camera", "back_faces", "degenerate", "off_screen")


def summary_lines(report: dict) -> list[str]:
    """The short summary printed after a run."""
    e = report["error"]
    c = report["cycles"]

    def stat(k):
        s = e[k]
        return f"max {s['max_deg']:.4f}  mean {s['mean_deg']:.5f}  p99 {s['p99_deg']:.4f} deg"

    per_pixel = "no pixels" if c["per_pixel"] is None else (
        f"{c['per_pixel']} per pixel, bound by {c['bound_by']}")
    lines = [
        f"scene {report['scene']['name']}: {report['triangles']} triangles, "
        f"{report['pixels']} pixels, {report['rows']} rows",
        f"cycles {c['total']} ({per_pixel}), sim {report['sim']['name']}",
        *([f"effects {report['effects']['summary']}; "
           f"units {', '.join(report['effects']['units']) or 'none'}"]
          if report.get("effects") else []),
    ]
    if report["pixels"] == 0:
        fe = report.get("front_end")
        dropped = (f" (of the mesh's {fe['mesh']} triangles: "
                   + ", ".join(f"{fe[k]} {k.replace('_', ' ')}" for k in FRONT_END_DROPS)
                   + ")") if fe and "mesh" in fe else ""
        return lines + [f"no pixels to measure an error on: the stream covers none{dropped}"] + (
            [f"bit exact: {report['bit_exact']}"] if "bit_exact" in report else [])
    il = e.get("intensity_lsb")
    if il is not None:
        lines.append(f"intensity      max {il['max']:.0f}  mean {il['mean']:.4f} LSB")
    if "approximation" not in e:  # the Gouraud baseline: no normals
        return lines + ([f"bit exact: {report['bit_exact']}"] if "bit_exact" in report else [])
    comp = e["approximation"]["components"]
    lines += [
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
