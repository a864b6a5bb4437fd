"""The arithmetic of arc setup in logic: :class:`arcshade.model.golden.FixedArith`
for one arc at a time.

:class:`ArcLogic` builds, into a module, the combinational logic of each
golden-model operation of the same name (chords, coefficients, the arc start
series, the prologue chain of the recurrence). Lane vectors are lists of
three Amaranth values in the state format.
"""

from __future__ import annotations

from amaranth.hdl import Cat, Const, Module, Mux, Value, signed, unsigned
from arcshade.model.config import Form, PipelineConfig, SetupFormula

from .fixed import (
    add_shift_round,
    node,
    shift_round,
    shift_round_coarse,
    shift_round_fine,
    shift_round_last,
    shift_round_middle,
)
from .records import LANES, SHIFT_BITS, diff_format
from .scaled import SValue, clamp

__all__ = ["ArcLogic", "LANE_HEADROOM", "dsp_chunks", "tiled_product"]

#: integer bits that lane words carry above their format: normals, tangents
#: and differences are at most 2 in magnitude (a few LSB more after rounding),
#: so words of the format's width plus these bits hold every value exactly
#: and the intermediate products stay narrow
LANE_HEADROOM = 2

#: the bits of an unsigned chunk that a MULT18X18D's 18-bit signed operand holds
DSP_CHUNK_BITS = 17


def dsp_chunks(v) -> list:
    """``v`` as ``(chunk, offset)`` pairs, ``v == sum(chunk << offset)``,
    each chunk an 18-bit signed multiplier operand: unsigned 17-bit chunks
    from the bottom, and the rest, of ``v``'s own signedness, on top."""
    v = Value.cast(v)
    signed_top = v.shape().signed
    out, offset = [], 0
    while len(v) - offset > DSP_CHUNK_BITS + signed_top:
        out.append((v[offset : offset + DSP_CHUNK_BITS], offset))
        offset += DSP_CHUNK_BITS
    top = v[offset:]
    out.append((top.as_signed() if signed_top else top, offset))
    return out


def tiled_product(m: Module, a, b) -> Value:
    """``a * b`` as a node per pair of :func:`dsp_chunks` (one MULT18X18D
    each, as yosys would split it) and a node that sums them."""
    a, b = Value.cast(a), Value.cast(b)
    tiles = [node(m, x * y) << (ox + oy) for x, ox in dsp_chunks(a) for y, oy in dsp_chunks(b)]
    return node(m, sum(tiles), signed(len(a) + len(b)) if a.shape().signed or b.shape().signed
                else unsigned(len(a) + len(b)))


