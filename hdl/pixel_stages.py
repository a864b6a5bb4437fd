"""The pipeline skeleton the per-pixel units share: a pixel record per
stage, all stages advancing together, holding while the output is full."""

from __future__ import annotations

from amaranth.hdl import Module, Signal

__all__ = ["pixel_stages"]


def pixel_stages(m: Module, i, o, stages: int):
    """``stages`` registers of the records on stream ``i``, each with its
    valid bit, into ``m``: every cycle with the output empty or taken
    (``advance``) the records move one stage on. Drives ``i.ready``,
    ``o.valid`` and ``o``'s ``tri``, ``x``, ``y`` from the last stage; the
    unit drives the rest of ``o.payload``.

    Returns ``(advance, record)``: the enable its own stages share, and the
    ``stages`` record registers (``record[s]`` is the pixel whose stage-``s``
    values the unit's registers hold)."""
    valid = [Signal(name=f"valid_{s}") for s in range(stages)]
    record = [Signal(i.payload.shape(), name=f"pixel_{s}") for s in range(stages)]
    advance = Signal()
    m.d.comb += [
        advance.eq(~valid[-1] | o.ready),
        i.ready.eq(advance),
        o.valid.eq(valid[-1]),
        o.payload.tri.eq(record[-1].tri),
        o.payload.x.eq(record[-1].x),
        o.payload.y.eq(record[-1].y),
    ]
    with m.If(advance):
        m.d.sync += [valid[0].eq(i.valid), record[0].eq(i.payload)]
        for s in range(1, stages):
            m.d.sync += [valid[s].eq(valid[s - 1]), record[s].eq(record[s - 1])]
    return advance, record
