"""The arc recurrence, vectorised across arcs, in float64 or in fixed point.

An *arc* is a sequence of normals stepped by a constant angle: the normals a
row meets along an edge, or the pixels of a span. Its values follow the
three-term recurrence ``N(t+1) = 2 cos(phi) N(t) - N(t-1)`` in one of two
arithmetic forms (:class:`~arcshade.model.config.Form`).

With ``lookahead = p`` the loop is split into ``p`` interleaved phases: the
first ``2p`` values come from the one-step recurrence (coefficient ``k``), then
phase ``j`` produces ``N(j + p s)`` from its own previous two values with the
coefficient ``k_p = 2 (1 - cos(p phi))``. The phases are independent, so each
phase's loop-carried multiply has ``p`` clock cycles in hardware while the
output still advances one pixel per clock, in order.

:func:`run_arcs` is written once for both arithmetics; an *ops* object
(:class:`FloatOps` or :class:`FixedOps`) supplies the two primitive steps.
"""

from __future__ import annotations

import numpy as np

from .config import Form
from .fixed import Rounding, Scaled, shift_round

__all__ = ["FloatOps", "FixedOps", "run_arcs"]


class FloatOps:
    """float64 arithmetic: coefficients are ``(A,)`` float arrays."""

    dtype = np.float64

    @staticmethod
    def take(coef, idx):
        return coef[idx]

    @staticmethod
    def diff_step(n, d, k):
        d = d - k[:, None] * n
        return n + d, d

    @staticmethod
    def direct_step(n, prev, c2):
        return c2[:, None] * n - prev, n


class FixedOps:
    """Bit-true arithmetic on int64 state words with ``frac`` fraction bits.

    The difference form's ``k`` is a :class:`Scaled` word; the direct form's
    ``2 cos phi`` is an int64 fixed-point word with ``frac`` fraction bits.
    """

    dtype = np.int64

    def __init__(self, frac: int, rounding: Rounding):
        self.frac = frac
        self.rounding = rounding

    @staticmethod
    def take(coef, idx):
        return coef[idx]

    def diff_step(self, n, d, k: Scaled):
        kn = Scaled(k.mant[:, None], k.exp[:, None], k.bits).scale_fixed(n, self.rounding)
        d = d - kn
        return n + d, d

    def direct_step(self, n, prev, c2):
        return shift_round(c2[:, None] * n, self.frac, self.rounding) - prev, n


def run_arcs(n, n0, d1, form: Form, coef1, coefp, lookahead: int, ops) -> np.ndarray:
    """All values of many arcs.

    Parameters
    ----------
    n : (A,) int64 values wanted per arc (``0`` allowed)
    n0, d1 : (A, L) first value and first step ``N(1) - N(0)`` of each arc
        (``L`` lanes), dtype ``ops.dtype``
    form : the recurrence form
    coef1 : per-arc coefficient of the one-step recurrence (``k`` for the
        difference form, ``2 cos phi`` for the direct form)
    coefp : the same for ``lookahead`` steps (``k_p`` or ``2 cos(p phi)``);
        ignored when ``lookahead == 1`` (the phases then are the plain loop)
    lookahead : phases ``p``

    Returns
    -------
    (sum(n), L) array of ``ops.dtype``: arc ``a``'s values at rows
    ``offset[a] : offset[a] + n[a]`` with ``offset = cumsum(n) - n``.
    """
    n = np.asarray(n, dtype=np.int64)
    a_count, lanes = n0.shape
    out = np.zeros((int(n.sum()), lanes), dtype=ops.dtype)
    if out.shape[0] == 0:
        return out
    # longest arcs first: the arcs still running at step t are then a prefix
    order = np.argsort(-n, kind="stable")
    ns = n[order]
    offs = (np.cumsum(n) - n)[order]
    neg = -ns

    def active(t):
        return int(np.searchsorted(neg, -t, side="left"))  # count of ns > t

    step = ops.diff_step if form is Form.DIFFERENCE else ops.direct_step
    p = lookahead
    c1 = ops.take(coef1, order)

    # one-step recurrence for N(0) .. N(2p-1)
    cur = n0[order]
    out[offs[: active(0)]] = cur[: active(0)]
    first = [cur]
    if form is Form.DIFFERENCE:
        state = (cur + d1[order], d1[order])
    else:
        state = (cur + d1[order], cur)
    for t in range(1, 2 * p):
        m = active(t)
        if m == 0:
            return out
        a, b = state[0][:m], state[1][:m]
        out[offs[:m] + t] = a
        first.append(a)
        if t < 2 * p - 1:
            state = step(a, b, ops.take(c1, slice(0, m)))
    # p interleaved phases: phase j holds N(p + j) and N(j) (or their difference)
    cp = c1 if p == 1 else ops.take(coefp, order)
    m = active(2 * p)
    if m == 0:
        return out
    hi = np.stack([first[p + j][:m] for j in range(p)], axis=1)  # (m, p, L)
    lo = np.stack([first[j][:m] for j in range(p)], axis=1)
    b = hi - lo if form is Form.DIFFERENCE else lo
    a = hi
    s = 2
    while True:
        m = active(p * s)
        if m == 0:
            return out
        a, b = a[:m], b[:m]
        coef = ops.take(cp, slice(0, m))
        flat_a = a.reshape(m * p, lanes)
        flat_b = b.reshape(m * p, lanes)
        rep = np.repeat(np.arange(m), p)
        na, nb = step(flat_a, flat_b, ops.take(coef, rep))
        a = na.reshape(m, p, lanes)
        b = nb.reshape(m, p, lanes)
        for j in range(p):
            mj = active(p * s + j)
            if mj == 0:
                break
            out[offs[:mj] + p * s + j] = a[:mj, j]
        s += 1
