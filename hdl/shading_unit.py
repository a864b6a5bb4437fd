"""The shading unit: a pixel's lanes in, its 8-bit intensity out."""

from __future__ import annotations

from amaranth.hdl import Module, Mux, Signal, unsigned
from amaranth.lib import stream, wiring
from amaranth.lib.wiring import In, Out
from arcshade.model.config import PipelineConfig
from arcshade.model.effects import INTENSITY_BITS, WEIGHT_FRAC, LaneMode
from arcshade.model.fixed import Rounding

from .fixed import shift_round
from .pixel_stages import pixel_stages
from .records import output_lane_layout, pixel_layout

__all__ = ["ShadingUnit"]


class ShadingUnit(wiring.Component):
    """Ambient, Lambert diffuse and Blinn specular terms of
    ``cfg.effects``, word for word as :func:`arcshade.model.effects.shade_words`.

    A pipeline of ``cfg.effects.shade_latency`` stages, one pixel per clock:

    1. each term's factor: the lane that holds ``N.V`` (dot-product lanes),
       or ``N.V`` from the three normal lanes (three constant products, one
       rounding); clamped to ``[0, 1]``;
    2. one stage per bit of the longest exponent: the power by repeated
       squaring (a term's stage multiplies only where its exponent has a set
       bit above its lowest one, and squares only while it has higher bits);
    3. the weighted sum (constant products) and the 8-bit clamp.

    Every stage holds while the output is full and not ready.

    Parameters
    ----------
    cfg : PipelineConfig whose ``effects`` shade

    Members
    -------
    i : ``In(stream.Signature(output_lane_layout(cfg)))``
    o : ``Out(stream.Signature(pixel_layout(cfg)))`` -- the lanes, passed on,
        and ``intensity``
    """

    def __init__(self, cfg: PipelineConfig):
        if not cfg.effects.shade:
            raise ValueError("the configuration's effects do not shade")
        self.cfg = cfg
        super().__init__({
            "i": In(stream.Signature(output_lane_layout(cfg))),
            "o": Out(stream.Signature(pixel_layout(cfg))),
        })

    def elaborate(self, platform):
        m = Module()
        cfg, fx = self.cfg, self.cfg.effects
        nf, rnd = cfg.formats.normal_frac, cfg.formats.rounding
        one = 1 << nf
        factor = unsigned(nf + 1)  # [0, 1] in sfix(1, nf) words, as unsigned
        terms = fx.terms
        stages = fx.shade_latency
        advance, record = pixel_stages(m, self.i, self.o, stages)
        base = [[Signal(factor, name=f"base_{s}_{t}") for t in range(len(terms))]
                for s in range(stages)]
        result = [[Signal(factor, name=f"result_{s}_{t}") for t in range(len(terms))]
                  for s in range(stages)]
        intensity = Signal(unsigned(INTENSITY_BITS))

        m.d.comb += [
            self.o.payload.lanes.eq(record[-1].lanes),
            self.o.payload.intensity.eq(intensity),
        ]

        with m.If(advance):
            # 1. factors
            lanes = self.i.payload.lanes
            words = fx.term_words(cfg.formats.normal).tolist()
            for t in range(len(terms)):
                if fx.lanes is LaneMode.DOTS:
                    dot = lanes[fx.term_lanes[t]].as_signed()
                else:
                    dot = shift_round(sum(lanes[i].as_signed() * int(words[t][i])
                                          for i in range(3)), nf, rnd)
                m.d.sync += base[0][t].eq(Mux(dot < 0, 0, Mux(dot > one, one, dot)))

            # 2. powers: stage 1 + b handles bit b of every exponent
            for b in range(fx.power_bits):
                s = 1 + b
                for t, term in enumerate(terms):
                    e = term.power
                    lowest = (e & -e).bit_length() - 1
                    src_b, src_r = base[s - 1][t], result[s - 1][t]
                    if b == lowest:
                        new_r = src_b
                    elif (e >> b) & 1 and b > lowest:
                        new_r = shift_round(src_r * src_b, nf, rnd)
                    else:
                        new_r = src_r
                    new_b = shift_round(src_b * src_b, nf, rnd) if b + 1 < e.bit_length() \
                        else src_b
                    m.d.sync += [result[s][t].eq(new_r), base[s][t].eq(new_b)]

            # 3. the weighted sum, rounded half up to 8 bits and clamped
            last = stages - 2
            acc = fx.ambient_word(nf)
            for t, w in enumerate(fx.weight_words().tolist()):
                acc = acc + result[last][t] * int(w)
            total = shift_round(acc, nf + WEIGHT_FRAC, Rounding.HALF_UP)
            top = (1 << INTENSITY_BITS) - 1
            m.d.sync += intensity.eq(Mux(total > top, top, total))
        return m
