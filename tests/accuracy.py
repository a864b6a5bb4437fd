"""The measured accuracy that ``test_accuracy.py`` holds the model to.

For each of the five test configurations (:data:`tests.hard_cases.CONFIGS`)
and the classic Phong baseline (:data:`RECORDED`),
on the default scene and on each triangle of the hard-case stream (the
catalogue at 4096 pixels, long spans included), the largest and the mean
per-pixel error of each term of the budget, in degrees.

``accuracy.json`` beside this file holds these figures as measured at the
commit that last changed the arithmetic. A change that makes the model less
accurate fails the tests; one that is meant to change the figures (new
numerics, new word lengths) re-measures them, and the diff of the JSON file
shows the reviewer what it costs::

    python -m tests.accuracy > tests/accuracy.json
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from arcshade.model.budget import error_budget
from arcshade.model.config import PipelineConfig
from arcshade.model.error_bound import error_bound
from arcshade.model.golden import golden
from arcshade.model.hard_cases import catalogue
from arcshade.model.scene_file import default_scene
from arcshade.model.scenes import ScreenTriangles

from .conftest import frame_of
from .hard_cases import CONFIGS, hard_cases

__all__ = ["MARGIN", "RECORD", "RECORDED", "TERMS", "dumps", "load", "measure", "record"]

#: the budget's terms held to the record: the two parts and the three
#: components of the approximation
TERMS = ("quantisation", "approximation", "increment", "setup_formula", "start_step")

#: relative margin of the record. The figures are deterministic (integers
#: against float64, whose reordering moves an angle by ~1e-12 relative), so
#: the margin is not noise: it is the smallest change worth failing on. 2 %
#: is far below the accuracy regressions of bench/mutants.py (output
#: rounding truncated, one of the smallest, moves the default scene's mean
#: quantisation error by +84 %), and far above the 1e-12 that reordering
#: float64 work may move it.
MARGIN = 0.02

#: the recorded figures
RECORD = Path(__file__).with_name("accuracy.json")

HARD_WIDTH = 4096

#: the configurations recorded: the RTL tests' five and the classic Phong
#: baseline (linear normals, normalised per pixel), whose only error
#: against classic Phong is its quantisation
RECORDED = {**{name: cfg for name, (cfg, _) in CONFIGS.items()},
            "phong": PipelineConfig().replace(method={"mode": "per-scanline",
                                                      "interpolation": "phong"})}


def hard_case_names() -> list[str]:
    return [h.name for h in catalogue(HARD_WIDTH, long_spans=True)]


def scenes() -> dict[str, ScreenTriangles]:
    v, n = hard_cases(HARD_WIDTH, long_span=True)
    return {"default scene": default_scene(), "hard cases": ScreenTriangles(HARD_WIDTH, 64, v, n)}


def _per_triangle(frame, values, row, fn):
    out = np.full(frame.triangles, 0.0)
    tri = frame.raster.tri[row]
    if fn == "max":
        np.maximum.at(out, tri, values)
        return out
    total = np.bincount(tri, weights=values, minlength=frame.triangles)
    count = np.bincount(tri, minlength=frame.triangles)
    return np.where(count > 0, total / np.maximum(count, 1), 0.0)


def measure(name: str) -> dict:
    """The figures of configuration ``name`` and the derived bounds.

    Returns ``{case: {term: {"max": deg, "mean": deg}}}`` with the cases
    ``"default scene"`` (over all its pixels) and each hard case by name (over
    its triangle's pixels), and under the key ``"bound"`` the derived
    per-triangle bounds of the hard cases, ``{case: {"quantisation": deg,
    "approximation": deg, "covers_form": bool, "psi_deg": deg,
    "longest_span": pixels}}``.
    """
    cfg = RECORDED[name]
    out, bounds = {}, {}
    for scene_name, scene in scenes().items():
        frame = frame_of(scene, cfg.formats.subpixel_bits)
        gold = golden(frame, cfg)
        budget = error_budget(frame, cfg, gold)
        row = gold.interp.row
        if scene_name == "default scene":
            out[scene_name] = {t: {"max": float(budget.errors[t].max()),
                                   "mean": float(budget.errors[t].mean())} for t in TERMS}
            continue
        eb = error_bound(frame, cfg)
        per = {t: {fn: _per_triangle(frame, budget.errors[t], row, fn) for fn in ("max", "mean")}
               for t in TERMS}
        for i, case in enumerate(hard_case_names()):
            out[case] = {t: {fn: float(per[t][fn][i]) for fn in ("max", "mean")} for t in TERMS}
            bounds[case] = {"quantisation": float(eb.quantisation_deg[i]),
                            "approximation": float(eb.approximation_deg[i]),
                            "covers_form": bool(eb.covers_form),
                            "psi_deg": float(eb.psi_deg[i]),
                            "longest_span": int(eb.longest_span[i])}
    out["bound"] = bounds
    return out


def record() -> dict:
    """Every configuration's figures, without the bounds (which
    ``error_bound`` computes anew), as ``accuracy.json`` holds them."""
    rec = {}
    for name in RECORDED:
        m = measure(name)
        m.pop("bound")
        rec[name] = m
    return rec


def dumps(rec: dict) -> str:
    """The record as JSON, one line per case: ``{config: {case: {term:
    [max, mean]}}}`` (floats as Python writes them, exactly)."""
    parts = []
    for name, cases in rec.items():
        lines = [f"  {json.dumps(case)}: "
                 + json.dumps({t: [v["max"], v["mean"]] for t, v in terms.items()})
                 for case, terms in cases.items()]
        parts.append(f" {json.dumps(name)}: {{\n" + ",\n".join(lines) + "\n }")
    return "{\n" + ",\n".join(parts) + "\n}\n"


def load() -> dict:
    """``accuracy.json`` as :func:`measure` gives its figures."""
    rec = json.loads(RECORD.read_text())
    return {name: {case: {t: {"max": v[0], "mean": v[1]} for t, v in terms.items()}
                   for case, terms in cases.items()} for name, cases in rec.items()}


if __name__ == "__main__":
    sys.stdout.write(dumps(record()))
