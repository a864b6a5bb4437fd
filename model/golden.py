"""The bit-accurate golden model: the pipeline in the RTL's integers.

:class:`FixedArith` gives :func:`~arcshade.model.pipeline.interpolate` the
integer arithmetic of each stage, word for word as the RTL computes it (the
stage list and the word formats are in ``docs/design.md``). :func:`golden`
runs a frame through it and returns the pipeline's raw output words.

Words (``Fs = state_frac``, ``Fn = normal_frac``, ``P = offset_frac``):

* normals, edge and span state, cosines: signed, ``Fs`` fraction bits;
* ``k``, ``sin phi``, reciprocals: :class:`~arcshade.model.fixed.Scaled` with
  ``coef_bits`` mantissas;
* offsets ``d`` and span lengths: unsigned, ``P`` fraction bits;
* output normals: ``sfix(1, Fn)``, the state rounded by ``guard_bits`` and
  saturated;
* dot-product lanes (:mod:`arcshade.model.effects`): a span's first normal
  and step projected onto each lane's direction (``sfix(1, Fn)`` words),
  three exact products and one rounding to ``Fs``; then stepped and output
  like a normal component;
* intensities: the shading unit of :func:`arcshade.model.effects.shade_words`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import (
    OFFSET_RECIP_BITS,
    Form,
    Interpolation,
    Method,
    PipelineConfig,
    SetupFormula,
)
from .effects import Effects, LaneMode, shade_words
from .fixed import Overflow, Scaled, shift_round
from .geometry import Frame
from .normalise import normalise_words
from .pipeline import Interpolated, interpolate
from .recurrence import FixedOps

__all__ = ["FixedArith", "GoldenResult", "golden", "quantise_normals"]


def quantise_normals(normals, cfg: PipelineConfig) -> np.ndarray:
    """Float unit normals to the input words ``sfix(1, normal_frac)`` of a
    triangle record (the front end's only rounding of a normal)."""
    f = cfg.formats
    return f.normal.quantise(normals, f.rounding, Overflow.SATURATE)


class FixedArith:
    """Integer arithmetic for :func:`~arcshade.model.pipeline.interpolate`."""

    def __init__(self, cfg: PipelineConfig):
        f = cfg.formats
        self.cfg = cfg
        self.fs = f.state_frac
        self.bits = f.coef_bits
        self.p = f.offset_frac
        self.rnd = f.rounding
        self.one_s = np.int64(1) << self.fs
        self.ops = FixedOps(self.fs, self.rnd, f.diff_guard_bits)
        # the corrected setup polynomial's constants, in the state format
        self.c6 = f.state.quantise(1.0 / 6.0)
        self.c45 = f.state.quantise(2.0 / 45.0)

    # -- words ---------------------------------------------------------------
    def normals(self, frame: Frame):
        return quantise_normals(frame.normals, self.cfg) << self.cfg.formats.guard_bits

    def mul(self, a, b):
        return shift_round(a * b, self.fs, self.rnd)

    def dot(self, a, b):
        # three exact products, one adder tree, one rounding
        return shift_round(np.einsum("...i,...i->...", a, b), self.fs, self.rnd)

    def chord_x(self, a, b):
        """``1 - cos psi = |b - a|**2 / 2``: three subtractors, squares, one
        adder tree, one rounding (the halving is in the shift)."""
        d = b - a
        return shift_round(np.einsum("...i,...i->...", d, d), self.fs + 1, self.rnd)

    def x_to_float(self, x):
        return x / float(self.one_s)

    def project(self, v, effects: Effects):
        """``(A, 3)`` state words onto the lanes: ``(A, L)``."""
        w = effects.lane_words(self.cfg.formats.normal)
        return shift_round(v @ w.T, self.cfg.formats.normal_frac, self.rnd)

    def scaled(self, v, scale):
        return Scaled.from_int(v, scale, self.bits)

    # -- lengths and offsets ------------------------------------------------
    def edge_inverse_length(self, frame: Frame):
        dy = frame.edge_dy.reshape(-1)
        return self.scaled(np.full(dy.shape, frame.one), 0).div(self.scaled(dy, 0))

    def short_offset(self, d, inv: Scaled):
        """An arc shorter than one step (``inv > 1``) measures its offset in
        units of the whole arc: one multiply."""
        clamped = inv.minimum_one()
        short = (clamped.mant != inv.mant) | (clamped.exp != inv.exp)
        return np.where(short, inv.scale_fixed(d, self.rnd), d)

    @staticmethod
    def clamp_step(inv: Scaled) -> Scaled:
        """...and steps by the whole arc."""
        return inv.minimum_one()

    def edge_start_offset(self, frame: Frame):
        return frame.edge_offset.reshape(-1) << (self.p - frame.subpixel_bits)

    def row_offsets(self, frame: Frame, rows):
        tri = frame.raster.tri[rows]
        one = frame.one

        def offset(g, dy):
            # per-edge reciprocal from the setup divider, one multiply per row
            inv = (np.int64(1) << OFFSET_RECIP_BITS) // (one * np.maximum(dy, 1))
            return (g * inv) >> (OFFSET_RECIP_BITS - self.p)

        d_l = offset(frame.g_left[rows], frame.edge_dy[tri, frame.left[rows]])
        d_r = offset(-frame.g_right[rows], frame.edge_dy[tri, frame.right[rows]])
        return d_l, d_r

    def span_inverse_length(self, frame: Frame, rows, d_l, d_r):
        r = frame.raster
        m = ((r.hi[rows] - 1 - r.lo[rows]) << self.p) + d_l + d_r
        return self.scaled(np.maximum(m, 0), -self.p).recip()

    def longest_scanline(self, frame: Frame, n):
        v = frame.verts
        dy01 = v[:, 1, 1] - v[:, 0, 1]
        dy02 = v[:, 2, 1] - v[:, 0, 1]
        w = self.scaled(dy01, 0).div(self.scaled(dy02, 0))
        w = Scaled(w.mant[:, None], w.exp[:, None], self.bits)
        nc = n[:, 0] + w.scale_fixed(n[:, 2] - n[:, 0], self.rnd)
        # normalise the linear interpolation by the reciprocal square root
        inv_norm = self.scaled(np.einsum("ij,ij->i", nc, nc), -2 * self.fs).recip().sqrt()
        nc = Scaled(inv_norm.mant[:, None], inv_norm.exp[:, None], self.bits).scale_fixed(
            nc, self.rnd)
        cross = np.abs((v[:, 1, 0] - v[:, 0, 0]) * dy02 - dy01 * (v[:, 2, 0] - v[:, 0, 0]))
        inv_m = self.scaled(frame.one * dy02, 0).div(self.scaled(cross, 0))
        return self.chord_x(n[:, 1], nc), inv_m

    # -- coefficients -------------------------------------------------------
    def arc_coefficient(self, x, inv_len, method: Method):
        """``k`` (a Scaled word) of arcs of ``x = 1 - cos psi`` (state
        format) and ``1/length`` steps."""
        if method.setup is SetupFormula.CORRECTED:
            # x + x^2/6 + 2x^3/45 by Horner: x (1 + x (1/6 + x 2/45))
            t = self.mul(x, self.c45) + self.c6
            t = self.mul(x, t) + self.one_s
            x = self.mul(x, t)
        return self.scaled(x, -self.fs).mul(inv_len).mul(inv_len).times_pow2(1)

    @staticmethod
    def sin2(k: Scaled) -> Scaled:
        """``sin(phi)**2 = k (1 - k/4)``."""
        return k.mul(k.one_minus_quarter())

    def recurrence_coefficients(self, k: Scaled, method: Method):
        kp = k
        for _ in range(int(np.log2(method.lookahead))):
            kp = self.sin2(kp).times_pow2(2)  # k_2p = 4 sin(phi)^2
        if method.form is Form.DIRECT:
            two = np.int64(2) << self.fs
            return two - k.to_fixed(self.fs, self.rnd), two - kp.to_fixed(self.fs, self.rnd)
        return k, kp

    # -- arc start -----------------------------------------------------------
    def no_coefficient(self, count: int) -> Scaled:
        """``k = 0`` for ``count`` straight lines (the baselines)."""
        zero = np.zeros(count, dtype=np.int64)
        return Scaled(zero, zero, self.bits)

    def linear_start(self, na, nb, d, inv: Scaled):
        """First value and step of straight lines from ``na`` to ``nb``,
        ``d`` steps past ``na``, ``inv`` the reciprocal of their length:
        ``(nb - na) inv`` (one multiply per lane) and ``na + d step``."""
        step = Scaled(inv.mant[:, None], inv.exp[:, None], self.bits).scale_fixed(nb - na,
                                                                                 self.rnd)
        return na + shift_round(d[:, None] * step, self.p, self.rnd), step

    def arc_start(self, na, nb, d, k: Scaled, method: Method, c=None):
        rnd, fs, p = self.rnd, self.fs, self.p
        if c is None:
            c = self.dot(na, nb)
        tang = nb - shift_round(c[:, None] * na, fs, rnd)
        # sin(phi) / |T| by the reciprocal and square-root units
        inv_t = self.scaled(np.einsum("ij,ij->i", tang, tang), -2 * fs).recip().sqrt()
        a = self.sin2(k).sqrt().mul(inv_t)
        ts = Scaled(a.mant[:, None], a.exp[:, None], self.bits).scale_fixed(tang, rnd)
        one_p = np.int64(1) << p
        g0 = self.scaled(d * d, -2 * p).mul(k).times_pow2(-1)  # d^2 k / 2
        g1 = self.scaled(2 * d + one_p, -p).mul(k).times_pow2(-1)  # (2d + 1) k / 2
        g2 = self.scaled(d * (d + one_p), -2 * p).mul(k).times_pow2(-1)  # d (d + 1) k / 2

        def col(s):
            return Scaled(s.mant[:, None], s.exp[:, None], self.bits)

        n0 = na - col(g0).scale_fixed(na, rnd) + shift_round(d[:, None] * ts, p, rnd)
        d1 = ts - col(g2).scale_fixed(ts, rnd) - col(g1).scale_fixed(na, rnd)
        return n0, d1


@dataclass(frozen=True)
class GoldenResult:
    """The golden model's output for a frame.

    raw : (P, L) int64 output words ``sfix(1, normal_frac)``, stream order:
        the normal's three components, or the effects' dot-product lanes
    state : (P, L) int64 the span state (normalised, for the Phong baseline)
        before output rounding (``state_frac``)
    saturated : number of output words that saturated
    interp : the :class:`~arcshade.model.pipeline.Interpolated` record
    intensity : (P,) int64 the shading unit's 8-bit output, or ``None``
        when the configuration's effects do not shade
    """

    raw: np.ndarray
    state: np.ndarray
    saturated: int
    interp: Interpolated
    intensity: np.ndarray | None = None

    def normals(self, cfg: PipelineConfig) -> np.ndarray:
        if cfg.effects.lanes is not LaneMode.NORMAL:
            raise ValueError("a run of dot-product lanes has no normals")
        return cfg.formats.normal.to_float(self.raw)


def golden(frame: Frame, cfg: PipelineConfig) -> GoldenResult:
    """Run a frame through the bit-accurate pipeline, with the lanes and
    shading units of ``cfg.effects``."""
    fx = cfg.effects
    lanes = fx if cfg.projects_lanes else None
    res = interpolate(frame, cfg.method, FixedArith(cfg), lanes)
    f = cfg.formats
    values = res.values
    if cfg.method.interpolation is Interpolation.PHONG:
        values = normalise_words(values, f.normal_frac, f.state_frac, f.rounding)
    rounded = shift_round(values, f.guard_bits, f.rounding)
    sat = int(np.count_nonzero(f.normal.overflows(rounded)))
    raw = f.normal.fit(rounded, Overflow.SATURATE)
    intensity = shade_words(raw, fx, f.normal_frac, f.rounding) if fx.shade else None
    return GoldenResult(raw, values, sat, res, intensity)
