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
from .fixed import Rounding, shift_round

__all__ = ["FloatOps", "FixedOps", "arc_prologue", "phase_states", "run_arcs"]


class FloatOps:
    """float64 arithmetic: coefficients are ``(A,)`` float arrays."""

    dtype = np.float64

    @staticmethod
    def prepare(coef, form):
        return coef

    @staticmethod
    def widen(d):
        return d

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

    The difference form's ``k`` is a :class:`~arcshade.model.fixed.Scaled`
    word (``prepare`` turns it into the loop's constants); the direct form's
    ``2 cos phi`` is an int64 fixed-point word with ``frac`` fraction bits.

    The difference ``D`` carries ``diff_guard`` more fraction bits than
    ``N``: ``k N`` is rounded to ``D``'s LSB and ``N`` gains ``D`` rounded to
    its own. ``D``'s rounding errors, which ``N`` accumulates twice (growing
    with the square of the span length), are then ``2**diff_guard`` times
    smaller; ``N``'s own grow only linearly.
    """

    dtype = np.int64

    def __init__(self, frac: int, rounding: Rounding, diff_guard: int = 0):
        self.frac = frac
        self.rounding = Rounding(rounding)
        self.diff_guard = diff_guard
        self._half_g = 0 if self.rounding is Rounding.TRUNCATE or not diff_guard else (
            1 << (diff_guard - 1))

    def widen(self, d):
        """A difference at the state's LSB, in D's format."""
        return d << self.diff_guard

    def prepare(self, coef, form):
        """Per-arc constants of the loop, formed once: for ``k`` its mantissa,
        right shift and rounding offset (``(A, 3)`` columns)."""
        if form is Form.DIRECT:
            return coef
        s = np.clip(-coef.exp - self.diff_guard, 0, 62)
        if np.any((coef.mant != 0) & (-coef.exp < self.diff_guard)):
            raise ValueError("k >= 2**(coef_bits - diff_guard) cannot occur: k <= 4")
        if self.rounding is Rounding.TRUNCATE:
            half = np.zeros_like(s)
        else:
            half = np.where(s > 0, np.left_shift(np.int64(1), np.maximum(s - 1, 0)), 0)
        return np.stack([coef.mant, s, half], axis=1)

    @staticmethod
    def take(coef, idx):
        return coef[idx]

    def diff_step(self, n, d, k):
        p = n * k[:, 0:1]
        s = k[:, 1:2]
        if self.rounding is Rounding.CONVERGENT:
            kn = shift_round(p, s, self.rounding)
        else:
            kn = (p + k[:, 2:3]) >> s
        d = d - kn
        g = self.diff_guard
        if g == 0:
            return n + d, d
        if self.rounding is Rounding.CONVERGENT:
            return n + shift_round(d, g, self.rounding), d
        return n + ((d + self._half_g) >> g), d

    def direct_step(self, n, prev, c2):
        return shift_round(c2[:, None] * n, self.frac, self.rounding) - prev, n


def arc_prologue(n0, d1, form: Form, coef1, lookahead: int, ops) -> np.ndarray:
    """The first ``2 p`` values of every arc, by the one-step recurrence.

    This is the span start's feed-forward chain in hardware: it hands the
    span unit ``N(0) .. N(2p-1)``, from which the ``p`` phases start.

    Returns
    -------
    (A, 2p, L) array of ``ops.dtype``
    """
    step = ops.diff_step if form is Form.DIFFERENCE else ops.direct_step
    c1 = ops.prepare(coef1, form)
    cur = n0
    first = [cur]
    state = (cur + d1, ops.widen(d1) if form is Form.DIFFERENCE else cur)
    for t in range(1, 2 * lookahead):
        first.append(state[0])
        if t < 2 * lookahead - 1:
            state = step(state[0], state[1], c1)
    return np.stack(first, axis=1)


def phase_states(first, form: Form, ops):
    """Each phase's starting state from the prologue ``(A, 2p, L)``: the
    values ``N(p + j)`` and, for the difference form, ``N(p + j) - N(j)`` in
    ``D``'s format (for the direct form ``N(j)``). Two ``(A, p, L)`` arrays."""
    p = first.shape[1] // 2
    hi, lo = first[:, p:], first[:, :p]
    return hi, (ops.widen(hi - lo) if form is Form.DIFFERENCE else lo)


def run_arcs(n, n0, d1, form: Form, coef1, coefp, lookahead: int, ops, want=None) -> np.ndarray:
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
    want : optional ``(arc, t)`` int64 arrays: return only value ``t`` of
        arc ``arc`` for each pair, in that order

    Returns
    -------
    (sum(n), L) array of ``ops.dtype``: arc ``a``'s values at rows
    ``offset[a] : offset[a] + n[a]`` with ``offset = cumsum(n) - n``; or,
    with ``want``, ``(len(arc), L)`` values.

    Notes
    -----
    Arcs are sorted longest first, so the arcs still running at step ``t``
    are a prefix of ``m_t`` arcs; step ``t``'s values are written to one
    contiguous block of a step-major buffer, and a single permutation at the
    end puts them in arc order.
    """
    n = np.asarray(n, dtype=np.int64)
    lanes = n0.shape[1]
    total = int(n.sum())
    if total == 0:
        return np.zeros((0 if want is None else len(want[0]), lanes), dtype=ops.dtype)
    order = np.argsort(-n, kind="stable")
    ns = n[order]
    steps = int(ns[0])
    # m[t]: arcs with more than t values; block t of the buffer holds them
    m = np.searchsorted(-ns, -np.arange(steps), side="left")
    block = np.concatenate([[0], np.cumsum(m)])
    buf = np.empty((total, lanes), dtype=ops.dtype)

    def put(t, values):
        buf[block[t] : block[t] + values.shape[0]] = values

    step = ops.diff_step if form is Form.DIFFERENCE else ops.direct_step
    p = lookahead
    first = arc_prologue(n0[order], d1[order], form, ops.take(coef1, order), p, ops)
    for t in range(min(2 * p, steps)):
        put(t, first[: m[t], t])

    if steps > 2 * p:
        # p interleaved phases, each row of the state one (arc, phase) pair
        live = m[2 * p]
        cp = ops.prepare(ops.take(coef1 if p == 1 else coefp, order[:live]), form)
        cp = np.repeat(cp, p, axis=0)
        hi, lo = phase_states(first[:live], form, ops)
        a = hi.reshape(live * p, lanes)
        b = lo.reshape(live * p, lanes)
        for t0 in range(2 * p, steps, p):
            rows = m[t0] * p
            a, b = step(a[:rows], b[:rows], cp[:rows])
            for j in range(min(p, steps - t0)):
                put(t0 + j, a[j : m[t0 + j] * p : p])

    # step-major buffer -> the values asked for (all, arc-major, by default)
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    if want is None:
        arc = np.repeat(np.arange(n.size), n)
        t = np.arange(total) - np.repeat(np.cumsum(n) - n, n)
    else:
        arc, t = want
    return buf[block[t] + rank[arc]]
