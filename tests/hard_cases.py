"""Shared RTL stimulus: the hard-case triangles, random streams around them,
and the configurations the RTL is checked in."""

from __future__ import annotations

import numpy as np
from arcshade.model.config import PipelineConfig
from arcshade.model.scenes import ScreenTriangles

from .conftest import random_cone_normals


def unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def rotated(axis_deg, angle_rad):
    """A unit normal ``angle_rad`` away from +z, towards azimuth ``axis_deg``."""
    a = np.radians(axis_deg)
    return np.array([np.sin(angle_rad) * np.cos(a), np.sin(angle_rad) * np.sin(a),
                     np.cos(angle_rad)])


def hard_cases(width, long_span: bool):
    """Screen-space triangles (pixels) and normals: the hard cases."""
    z = np.array([0.0, 0.0, 1.0])
    tris, norms = [], []

    def add(v, n):
        tris.append(v)
        norms.append(n)

    add([[2.3, 1.2], [9.7, 2.1], [4.1, 7.9]], [z, z, z])  # identical normals
    add([[11.2, 1.4], [19.1, 3.3], [13.0, 8.6]],
        [rotated(0, 0), rotated(0, 1e-4), rotated(90, 1e-4)])  # tiny angles
    t = np.arccos(0.77)  # at the subdivision threshold
    add([[21.5, 0.6], [29.8, 6.2], [22.3, 9.4]], [rotated(0, 0), rotated(0, t), rotated(60, t)])
    add([[31.5, 0.25], [32.4, 0.3], [31.9, 5.8]], [rotated(0, 0.1), z, rotated(90, 0.2)])  # 1 px
    add([[34.1, 1.1], [36.2, 1.0], [35.0, 6.1]], [z, rotated(45, 0.3), rotated(135, 0.3)])  # 2 px
    add([[38.2, 2.6], [47.9, 2.9], [40.0, 3.4]], [z, rotated(0, 0.2), rotated(90, 0.2)])  # 1 row
    add([[-4.3, 3.1], [6.2, 9.8], [-1.0, 12.7]], [z, rotated(20, 0.3), rotated(200, 0.3)])  # left
    add([[12.0, -3.5], [20.5, 4.2], [14.2, 6.8]], [z, rotated(70, 0.3), rotated(250, 0.3)])  # top
    if long_span:
        # one row through the middle vertex, over 1000 pixels long
        add([[2.0, 10.6], [width - 1.5, 11.5], [2.0, 12.4]],
            [rotated(0, 0.25), rotated(180, 0.25), rotated(90, 0.2)])
    return np.array(tris), np.array(norms)


def stream(width, height, long_span, seed, count):
    v, n = hard_cases(width, long_span)
    rng = np.random.default_rng(seed)
    centre = rng.uniform([2, 14], [60, height - 2], size=(count, 1, 2))
    rv = centre + rng.uniform(-6, 6, size=(count, 3, 2))
    rn = random_cone_normals(rng, count, 20.0)
    return ScreenTriangles(width, height, np.concatenate([v, rv]), np.concatenate([n, rn]))


CONFIGS = {
    "default": (PipelineConfig(), True),
    "direct": (PipelineConfig().replace(method={"form": "direct"}), True),
    "narrow": (PipelineConfig().replace(
        formats={"normal_frac": 9, "guard_bits": 3, "diff_guard_bits": 2, "coef_bits": 12,
                 "offset_frac": 6, "rounding": "truncate"},
        method={"lookahead": 1}, timing={"row_interval": 1, "setup_interval": 3}), False),
    "wide": (PipelineConfig().replace(
        formats={"normal_frac": 18, "guard_bits": 10, "coef_bits": 24, "rounding": "convergent"},
        method={"lookahead": 4}, timing={"row_fifo": 2, "setup_queue": 1}), False),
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
