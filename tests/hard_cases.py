"""Shared RTL stimulus: the hard-case catalogue (``arcshade.model.hard_cases``),
random streams around it, and the configurations the RTL is checked in."""

from __future__ import annotations

import numpy as np
from arcshade.model.config import PipelineConfig
from arcshade.model.hard_cases import catalogue_scene, rotated
from arcshade.model.scenes import ScreenTriangles

from .conftest import random_cone_normals

__all__ = ["CONFIGS", "hard_cases", "rotated", "stream", "toml_of"]


def hard_cases(width, long_span: bool):
    """Screen-space triangles (pixels) and unit normals: the catalogue's."""
    scene = catalogue_scene(width, long_spans=long_span)
    return scene.verts, scene.normals


def stream(width, height, long_span, seed, count):
    v, n = hard_cases(width, long_span)
    rng = np.random.default_rng(seed)
    centre = rng.uniform([2, 14], [60, height - 2], size=(count, 1, 2))
    rv = centre + rng.uniform(-6, 6, size=(count, 3, 2))
    rn = random_cone_normals(rng, count, 20.0)
    return ScreenTriangles(width, height, np.concatenate([v, rv]), np.concatenate([n, rn]))


CONFIGS = {
    "default": (PipelineConfig(), True),
    # a triangle every 6 cycles: the setup's schedule on twice the
    # default's units
    "direct": (PipelineConfig().replace(method={"form": "direct"},
                                        timing={"setup_interval": 6}), True),
    "narrow": (PipelineConfig().replace(
        formats={"normal_frac": 9, "guard_bits": 3, "diff_guard_bits": 2, "coef_bits": 12,
                 "offset_frac": 6, "rounding": "truncate"},
        method={"lookahead": 1}, timing={"row_interval": 1, "setup_interval": 3}), False),
    "wide": (PipelineConfig().replace(
        formats={"normal_frac": 18, "guard_bits": 10, "coef_bits": 24, "rounding": "convergent"},
        method={"lookahead": 4}, timing={"row_fifo": 24, "setup_queue": 3}), False),
    "per-scanline-corrected": (PipelineConfig().replace(
        method={"mode": "per-scanline", "setup": "corrected"}), False),
}


def toml_of(cfg: PipelineConfig) -> str:
    """``cfg`` as a configuration file (its sections hold scalars only)."""
    lines = []
    for section, values in cfg.to_dict().items():
        lines.append(f"[{section}]")
        lines += [f"{k} = {v!r}" if not isinstance(v, str) else f'{k} = "{v}"'
                  for k, v in values.items()]
    return "\n".join(lines) + "\n"
