"""The hard-case catalogue: screen triangles that stress one part each of the
pipeline's numerics, with why each is hard and what the pipeline does.

One home for them: the golden-model property tests, the RTL testbenches
(Amaranth simulator, cocotb + Icarus, Verilator) and ``bench/hard_cases.py``
(which measures each case against :func:`~arcshade.model.error_bound.error_bound`
for ``docs/hard-cases.md``) all build their streams from :func:`catalogue`.

Cases that the front end refuses (antiparallel normals, zero or non-finite
values) are in :data:`REFUSED`: input texts with the message they get.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .scenes import ScreenTriangles

__all__ = ["HardCase", "catalogue", "catalogue_scene", "rotated", "REFUSED"]


def rotated(axis_deg, angle_rad):
    """A unit normal ``angle_rad`` away from +z, towards azimuth ``axis_deg``."""
    a = np.radians(axis_deg)
    return np.array([np.sin(angle_rad) * np.cos(a), np.sin(angle_rad) * np.sin(a),
                     np.cos(angle_rad)])


@dataclass(frozen=True)
class HardCase:
    """One hard case: a triangle in screen pixels and its vertex normals.

    name : short identifier; why : what makes it hard; handling : what the
    pipeline does with it; verts : (3, 2) float64 pixels; normals : (3, 3)
    float64 (not necessarily unit: the front end renormalises)
    """

    name: str
    why: str
    handling: str
    verts: np.ndarray
    normals: np.ndarray


_Z = np.array([0.0, 0.0, 1.0])
_THRESHOLD = np.arccos(0.77)


def catalogue(width: int = 64, long_spans: bool = False) -> list[HardCase]:
    """The hard cases, in a fixed order (the RTL tests name them by index).

    The first eleven fit a 64 x 16 corner of the screen (one lies above it);
    ``long_spans`` adds a span of ``width`` pixels, and at a ``width`` of 4096
    a triangle with coordinates at the limits of the fixed-point range.
    """
    c = [
        HardCase("identical normals", "psi = 0 exactly: 1 - cos psi = 0, k = 0, "
                 "the tangent T = 0 (0 / 0 in sin(phi) / |T|)",
                 "k = 0 and the zero tangent give D = 0: every pixel is the vertex normal",
                 [[2.3, 1.2], [9.7, 2.1], [4.1, 7.9]], [_Z, _Z, _Z]),
        HardCase("tiny angles", "psi = 1e-4 rad: 1 - cos psi ~ 5e-9 is below half the "
                 "state LSB, so k rounds to zero",
                 "k = 0: the arc degenerates to N(0) + t D(1) with D(1) = 0, error at most "
                 "psi (the bound's coefficient term)",
                 [[11.2, 1.4], [19.1, 3.3], [13.0, 8.6]],
                 [rotated(0, 0), rotated(0, 1e-4), rotated(90, 1e-4)]),
        HardCase("at the subdivision threshold", "cos psi = 0.77 exactly (39.6 deg): the "
                 "criterion's comparison at equality",
                 "flagged when cos psi < 0.77 in the state format, the same integer "
                 "comparison in model and RTL",
                 [[21.5, 0.6], [29.8, 6.2], [22.3, 9.4]],
                 [rotated(0, 0), rotated(0, _THRESHOLD), rotated(60, _THRESHOLD)]),
        HardCase("one-pixel spans", "spans narrower than one step: 1 / m > 1",
                 "the step is clamped to the whole arc and the offset rescaled "
                 "(short_offset), so k never exceeds the arc's own",
                 [[32.1, 0.25], [33.0, 0.3], [32.6, 5.8]],
                 [rotated(0, 0.1), _Z, rotated(90, 0.2)]),
        HardCase("two-pixel spans", "the prologue (2 p values) is the whole span",
                 "the span unit emits N(0), N(1) from the start chain only",
                 [[34.1, 1.1], [36.2, 1.0], [35.0, 6.1]],
                 [_Z, rotated(45, 0.3), rotated(135, 0.3)]),
        HardCase("one row", "a sliver: one row, edges of zero or one row",
                 "edges of no rows are set up but never stepped",
                 [[38.2, 2.7], [47.9, 3.3], [40.0, 3.7]],
                 [_Z, rotated(0, 0.2), rotated(90, 0.2)]),
        HardCase("crossing the left edge", "the first covered pixel is off screen",
                 "the span starts at the first covered pixel (x < 0) and steps to the "
                 "first visible one; cycles count the hidden steps",
                 [[-4.3, 3.1], [6.2, 9.8], [-1.0, 12.7]],
                 [_Z, rotated(20, 0.3), rotated(200, 0.3)]),
        HardCase("crossing the top edge", "the first rows are off screen",
                 "edges start at the first visible row centre (their start offset)",
                 [[12.0, -3.5], [20.5, 4.2], [14.2, 6.8]],
                 [_Z, rotated(70, 0.3), rotated(250, 0.3)]),
        HardCase("three-pixel spans", "p = 2: one phase step after the prologue",
                 "the first phase step of each of the two phases",
                 [[50.1, 1.2], [53.3, 1.4], [51.0, 5.9]],
                 [rotated(10, 0.2), rotated(100, 0.25), _Z]),
        HardCase("wholly off screen", "no visible pixel: rows and spans of no steps",
                 "in a stream fed to the pipeline: set up, no rows issued, no pixels, the "
                 "cycle model counts its setup; a run's front end drops it first",
                 [[10.0, -12.0], [20.0, -11.0], [15.0, -4.0]],
                 [_Z, rotated(0, 0.3), rotated(90, 0.3)]),
        HardCase("normals not unit length", "input normals of length 0.25 and 3",
                 "renormalised in the front end (policy: renormalise; zero, NaN or "
                 "infinite normals are refused)",
                 [[56.2, 8.1], [62.7, 9.3], [58.0, 14.6]],
                 [0.25 * _Z, 3.0 * rotated(30, 0.2), rotated(120, 0.2)]),
    ]
    if long_spans:
        c += [
            HardCase("a span of the screen's width", f"{width} pixels on one row: the "
                     "recurrence's rounding grows with the square of the span",
                     "D carries diff_guard_bits more fraction bits, so N's error stays "
                     "within the bound over the longest span",
                     [[-0.4, 10.6], [width - 0.1, 11.5], [-0.4, 12.4]],
                     [rotated(0, 0.25), rotated(180, 0.25), rotated(90, 0.2)]),
        ]
    if long_spans and width >= 4096:
        c += [
            HardCase("coordinates at the limits", "vertices at -4095.9 and 4095.9 "
                     "pixels: the edge functions' widest products",
                     "edge functions and offsets are exact integers; the rows on screen "
                     "are the clipped part of each span",
                     [[-4095.9, 14.2], [4095.9, 15.1], [-4095.9, 16.8]],
                     [rotated(0, 0.3), rotated(180, 0.3), rotated(90, 0.3)]),
        ]
    return [HardCase(h.name, h.why, h.handling, np.asarray(h.verts, dtype=np.float64),
                     np.asarray(h.normals, dtype=np.float64)) for h in c]


def catalogue_scene(width: int = 64, height: int = 20, long_spans: bool = False,
                    cases: list[HardCase] | None = None) -> ScreenTriangles:
    """The catalogue (or ``cases``) as one stream, normals renormalised as the
    front end does."""
    cases = catalogue(width, long_spans) if cases is None else cases
    verts = np.stack([h.verts for h in cases])
    normals = np.stack([h.normals for h in cases])
    normals = normals / np.linalg.norm(normals, axis=-1, keepdims=True)
    return ScreenTriangles(width, height, verts, normals, "hard-cases")


#: input the front end refuses: (what, triangles-file text, message fragment)
REFUSED = [
    ("antiparallel normals", '{"width": 8, "height": 8, "triangles": [{"v": [[0,0],[5,0],[0,5]],'
     ' "n": [[0,0,1],[0,0.001,-1],[0,1,0]]}]}', "apart"),
    ("zero normal", '{"width": 8, "height": 8, "triangles": [{"v": [[0,0],[5,0],[0,5]],'
     ' "n": [[0,0,0],[0,0,1],[0,0,1]]}]}', "zero length"),
    ("NaN coordinate", '{"width": 8, "height": 8, "triangles": [{"v": [[NaN,0],[5,0],[0,5]],'
     ' "n": [[0,0,1],[0,0,1],[0,0,1]]}]}', "not finite"),
    ("infinite normal", '{"width": 8, "height": 8, "triangles": [{"v": [[0,0],[5,0],[0,5]],'
     ' "n": [[0,0,Infinity],[0,0,1],[0,0,1]]}]}', "not finite"),
    ("coordinate beyond the range", '{"width": 8, "height": 8, "triangles": [{"v": '
     '[[5000,0],[5,0],[0,5]], "n": [[0,0,1],[0,0,1],[0,0,1]]}]}', "outside"),
]
