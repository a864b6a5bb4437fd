"""The method in float64: the pipeline's algorithm without quantisation.

:class:`FloatArith` gives :func:`~arcshade.model.pipeline.interpolate` the
float64 arithmetic of every stage. Besides the hardware's options it offers
two references used to split the approximation error: ``setup = 'exact'``
(``k = 2 (1 - cos(psi/m))`` and the longest scanline's far normal by slerp)
and ``start = 'exact'`` (exact trigonometry for an arc's first values).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .config import Form, Interpolation, Method, SetupFormula, StartStep
from .geometry import Frame
from .normalise import normalise_float
from .pipeline import Interpolated, interpolate
from .recurrence import FloatOps
from .reference import slerp

__all__ = ["FloatArith", "float_method", "setup_polynomial"]


def setup_polynomial(x, formula: SetupFormula):
    """``m**2 (1 - cos(psi/m))`` approximated from ``x = 1 - cos psi``.

    ``paper`` is formula (1), ``x``; ``corrected`` adds the next two terms of
    the series of ``m**2 (1 - cos(acos(1 - x) / m))`` as ``m`` grows,
    ``x + x**2/6 + 2 x**3/45``.
    """
    if formula is SetupFormula.PAPER:
        return x
    return x + x * x / 6.0 + 2.0 * x**3 / 45.0


class FloatArith:
    """float64 arithmetic for :func:`~arcshade.model.pipeline.interpolate`."""

    ops = FloatOps()

    def __init__(self, method: Method):
        self.method = method
        self.exact_setup = method.setup is SetupFormula.EXACT
        self.exact_start = method.start is StartStep.EXACT

    # -- words ---------------------------------------------------------------
    @staticmethod
    def normals(frame: Frame):
        return frame.normals

    @staticmethod
    def dot(a, b):
        return np.einsum("...i,...i->...", a, b)

    @staticmethod
    def chord_x(a, b):
        """``1 - cos psi`` as half the squared chord ``|b - a|**2 / 2``."""
        d = b - a
        return 0.5 * np.einsum("...i,...i->...", d, d)

    @staticmethod
    def x_to_float(x):
        return x

    @staticmethod
    def project(v, effects):
        """``(A, 3)`` onto the lanes' directions: ``(A, L)``."""
        return v @ effects.lane_vectors.T

    # -- lengths and offsets ------------------------------------------------
    @staticmethod
    def short_offset(d, inv):
        """An arc shorter than one step (``inv > 1``) measures its offset in
        units of the whole arc..."""
        return d * np.maximum(inv, 1.0)

    @staticmethod
    def clamp_step(inv):
        """...and steps by the whole arc."""
        return np.minimum(inv, 1.0)

    def edge_inverse_length(self, frame: Frame):
        dy = frame.edge_dy.reshape(-1).astype(np.float64)
        with np.errstate(divide="ignore"):
            inv = np.where(dy > 0, frame.one / np.maximum(dy, 1), 0.0)
        return inv

    @staticmethod
    def edge_start_offset(frame: Frame):
        return frame.edge_offset.reshape(-1) / frame.one

    @staticmethod
    def row_offsets(frame: Frame, rows):
        dy_l = frame.edge_dy[frame.raster.tri[rows], frame.left[rows]]
        dy_r = frame.edge_dy[frame.raster.tri[rows], frame.right[rows]]
        one = frame.one
        d_l = frame.g_left[rows] / (one * np.maximum(dy_l, 1))
        d_r = -frame.g_right[rows] / (one * np.maximum(dy_r, 1))
        return d_l, d_r

    def span_inverse_length(self, frame: Frame, rows, d_l, d_r):
        r = frame.raster
        m = (r.hi[rows] - 1 - r.lo[rows]) + d_l + d_r
        return np.where(m > 0, 1.0 / np.where(m > 0, m, 1.0), 0.0)

    def longest_scanline(self, frame: Frame, n):
        """``x3 = 1 - cos psi3`` across the longest scanline and ``1/m``."""
        v = frame.verts
        dy01 = v[:, 1, 1] - v[:, 0, 1]
        dy02 = v[:, 2, 1] - v[:, 0, 1]
        w = dy01 / np.maximum(dy02, 1)
        if self.exact_setup:
            nc = slerp(n[:, 0], n[:, 2], w)
        else:
            nc = n[:, 0] + w[:, None] * (n[:, 2] - n[:, 0])  # nlerp: normalised below
            nc = nc / np.linalg.norm(nc, axis=1, keepdims=True)
        x3 = self.chord_x(n[:, 1], nc)
        cross = np.abs(
            (v[:, 1, 0] - v[:, 0, 0]) * dy02 - dy01 * (v[:, 2, 0] - v[:, 0, 0])
        ).astype(np.float64)
        inv_m = np.where(cross > 0, frame.one * dy02 / np.where(cross > 0, cross, 1.0), 0.0)
        return x3, inv_m

    # -- coefficients -------------------------------------------------------
    def arc_coefficient(self, x, inv_len, method: Method):
        """``k`` of arcs of ``x = 1 - cos psi`` and ``1/length`` steps."""
        if self.exact_setup:
            psi = np.arccos(np.clip(1.0 - x, -1.0, 1.0))
            return 2.0 * (1.0 - np.cos(psi * inv_len))
        return 2.0 * setup_polynomial(x, method.setup) * inv_len * inv_len

    @staticmethod
    def _sin2(k):
        return np.maximum(k * (1.0 - k / 4.0), 0.0)  # sin(phi)**2 = k (1 - k/4)

    def recurrence_coefficients(self, k, method: Method):
        kp = k
        for _ in range(int(np.log2(method.lookahead))):
            kp = 4.0 * self._sin2(kp)  # k_2p = 2 (1 - cos 2phi) = 4 sin(phi)**2
        if method.form is Form.DIRECT:
            return 2.0 - k, 2.0 - kp
        return k, kp

    @staticmethod
    def no_coefficient(count: int):
        return np.zeros(count)

    @staticmethod
    def linear_start(na, nb, d, inv):
        """First value and step of straight lines (the baselines)."""
        step = (nb - na) * inv[:, None]
        return na + d[:, None] * step, step

    # -- arc start -----------------------------------------------------------
    def arc_start(self, na, nb, d, k, method: Method, c=None):
        """First value and first step of arcs from ``na`` towards ``nb``,
        ``d`` steps past ``na``, stepping by ``phi`` with ``k = 2(1-cos phi)``."""
        if c is None:
            c = self.dot(na, nb)
        tang = nb - c[:, None] * na
        norm = np.linalg.norm(tang, axis=1)
        that = tang / np.where(norm > 0, norm, 1.0)[:, None]
        if self.exact_start:
            phi = np.arccos(np.clip(1.0 - k / 2.0, -1.0, 1.0))
            n0 = na * np.cos(d * phi)[:, None] + that * np.sin(d * phi)[:, None]
            n1 = na * np.cos((d + 1) * phi)[:, None] + that * np.sin((d + 1) * phi)[:, None]
            return n0, n1 - n0
        ts = that * np.sqrt(self._sin2(k))[:, None]  # the tangent step, length sin(phi)
        g0 = d * d * k / 2.0
        g1 = (2.0 * d + 1.0) * k / 2.0
        g2 = d * (d + 1.0) * k / 2.0
        n0 = na * (1.0 - g0)[:, None] + d[:, None] * ts
        d1 = ts * (1.0 - g2)[:, None] - na * g1[:, None]
        return n0, d1


def float_method(frame: Frame, method: Method) -> Interpolated:
    """The method in float64 at every visible pixel of ``frame`` (the
    Phong baseline's normals normalised)."""
    res = interpolate(frame, method, FloatArith(method))
    if method.interpolation is Interpolation.PHONG:
        res = dataclasses.replace(res, values=normalise_float(res.values))
    return res

