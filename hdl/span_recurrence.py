"""The span unit: one normal per clock along a row, by the arc recurrence."""

from __future__ import annotations

from amaranth.hdl import Module, Signal, signed, unsigned
from amaranth.lib import stream, wiring
from amaranth.lib.wiring import In, Out
from arcshade.model.config import ConfigError, Form, Interpolation, PipelineConfig
from arcshade.model.fixed import Overflow

from .arc import ArcLogic
from .fixed import fit, shift_round
from .records import (
    PIXEL_BITS,
    lane_pixel_layout,
    lanes_of,
    span_lanes,
    span_start_layout,
    state_format,
)

__all__ = ["SpanRecurrence"]


class SpanRecurrence(wiring.Component):
    """Steps a span's normals, one pixel per clock, and emits pixel records.

    The recurrence is split into ``p = method.lookahead`` interleaved phases
    (see :mod:`arcshade.model.recurrence`): step ``t`` for ``t >= 2p`` is
    computed from step ``t - p`` through a loop of ``p`` registers, so the
    loop-carried multiply has ``p`` clock cycles while the output advances one
    pixel per clock, in order.

    Timing (with ``o.ready`` high): a span start accepted in cycle ``c`` has
    its step ``t`` in cycle ``c + 1 + t``; the next span is accepted in the
    cycle of the last step, so spans follow without a bubble; a visible
    pixel leaves ``timing.pixel_latency`` cycles after its step. When
    ``o.ready`` is low the whole unit holds.

    Parameters
    ----------
    cfg : PipelineConfig
        Formats, recurrence form, lookahead and output latency.

    Members
    -------
    i : ``In(stream.Signature(span_start_layout(cfg)))``
        Span starts from the row unit.
    o : ``Out(stream.Signature(lane_pixel_layout(cfg)))``
        Pixel records (each lane rounded to the normal format; for the Phong
        baseline the state words), in stream order.
    """

    def __init__(self, cfg: PipelineConfig):
        if cfg.timing.pixel_latency < 1:
            raise ConfigError(f"timing.pixel_latency = {cfg.timing.pixel_latency}: the RTL "
                              "span unit needs at least 1")
        self.cfg = cfg
        super().__init__({
            "i": In(stream.Signature(span_start_layout(cfg))),
            "o": Out(stream.Signature(lane_pixel_layout(cfg))),
        })

    def elaborate(self, platform):
        m = Module()
        cfg = self.cfg
        f = cfg.formats
        p = cfg.method.lookahead
        rnd = f.rounding
        lat = cfg.timing.pixel_latency
        st = state_format(cfg)
        start_layout = span_start_layout(cfg)
        pix = lane_pixel_layout(cfg)
        lanes = span_lanes(cfg)

        # -- output pipeline: `lat` stages; everything holds when it is full
        valid = [Signal(name=f"out_valid_{k}") for k in range(lat)]
        out = [Signal(pix, name=f"out_{k}") for k in range(lat)]
        advance = Signal()
        m.d.comb += [
            advance.eq(~valid[-1] | self.o.ready),
            self.o.valid.eq(valid[-1]),
            self.o.payload.eq(out[-1]),
        ]

        # -- the current span and its step
        cur = Signal(start_layout)
        busy = Signal()
        t = Signal(unsigned(PIXEL_BITS))
        last = Signal()
        take = Signal()
        m.d.comb += [
            last.eq(busy & (t == cur.steps - 1)),
            take.eq(advance & (~busy | last)),
            self.i.ready.eq(take),
        ]

        # -- the loop: n, d hold step t (d: the phase's difference, or N(t-p))
        n = Signal(lanes_of(st, lanes))
        d = Signal(start_layout["phase"].shape.elem_shape)
        coef = cur.coef
        al = ArcLogic(m, cfg)

        if p == 1:
            nxt_n, nxt_d = al.step(n, d, coef)
        else:
            # p - 1 registers between the multiplier and the update. The first
            # holds the products; with p >= 3 the second holds them scaled (the
            # barrel shifter). With p >= 4 the difference form splits that
            # shift into a coarse and a fine stage (its longest path), and the
            # subtract and add share the last cycle; the direct form (a
            # constant shift) gives the third register to the new difference.
            # The rest are plain delays. The words are the same at every stage.
            factor = coef.c2 if cfg.method.form is Form.DIRECT else coef.mant
            if cfg.method.form is Form.DIFFERENCE and p >= 4:
                kinds = ["product", "coarse", "fine"] + ["delay"] * (p - 4)
            else:
                kinds = ["product", "scaled", "difference"][: p - 1] + ["delay"] * max(0, p - 4)
            wide = len(n[0]) + len(factor) + 1  # a product, before its shift
            stages = []
            for s in range(p - 1):
                width = wide if kinds[s] in ("product", "coarse") else len(d[0]) + 2
                sn = Signal(lanes_of(st, lanes), name=f"loop_n_{s}")
                sd = Signal(d.shape(), name=f"loop_d_{s}")
                sv = [Signal(signed(width), name=f"loop_v_{s}_{k}") for k in range(lanes)]
                sk = [Signal(name=f"loop_sticky_{s}_{k}") for k in range(lanes)]
                stages.append((sn, sd, sv, sk))
            with m.If(advance):
                sn, sd, sv, _ = stages[0]
                m.d.sync += [sn.eq(n), sd.eq(d)]
                m.d.sync += [sv[k].eq(v) for k, v in enumerate(al.product(n, coef))]
                for s in range(1, p - 1):
                    (an, ad, av, ak), (bn, bd, bv, bk) = stages[s - 1], stages[s]
                    if kinds[s] == "scaled":
                        new = al.scale_products(av, coef)
                    elif kinds[s] == "coarse":
                        coarse = al.coarse_products(av, coef)
                        new = [t for t, _ in coarse]
                        m.d.sync += [bk[k].eq(sticky) for k, (_, sticky) in enumerate(coarse)]
                    elif kinds[s] == "fine":
                        new = al.fine_products(list(zip(av, ak, strict=True)), coef)
                    elif kinds[s] == "difference":
                        new = al.difference(ad, av)
                    else:
                        new = av
                    m.d.sync += [bn.eq(an), bd.eq(ad)] + [bv[k].eq(new[k]) for k in range(lanes)]
            ln, ld, lv, _ = stages[-1]
            held = [k for k in kinds if k != "delay"][-1]  # what the last register holds
            if held == "product":
                nxt_n, nxt_d = al.combine(ln, ld, lv, coef)
            elif held in ("scaled", "fine"):
                nxt_n, nxt_d = al.advance(ln, al.difference(ld, lv))
            else:
                nxt_n, nxt_d = al.advance(ln, lv)

        with m.If(advance):
            # emit step t into the output pipeline
            m.d.sync += valid[0].eq(busy & (t >= cur.hidden))
            m.d.sync += [
                out[0].tri.eq(cur.tri),
                out[0].y.eq(cur.y),
                out[0].x.eq(cur.x + t),
            ]
            for k in range(lanes):
                if cfg.method.interpolation is Interpolation.PHONG:  # normalised after
                    m.d.sync += out[0].lanes[k].eq(n[k])
                else:
                    m.d.sync += out[0].lanes[k].eq(
                        fit(shift_round(n[k], f.guard_bits, rnd), f.normal, Overflow.SATURATE))
            for a in range(1, lat):
                m.d.sync += [valid[a].eq(valid[a - 1]), out[a].eq(out[a - 1])]

            with m.If(take & self.i.valid):
                m.d.sync += [cur.eq(self.i.payload), busy.eq(1), t.eq(0),
                             n.eq(self.i.payload.init[0])]
            with m.Elif(busy & ~last):
                m.d.sync += t.eq(t + 1)
                with m.Switch(t + 1):
                    for j in range(1, 2 * p):
                        with m.Case(j):
                            m.d.sync += n.eq(cur.init[j])
                            if j >= p:
                                m.d.sync += d.eq(cur.phase[j - p])
                    with m.Default():
                        m.d.sync += [n[k].eq(nxt_n[k]) for k in range(lanes)]
                        m.d.sync += [d[k].eq(nxt_d[k]) for k in range(lanes)]
            with m.Elif(last):
                m.d.sync += busy.eq(0)
        return m