class ArcLogic:
    """Builder of arc arithmetic for ``cfg`` into module ``m``."""

    def __init__(self, m: Module, cfg: PipelineConfig):
        f = cfg.formats
        self.m = m
        self.cfg = cfg
        self.fs = f.state_frac
        self.bits = f.coef_bits
        self.p = f.offset_frac
        self.g = f.diff_guard_bits
        self.rnd = f.rounding
        self.form = cfg.method.form
        self.setup = cfg.method.setup
        self.lookahead = cfg.method.lookahead
        st = f.state
        self.c6 = int(st.quantise(1.0 / 6.0))
        self.c45 = int(st.quantise(2.0 / 45.0))
        self.lane_shape = signed(st.width + LANE_HEADROOM)
        self.diff_shape = signed(diff_format(cfg).width + LANE_HEADROOM)

    # -- words ---------------------------------------------------------------
    def node(self, expr, name=None):
        return node(self.m, expr, name=name)

    def lane(self, expr, name=None):
        """A state-format lane value (normal, tangent, first difference)."""
        return node(self.m, expr, self.lane_shape, name=name)

    def dlane(self, expr, name=None):
        """A difference-form ``D`` lane value, with its guard bits."""
        return node(self.m, expr, self.diff_shape, name=name)

    def sr(self, v, shift):
        """``shift_round`` of ``v`` (made a signal first), as a signal."""
        return self.node(shift_round(self.node(v), shift, self.rnd))

    def mul(self, a, b):
        return self.sr(a * b, self.fs)

    def dot(self, a, b):
        return self.lane(shift_round(self.node(sum(a[k] * b[k] for k in range(LANES))),
                                     self.fs, self.rnd))

    def project(self, v, words):
        """State lanes ``v`` (three) onto constant directions ``words``
        (``(L, 3)`` ints, ``sfix(1, normal_frac)``): per lane three constant
        products, one adder tree, one rounding, as
        :meth:`arcshade.model.golden.FixedArith.project`."""
        nf = self.cfg.formats.normal_frac
        return [self.lane(shift_round(self.node(sum(v[i] * int(w[i]) for i in range(LANES))),
                                      nf, self.rnd)) for w in words]

    def chord_x(self, a, b):
        d = [self.lane(b[k] - a[k]) for k in range(LANES)]
        return self.sr(sum(v * v for v in d), self.fs + 1)

    def scaled(self, v, scale) -> SValue:
        return SValue.from_int(self.m, v, scale, self.bits)

    # -- lengths -------------------------------------------------------------
    def short_offset(self, d, inv: SValue):
        # an offset below one step, in offset_frac bits (a short arc's offset
        # over its length is below one too)
        return node(self.m, Mux(inv.is_above_one(), inv.scale_fixed(d, self.rnd, self.m), d),
                    signed(self.p + 3))

    # -- coefficients -------------------------------------------------------
    def arc_coefficient(self, x, inv_len: SValue) -> SValue:
        if self.setup is SetupFormula.CORRECTED:
            t = self.node(self.mul(x, self.c45) + self.c6)
            t = self.node(self.mul(x, t) + (1 << self.fs))
            x = self.mul(x, t)
        k = self.scaled(x, -self.fs).mul(self.m, inv_len).mul(self.m, inv_len)
        return k.times_pow2(1)

    def sin2(self, k: SValue) -> SValue:
        return k.mul(self.m, k.one_minus_quarter(self.m))

    def recurrence_coefficients(self, k: SValue):
        """``(c1, cp)``: Scaled ``k`` and ``k_p`` (difference form) or the
        fixed ``2 cos phi`` and ``2 cos(p phi)`` (direct form)."""
        kp = k
        for _ in range(self.lookahead.bit_length() - 1):
            kp = self.sin2(kp).times_pow2(2)
        if self.form is Form.DIRECT:
            two = 2 << self.fs
            w = self.fs + 5  # k <= 4 (a chord of at most 2, steps of at least 1)
            return (self.node(two - k.to_fixed(self.fs, self.rnd, w)),
                    self.node(two - kp.to_fixed(self.fs, self.rnd, w)))
        return k, kp

    def prepare(self, coef):
        """A loop coefficient as the recurrence consumes it: ``{"mant",
        "shift"}`` (shift including the difference's guard bits) or
        ``{"c2"}``."""
        if self.form is Form.DIRECT:
            return {"c2": coef}
        shift = self.node(clamp(-coef.exp - self.g, 0, 62)[:SHIFT_BITS])
        return {"mant": coef.mant, "shift": shift}

    # -- straight lines (the baselines) ------------------------------------
    def no_coefficient(self) -> SValue:
        """``k = 0``: the recurrence's multiply by it folds away."""
        return SValue.const(0, 0, self.bits)

    def linear_start(self, na, nb, d, inv: SValue):
        """``(N0, D1)`` of straight lines, as
        :meth:`arcshade.model.golden.FixedArith.linear_start`."""
        step = [self.lane(inv.scale_fixed(self.lane(nb[i] - na[i]), self.rnd, self.m))
                for i in range(len(na))]
        d = Value.cast(d)
        return [self.lane(na[i] + self.sr(d * step[i], self.p)) for i in range(len(na))], step

    # -- arc start -----------------------------------------------------------
    def arc_start(self, na, nb, d, k: SValue, c=None):
        """``(N0, D1)`` lane vectors of the arc from ``na`` towards ``nb``."""
        m, fs, p, rnd = self.m, self.fs, self.p, self.rnd
        if c is None:
            c = self.dot(na, nb)
        tang = [self.lane(nb[i] - self.sr(c * na[i], fs)) for i in range(LANES)]
        tt = self.node(sum(v * v for v in tang))
        inv_t = self.scaled(tt, -2 * fs).recip(m).sqrt(m)
        a = self.sin2(k).sqrt(m).mul(m, inv_t)
        ts = [self.lane(a.scale_fixed(tang[i], rnd, m)) for i in range(LANES)]
        one_p = 1 << p
        d = Value.cast(d)
        g0 = self.scaled(d * d, -2 * p).mul(m, k).times_pow2(-1)
        g1 = self.scaled(2 * d + one_p, -p).mul(m, k).times_pow2(-1)
        g2 = self.scaled(d * (d + one_p), -2 * p).mul(m, k).times_pow2(-1)
        n0 = [self.lane(na[i] - self.lane(g0.scale_fixed(na[i], rnd, m)) + self.sr(d * ts[i], p))
              for i in range(LANES)]
        d1 = [self.lane(ts[i] - self.lane(g2.scale_fixed(ts[i], rnd, m))
                        - self.lane(g1.scale_fixed(na[i], rnd, m)))
              for i in range(LANES)]
        return n0, d1

    # -- the recurrence's first values -------------------------------------
    def product(self, n, coef):
        """The loop's multiply, per lane: ``N * mant`` (or ``N * 2c``). The
        baselines' ``k`` is zero, so theirs is a constant: no multiplier."""
        if self.cfg.method.linear:
            if self.form is Form.DIRECT:  # 2c = 2: the product is N 2**(Fs + 1)
                return [self.node(Value.cast(n[i]) << (self.fs + 1)) for i in range(len(n))]
            return [Const(0) for _ in n]
        factor = self.loop_factor(coef)
        return [self.node(n[i] * factor) for i in range(len(n))]

    def loop_factor(self, coef):
        """What the loop multiplies each lane by: ``2c`` (direct form) or
        ``k``'s mantissa (``coef`` as from :meth:`prepare`)."""
        return coef["c2"] if self.form is Form.DIRECT else coef["mant"]

    def partial_products(self, n, coef):
        """:meth:`product` in two pipeline stages: the first, per lane, its
        partial products packed in one word. Each multiplies a chunk of the
        lane by a chunk of the factor, both 18-bit signed operands (unsigned
        chunks of 17 bits, the top chunk of its word's own signedness), so
        each is one MULT18X18D and the adders joining them get a cycle of
        their own (:meth:`sum_partials`). Returns ``(words, layout)``: the
        packed words, and per lane the ``(shape, offset)`` of its terms."""
        words, layout = [], []
        for i in range(len(n)):
            terms = self._terms(n[i], coef)
            words.append(Cat(*(v for v, _ in terms)))
            layout.append([(Value.cast(v).shape(), offset) for v, offset in terms])
        return words, layout

    def sum_partials(self, words, layout):
        """...and the second, the products from the packed words (``layout``
        as :meth:`partial_products` gave it)."""
        out = []
        for word, terms in zip(words, layout, strict=True):
            at, total = 0, Const(0)
            for shape, offset in terms:
                term = word[at : at + shape.width]
                total = total + ((term.as_signed() if shape.signed else term) << offset)
                at += shape.width
            out.append(self.node(total))
        return out

    def _terms(self, lane, coef):
        """``(partial product, offset)`` of one lane: their sum, each shifted
        left by its offset, is the lane's :meth:`product`."""
        if self.cfg.method.linear:  # a constant factor: no multiplier to split
            return [(self.product([lane], coef)[0], 0)]
        terms = []
        for b, ob in dsp_chunks(self.loop_factor(coef)):
            if len(b) == 1 and not b.shape().signed:
                # a one-bit chunk (an 18-bit mantissa's top) selects the whole
                # lane: one term, and no two-bit product for a multiplier
                terms.append((Mux(b, lane, 0), ob))
            else:
                terms += [(a * b, oa + ob) for a, oa in dsp_chunks(lane)]
        return terms

    def scale_products(self, prods, coef):
        """The products brought to the lanes' scale: ``N * mant`` rounded by
        the coefficient's shift (a barrel shifter), or ``N * 2c`` by the state
        fraction. The first part of :meth:`combine`, on its own so that a
        pipeline can register it."""
        shift = self.fs if self.form is Form.DIRECT else coef["shift"]
        return [self.sr(prods[i], shift) for i in range(len(prods))]

    def coarse_products(self, prods, coef):
        """:meth:`scale_products` in two pipeline stages (difference form):
        the first, per lane ``(word, sticky)``..."""
        return [shift_round_coarse(self.node(v), coef["shift"]) for v in prods]

    def fine_products(self, coarse, coef):
        """...and the second, the products at the lanes' scale."""
        return [self.node(shift_round_fine(t, sticky, coef["shift"], self.rnd))
                for t, sticky in coarse]

    def middle_products(self, coarse, coef):
        """:meth:`fine_products` in two pipeline stages: the first, per lane
        ``(word, low)``..."""
        return [shift_round_middle(t, sticky, coef["shift"], self.rnd) for t, sticky in coarse]

    def rounded_products(self, middle, coef):
        """...and the second, the products at the lanes' scale."""
        return [self.node(shift_round_last(t, low, coef["shift"], self.rnd))
                for t, low in middle]

    def difference(self, d, scaled):
        """The new difference ``D' = D - k N`` (difference form; the direct
        form's ``2c N - N(t-1)``)."""
        if self.form is Form.DIRECT:
            return [self.lane(scaled[i] - d[i]) for i in range(len(d))]
        return [self.dlane(d[i] - scaled[i]) for i in range(len(d))]

    def advance(self, n, nd, one_adder: bool = False):
        """``(N', D')`` from ``N`` and the new difference (direct: ``D`` is
        ``N(t-1)``). With ``one_adder`` the difference form's rounding and
        update are one adder where the rounding allows
        (:func:`~arcshade.hdl.fixed.add_shift_round`): the same words."""
        if self.form is Form.DIRECT:
            return nd, list(n)
        if one_adder:
            return [self.lane(add_shift_round(n[i], self.node(nd[i]), self.g, self.rnd))
                    for i in range(len(n))], nd
        return [self.lane(n[i] + self.sr(nd[i], self.g)) for i in range(len(n))], nd

    def combine(self, n, d, prods, coef):
        """The rest of one step, from the products: ``(N', D')``
        (difference: ``D`` in its guarded format; direct: ``D`` is
        ``N(t-1)``)."""
        return self.advance(n, self.difference(d, self.scale_products(prods, coef)))

    def step(self, n, d, coef):
        """One step of the recurrence on lanes (``coef`` as from
        :meth:`prepare`, or a view with the same fields)."""
        return self.combine(n, d, self.product(n, coef), coef)

    def widen(self, v):
        return self.dlane(v << self.g) if self.form is Form.DIFFERENCE else v

    def prologue(self, n0, d1, c1):
        """``N(0) .. N(2p-1)`` by the one-step recurrence, and each phase's
        starting second word (difference ``N(p+j) - N(j)`` or ``N(j)``)."""
        p = self.lookahead
        coef = self.prepare(c1)
        first = [list(n0)]
        n = [self.lane(n0[i] + d1[i]) for i in range(len(n0))]
        d = [self.widen(d1[i]) if self.form is Form.DIFFERENCE else n0[i] for i in range(len(n0))]
        for t in range(1, 2 * p):
            first.append(n)
            if t < 2 * p - 1:
                n, d = self.step(n, d, coef)
        phase = []
        for j in range(p):
            if self.form is Form.DIFFERENCE:
                phase.append([self.widen(self.lane(first[p + j][i] - first[j][i]))
                              for i in range(len(n0))])
            else:
                phase.append(first[j])
        return first, phase

