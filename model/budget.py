"""The error budget: where each degree of normal error comes from.

For a frame and a configuration, over every visible pixel, as angles between
normals (the pipeline's output is not normalised; angles ignore its length):

* **approximation** = float64 algorithm vs the ideal equal-angle reference,
  split along a chain of float64 variants, each differing from the previous
  in one approximation:

  ``ideal`` -> *increment* (the configured mode with exact setup and exact
  start: for ``per-triangle`` the constant per-polygon increment) ->
  *setup formula* (the configured formula, exact start) -> *start step*
  (the configured start: the algorithm itself);
* **quantisation** = fixed-point golden model vs float64 algorithm;
* **total** = fixed-point vs ideal; **vs_phong** = fixed-point vs classic
  Phong (normalised barycentric), for context.

Each entry gives max, mean and p99 in degrees and the worst pixel.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .algorithm import float_method
from .bounds import dcos_rel, delta_rad
from .concurrent import concurrently, concurrently_by_key
from .config import PipelineConfig, SetupFormula, StartStep
from .geometry import Frame
from .golden import GoldenResult
from .pipeline import Interpolated
from .reference import angle_deg, classic_phong, ideal_equal_angle

__all__ = ["angle_stats", "Budget", "error_budget"]


def angle_stats(err_deg, frame: Frame, row, x) -> dict:
    """Max, mean and p99 of ``(P,)`` errors in degrees, and the worst pixel."""
    if err_deg.size == 0:
        return {"max_deg": 0.0, "mean_deg": 0.0, "p99_deg": 0.0, "worst": None}
    i = int(np.argmax(err_deg))
    return {
        "max_deg": float(err_deg[i]),
        "mean_deg": float(err_deg.mean()),
        "p99_deg": float(np.percentile(err_deg, 99)),
        "worst": {
            "x": int(x[i]),
            "y": int(frame.raster.y[row[i]]),
            "tri": int(frame.raster.tri[row[i]]),
        },
    }


@dataclasses.dataclass(frozen=True)
class Budget:
    """Per-pixel fields behind the budget (all ``(P, 3)`` float64 or ``(P,)``).

    fixed : golden output normals (unnormalised); algorithm : float64 method;
    reference : ideal equal-angle; phong : classic Phong;
    errors : name -> ``(P,)`` degrees; summary : the JSON-ready dict
    """

    fixed: np.ndarray
    algorithm: np.ndarray
    reference: np.ndarray
    phong: np.ndarray
    errors: dict
    summary: dict


def error_budget(
    frame: Frame, cfg: PipelineConfig, gold: GoldenResult, algo: Interpolated | None = None
) -> Budget:
    """Compute the budget of a golden run (``algo``: the float64 method, if
    already computed)."""
    m = cfg.method
    if algo is None:
        algo = float_method(frame, m)
    row, x = algo.row, algo.x
    exact = dataclasses.replace(m, setup=SetupFormula.EXACT, start=StartStep.EXACT)
    fixed, ref, phong, v_incr, v_setup = concurrently(
        lambda: gold.normals(cfg),
        lambda: ideal_equal_angle(frame, row, x),
        lambda: classic_phong(frame, row, x),
        lambda: float_method(frame, exact).values,
        lambda: float_method(frame, dataclasses.replace(m, start=StartStep.EXACT)).values,
        values=row.size)
    pairs = {
        "approximation": (algo.values, ref),
        "increment": (v_incr, ref),
        "setup_formula": (v_setup, v_incr),
        "start_step": (algo.values, v_setup),
        "quantisation": (fixed, algo.values),
        "total": (fixed, ref),
        "vs_phong": (fixed, phong),
        "reference_vs_phong": (ref, phong),
    }
    errors = concurrently_by_key(angle_deg, pairs, values=row.size)
    stats = concurrently_by_key(angle_stats, {k: (v, frame, row, x) for k, v in errors.items()},
                                values=row.size)
    summary = {
        "approximation": {
            **stats["approximation"],
            "components": {
                k: stats[k] for k in ("increment", "setup_formula", "start_step")
            },
        },
        **{k: stats[k] for k in ("quantisation", "total", "vs_phong", "reference_vs_phong")},
        "bounds": paper_bounds(frame, algo, errors["increment"]),
    }
    return Budget(fixed, algo.values, ref, phong, errors, summary)


def paper_bounds(frame: Frame, algo: Interpolated, increment_err) -> dict:
    """The paper's analytic bounds beside the measured increment error.

    ``psi`` of a triangle is the largest angle between its vertex normals;
    ``Delta(psi)`` bounds the error of a constant per-polygon increment and
    ``dcos(cos psi)`` its relative cosine error.
    """
    if frame.triangles == 0:
        return {}
    psi = np.arccos(np.clip(algo.cos_psi, -1.0, 1.0))
    tri = frame.raster.tri[algo.row]
    bound = np.degrees(delta_rad(psi))[tri]
    worst = int(np.argmax(psi))
    # 1e-9 deg: far above float64 rounding of the chain (see docs/error-budget.md)
    ratio = increment_err / (bound + 1e-9)
    return {
        "psi_max_deg": float(np.degrees(psi[worst])),
        "delta_at_psi_max_deg": float(np.degrees(delta_rad(psi[worst]))),
        "dcos_rel_at_psi_max": float(abs(dcos_rel(np.cos(psi[worst])))),
        "increment_error_over_delta_max": float(ratio.max()) if ratio.size else 0.0,
        "pixels_above_delta": int(np.count_nonzero(increment_err > bound + 1e-9)),
    }
