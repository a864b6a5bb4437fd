"""Stimulus and expected responses for RTL runs, from the golden model.

The records here are the stream payloads of :mod:`arcshade.hdl.records`,
filled from a golden run so that testbenches of every simulator compare the
RTL with the same integers.
"""

from __future__ import annotations

import numpy as np
from arcshade.model.config import Form, PipelineConfig
from arcshade.model.geometry import Frame
from arcshade.model.golden import FixedArith, GoldenResult
from arcshade.model.recurrence import arc_prologue, phase_states

__all__ = ["span_starts", "expected_pixels"]


def span_starts(frame: Frame, cfg: PipelineConfig, gold: GoldenResult) -> list[dict]:
    """The span unit's input records, one per row with visible pixels, in
    stream order (values for :func:`arcshade.hdl.records.pack`)."""
    span = gold.interp.arcs["span"]
    ops = FixedArith(cfg).ops
    p = cfg.method.lookahead
    form = cfg.method.form
    first = arc_prologue(span.n0, span.d1, form, span.coef1, p, ops)
    _, phase = phase_states(first, form, ops)
    coefp = span.coef1 if p == 1 else span.coefp
    prepared = ops.prepare(coefp, form)
    r = frame.raster
    rows = np.flatnonzero(frame.steps > 0)
    records = []
    for a, row in enumerate(rows.tolist()):
        if form is Form.DIRECT:
            coef = {"c2": int(prepared[a])}
        else:
            coef = {"mant": int(prepared[a, 0]), "shift": int(prepared[a, 1])}
        records.append({
            "tri": int(r.tri[row]),
            "y": int(r.y[row]),
            "x": int(r.lo[row]),
            "steps": int(frame.steps[row]),
            "hidden": int(r.x0[row] - r.lo[row]),
            "init": first[a].tolist(),
            "phase": phase[a].tolist(),
            "coef": coef,
        })
    return records


def expected_pixels(frame: Frame, gold: GoldenResult) -> np.ndarray:
    """``(P, 3 + L [+ 1])`` int64 rows ``tri, x, y``, the ``L`` lane words
    and, when the run shades, the intensity: the pixel records the RTL must
    produce, in order (the columns of :func:`arcshade.sim.cosim.pixel_rows`)."""
    r = frame.raster
    row, x = gold.interp.row, gold.interp.x
    cols = [r.tri[row], x, r.y[row], gold.raw]
    if gold.intensity is not None:
        cols.append(gold.intensity)
    return np.column_stack(cols).astype(np.int64)


def triangle_records(verts, normals, cfg: PipelineConfig) -> list[dict]:
    """The pipeline's input records for screen-space triangles.

    verts : (T, 3, 2) int64 vertex coordinates (``subpixel_bits`` fraction
        bits), in input order; normals : (T, 3, 3) float64 unit normals
    """
    from arcshade.model.golden import quantise_normals

    q = quantise_normals(normals, cfg)
    return [{"tri": t, "v": [{"x": int(verts[t, k, 0]), "y": int(verts[t, k, 1])}
                             for k in range(3)],
             "n": q[t].tolist()} for t in range(verts.shape[0])]
