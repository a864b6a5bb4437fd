"""The normalisation unit of the classic Phong baseline: a linearly
interpolated normal in, the unit normal out."""

from __future__ import annotations

from amaranth.hdl import Module, Signal, signed, unsigned
from amaranth.lib import memory, stream, wiring
from amaranth.lib.wiring import In, Out
from arcshade.model.config import Interpolation, PipelineConfig
from arcshade.model.fixed import Overflow
from arcshade.model.normalise import NEWTON_STAGES, rsqrt_plan, rsqrt_table

from .fixed import fit, shift_round
from .pixel_stages import pixel_stages
from .records import LANES, lane_pixel_layout, output_lane_layout

__all__ = ["NormaliseUnit"]


class NormaliseUnit(wiring.Component):
    """Divides each pixel's normal by its length, word for word as
    :func:`arcshade.model.normalise.normalise_words`, one pixel per clock.

    Stages (``3 + 3 newton_steps``, :func:`~arcshade.model.normalise.rsqrt_plan`):

    1. ``s = |N|**2`` (three squares, one rounding);
    2. the seed ``1/sqrt(s)`` from a table in a block RAM (its read is the
       stage's register);
    3. per Newton step three stages, one product each: ``y**2``, ``s y**2``
       and ``y (3 - s y**2) / 2``;
    4. ``N y``, rounded to the normal format and saturated.

    Every stage holds while the output is full and not ready.

    Parameters
    ----------
    cfg : PipelineConfig with ``method.interpolation = "phong"``

    Members
    -------
    i : ``In(stream.Signature(lane_pixel_layout(cfg)))`` -- state words
    o : ``Out(stream.Signature(output_lane_layout(cfg)))`` -- unit normals
    """

    def __init__(self, cfg: PipelineConfig):
        if cfg.method.interpolation is not Interpolation.PHONG:
            raise ValueError("only the Phong baseline normalises")
        self.cfg = cfg
        super().__init__({
            "i": In(stream.Signature(lane_pixel_layout(cfg))),
            "o": Out(stream.Signature(output_lane_layout(cfg))),
        })

    def elaborate(self, platform):
        m = Module()
        f = self.cfg.formats
        fs, rnd = f.state_frac, f.rounding
        plan = rsqrt_plan(f.normal_frac, fs)
        t = plan.table_bits
        stages = plan.stages
        square = unsigned(fs + 4)  # three squares of words below 2: exact at any input
        seed = unsigned(fs + 2)  # 1/sqrt(s) <= 2

        advance, record = pixel_stages(m, self.i, self.o, stages)
        s_len = [Signal(square, name=f"s_{s}") for s in range(stages)]
        y = [Signal(seed, name=f"y_{s}") for s in range(stages)]
        prod = [Signal(unsigned(fs + 4), name=f"p_{s}") for s in range(stages)]
        out = [Signal(signed(f.normal.width), name=f"n_{k}") for k in range(LANES)]

        m.submodules.table = table = memory.Memory(shape=seed, depth=1 << t,
                                                   init=rsqrt_table(t, fs).tolist())
        rd = table.read_port(domain="sync")

        m.d.comb += [
            rd.en.eq(advance),
            rd.addr.eq(s_len[0] >> (fs - t + 1)),
        ]
        m.d.comb += [self.o.payload.lanes[k].eq(out[k]) for k in range(LANES)]
        # an index past the table (s >= 2) reads its last entry
        with m.If((s_len[0] >> (fs + 1)) != 0):
            m.d.comb += rd.addr.eq((1 << t) - 1)
        m.d.comb += y[1].eq(rd.data)

        with m.If(advance):
            m.d.sync += [s_len[s].eq(s_len[s - 1]) for s in range(1, stages)]
            n = [self.i.payload.lanes[k].as_signed() for k in range(LANES)]
            m.d.sync += s_len[0].eq(shift_round(sum(v * v for v in n), fs, rnd))
            three = 3 << fs
            for j in range(plan.newton_steps):
                # one product per stage: y**2, then s y**2, then y (3 - s y**2) / 2
                a = 1 + NEWTON_STAGES * j
                m.d.sync += [y[a + 1].eq(y[a]), y[a + 2].eq(y[a + 1])]
                m.d.sync += prod[a + 1].eq(shift_round(y[a] * y[a], fs, rnd))
                m.d.sync += prod[a + 2].eq(shift_round(s_len[a + 1] * prod[a + 1], fs, rnd))
                m.d.sync += y[a + 3].eq(shift_round(y[a + 2] * (three - prod[a + 2]), fs + 1,
                                                    rnd))
            last = stages - 2
            lanes = record[last].lanes
            for k in range(LANES):
                v = shift_round(lanes[k].as_signed() * y[last], fs, rnd)
                m.d.sync += out[k].eq(fit(shift_round(v, f.guard_bits, rnd), f.normal,
                                          Overflow.SATURATE))
        return m
