"""The span unit: one normal per clock along a row, by the arc recurrence."""

from __future__ import annotations

from amaranth.hdl import Module, Mux, Signal, signed, unsigned
from amaranth.lib import data, stream, wiring
from amaranth.lib.wiring import In, Out
from arcshade.model.config import ConfigError, Form, Interpolation, PipelineConfig
from arcshade.model.fixed import Overflow

from .arc import ArcLogic
from .fixed import ShiftAmount, fit, shift_round
from .records import (
    PIXEL_BITS,
    SHIFT_BITS,
    lane_pixel_layout,
    lanes_of,
    span_lanes,
    span_start_layout,
    state_format,
)

__all__ = ["SpanRecurrence", "REGISTERED_CONTROL_FROM", "PARTIAL_PRODUCTS_FROM"]

#: the lookahead from which the unit's control is registered a step ahead:
#: whether a step is a span's last, and which steps load prologue values
#: (from shift registers, :meth:`SpanRecurrence._shifted_prologue`), the
#: shift's decoded amount, and the hold on backpressure (a skid register).
#: From 4 on, the loop is split into stages short enough that the control's
#: decoding and fan-out come next (at 8 the step counter's 2p-way prologue
#: load was the unit's longest path); below, the loop is far longer, and
#: the control keeps its plain form (and the netlist that every figure at
#: lookahead 1 and 2 was measured on)
REGISTERED_CONTROL_FROM = 4
#: the lookahead from which the loop's multiply takes two stages, partial
#: products and their sum (:meth:`ArcLogic.partial_products`): from 8 on
#: the loop has registers to spare
PARTIAL_PRODUCTS_FROM = 8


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
    ``o.ready`` is low the whole unit holds. From lookahead
    ``REGISTERED_CONTROL_FROM`` on it holds on a register, from the cycle
    after a pixel was refused, which then waits in a skid register in front
    of ``o``: no enable of the unit then depends on ``o.ready`` in the same
    cycle, and with ``o.ready`` high the timing is the same.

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

        registered = p >= REGISTERED_CONTROL_FROM

        # -- output pipeline: `lat` stages; everything holds when it is full
        valid = [Signal(name=f"out_valid_{k}") for k in range(lat)]
        out = [Signal(pix, name=f"out_{k}") for k in range(lat)]
        advance = Signal()
        if registered:
            # the pixel leaving the last stage while o.ready is low waits in
            # the skid register, and the unit holds while it does
            skid = Signal(pix)
            skid_valid = Signal()
            m.d.comb += [
                advance.eq(~skid_valid),
                self.o.valid.eq(skid_valid | valid[-1]),
                self.o.payload.eq(Mux(skid_valid, skid, out[-1])),
            ]
            with m.If(skid_valid):
                with m.If(self.o.ready):
                    m.d.sync += skid_valid.eq(0)
            with m.Else():
                m.d.sync += [skid.eq(out[-1]), skid_valid.eq(valid[-1] & ~self.o.ready)]
        else:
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
        if registered:
            free = Signal(init=1)  # ~busy | last, kept in a register of its own
        else:
            free = ~busy | last
            m.d.comb += last.eq(busy & (t == cur.steps - 1))
        m.d.comb += [
            take.eq(advance & free),
            self.i.ready.eq(take),
        ]

        # -- the loop: n, d hold step t (d: the phase's difference, or N(t-p))
        n = Signal(lanes_of(st, lanes))
        d = Signal(start_layout["phase"].shape.elem_shape)
        coef = cur.coef
        if registered and cfg.method.form is Form.DIFFERENCE:
            # the shift's decoded amount, formed when the span is taken: the
            # staged shifts' multiplexers then start from registers
            amount = ShiftAmount(Signal(SHIFT_BITS, name="shift_minus_one"),
                                 Signal(name="shift_zero"))
            taken = ShiftAmount.of(self.i.payload.coef.shift)
            with m.If(take & self.i.valid):
                m.d.sync += [amount.minus_one.eq(taken.minus_one), amount.zero.eq(taken.zero)]
            coef = {"mant": cur.coef.mant, "shift": amount}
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
            # From PARTIAL_PRODUCTS_FROM on, a register before the products
            # holds the multipliers' partial products (the adders joining
            # them get a cycle of their own); the difference form's fine
            # shift becomes a middle shift and a rounding stage, and its new
            # difference gets a register. The rest are plain delays. The
            # words are the same at every stage.
            factor = al.loop_factor(coef)
            split = p >= PARTIAL_PRODUCTS_FROM
            if cfg.method.form is Form.DIFFERENCE and split:
                kinds = ["partial", "product", "coarse", "middle", "rounded", "difference"]
            elif cfg.method.form is Form.DIFFERENCE and p >= 4:
                kinds = ["product", "coarse", "fine"]
            elif split:
                kinds = ["partial", "product", "scaled", "difference"]
            else:
                kinds = ["product", "scaled", "difference"][: p - 1]
            kinds += ["delay"] * (p - 1 - len(kinds))
            wide = len(n[0]) + len(factor) + 1  # a product, before its shift
            if split:
                partials, partial_layout = al.partial_products(n, coef)
            partial_bits = len(partials[0]) if split else 0
            stages = []
            for s in range(p - 1):
                width = {"partial": partial_bits, "product": wide, "coarse": wide,
                         "middle": wide}.get(kinds[s], len(d[0]) + 2)
                sn = Signal(lanes_of(st, lanes), name=f"loop_n_{s}")
                sd = Signal(d.shape(), name=f"loop_d_{s}")
                sv = [Signal(signed(width), name=f"loop_v_{s}_{k}") for k in range(lanes)]
                sk = [Signal(name=f"loop_sticky_{s}_{k}") for k in range(lanes)]
                stages.append((sn, sd, sv, sk))
            with m.If(advance):
                sn, sd, sv, _ = stages[0]
                m.d.sync += [sn.eq(n), sd.eq(d)]
                first = partials if split else al.product(n, coef)
                m.d.sync += [sv[k].eq(v) for k, v in enumerate(first)]
                for s in range(1, p - 1):
                    (an, ad, av, ak), (bn, bd, bv, bk) = stages[s - 1], stages[s]
                    if kinds[s] == "product":
                        new = al.sum_partials(av, partial_layout)
                    elif kinds[s] == "scaled":
                        new = al.scale_products(av, coef)
                    elif kinds[s] == "coarse":
                        coarse = al.coarse_products(av, coef)
                        new = [t for t, _ in coarse]
                        m.d.sync += [bk[k].eq(sticky) for k, (_, sticky) in enumerate(coarse)]
                    elif kinds[s] == "fine":
                        new = al.fine_products(list(zip(av, ak, strict=True)), coef)
                    elif kinds[s] == "middle":
                        middle = al.middle_products(list(zip(av, ak, strict=True)), coef)
                        new = [w for w, _ in middle]
                        m.d.sync += [bk[k].eq(low) for k, (_, low) in enumerate(middle)]
                    elif kinds[s] == "rounded":
                        new = al.rounded_products(list(zip(av, ak, strict=True)), coef)
                    elif kinds[s] == "difference":
                        new = al.difference(ad, av)
                    else:
                        new = av
                    m.d.sync += [bn.eq(an), bd.eq(ad)] + [bv[k].eq(new[k]) for k in range(lanes)]
            ln, ld, lv, _ = stages[-1]
            held = [k for k in kinds if k != "delay"][-1]  # what the last register holds
            if held == "product":
                nxt_n, nxt_d = al.combine(ln, ld, lv, coef)
            elif held in ("scaled", "fine", "rounded"):
                nxt_n, nxt_d = al.advance(ln, al.difference(ld, lv), one_adder=registered)
            else:
                nxt_n, nxt_d = al.advance(ln, lv, one_adder=registered)

        with m.If(advance):
            # emit step t into the output pipeline
            m.d.sync += valid[0].eq(busy & (t >= cur.hidden))
            m.d.sync += [
                out[0].tri.eq(cur.tri),
                out[0].y.eq(cur.y),
                out[0].x.eq(cur.x + t),
            ]
            phong = cfg.method.interpolation is Interpolation.PHONG  # normalised after
            # with the control registered and room in the output pipeline,
            # the state words are rounded to the normal format a stage after
            # they are emitted, so the rounding adder does not follow the loop
            late = registered and lat >= 2 and not phong
            if late:
                words = [Signal.like(n[k], name=f"out_word_{k}") for k in range(lanes)]
                m.d.sync += [w.eq(n[k]) for k, w in enumerate(words)]
            for a in range(1, lat):
                m.d.sync += [valid[a].eq(valid[a - 1]), out[a].eq(out[a - 1])]
            # (with `late`, out[1].lanes is assigned after out[1].eq(out[0])
            # above, which it overrides; out[0].lanes is then unused)
            for k in range(lanes):
                stage, word = (1, words[k]) if late else (0, n[k])
                if not phong:
                    word = fit(shift_round(word, f.guard_bits, rnd), f.normal, Overflow.SATURATE)
                m.d.sync += out[stage].lanes[k].eq(word)

            with m.If(take & self.i.valid):
                m.d.sync += [cur.eq(self.i.payload), busy.eq(1), t.eq(0),
                             n.eq(self.i.payload.init[0])]
                if registered:
                    m.d.sync += [last.eq(self.i.payload.steps == 1),
                                 free.eq(self.i.payload.steps == 1)]
            with m.Elif(busy & ~last):
                m.d.sync += t.eq(t + 1)
                if registered:
                    m.d.sync += [last.eq(t + 2 == cur.steps), free.eq(t + 2 == cur.steps)]
                else:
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
                if registered:
                    m.d.sync += [last.eq(0), free.eq(1)]
            if registered:
                self._shifted_prologue(m, take & self.i.valid, t, n, d, nxt_n, nxt_d)
        return m

    def _shifted_prologue(self, m, load, t, n, d, nxt_n, nxt_d):
        """Steps ``1 .. 2p-1`` take ``n`` (and from step ``p`` on, ``d``) from
        shift registers filled when the span is accepted, under flags
        registered a step ahead: each state bit sees a two-way choice on a
        registered select, not a ``2p``-way one decoded from ``t``.

        Between loads they move in every cycle the unit advances, not only
        in its steps: after a span's last step and while idle, what they,
        ``n`` and ``d`` hold is never used (the next load sets ``n`` and the
        shift registers, and ``d`` is set at step ``p``, before a step reads
        it), so their enables need not wait for the step logic."""
        p = self.cfg.method.lookahead
        payload = self.i.payload
        later_n = Signal(data.ArrayLayout(payload.init.shape().elem_shape, 2 * p - 1))
        later_d = Signal(data.ArrayLayout(payload.phase.shape().elem_shape, p))
        load_n = Signal()  # the next step's n is a prologue value
        load_d = Signal()  # and so is its d
        with m.If(load):
            m.d.sync += [later_n[j].eq(payload.init[j + 1]) for j in range(2 * p - 1)]
            m.d.sync += [later_d[j].eq(payload.phase[j]) for j in range(p)]
            m.d.sync += [load_n.eq(1), load_d.eq(0)]  # step 1 < p takes no phase state
        with m.Else():
            # the flags of step t + 2, formed from t a step before they are used
            m.d.sync += [load_n.eq(t + 2 < 2 * p), load_d.eq((t + 2 >= p) & (t + 2 < 2 * p))]
            m.d.sync += [later_n[j].eq(later_n[j + 1]) for j in range(2 * p - 2)]
            m.d.sync += [n[k].eq(Mux(load_n, later_n[0][k], v)) for k, v in enumerate(nxt_n)]
            with m.If(load_d):
                m.d.sync += [later_d[j].eq(later_d[j + 1]) for j in range(p - 1)]
                m.d.sync += d.eq(later_d[0])
            with m.Elif(~load_n):
                m.d.sync += [d[k].eq(v) for k, v in enumerate(nxt_d)]
