"""A per-pixel Python reference of the span recurrence (difference form).

Deliberately plain: Python integers, one pixel at a time, written from the
recurrence's definition rather than from the vectorised driver. Tests use it
to check :func:`~arcshade.model.recurrence.run_arcs`; the benchmark uses it
as the straightforward loop the golden model is measured against.
"""

from __future__ import annotations

__all__ = ["difference_arcs"]


def _mul_k(v: int, mant: int, exp: int) -> int:
    """``v * mant * 2**exp`` rounded half up (``exp <= 0``); the exponent of
    ``k`` plus the difference's guard bits."""
    s = -exp
    p = v * mant
    return (p + (1 << (s - 1))) >> s if s > 0 else p


def _round(v: int, g: int) -> int:
    return (v + (1 << (g - 1))) >> g if g else v


def difference_arcs(n, n0, d1, k1, kp, p: int, g: int = 0) -> list[list[int]]:
    """Values of arcs in the difference form with ``p`` phases.

    n : values per arc; n0, d1 : per arc, lists of lane integers;
    k1, kp : per arc ``(mant, exp)`` of ``k`` and ``k_p``;
    g : extra fraction bits of the difference ``D`` (rounding half up).
    Returns the values of all arcs, concatenated, one list of lanes each.
    """
    out: list[list[int]] = []
    for a, count in enumerate(n):
        lanes = range(len(n0[a]))
        vals = [list(n0[a])]
        cur = [vals[0][i] + d1[a][i] for i in lanes]
        vals.append(cur)
        d = [v << g for v in d1[a]]
        m1, e1 = k1[a]
        for _ in range(2, min(2 * p, count)):
            d = [d[i] - _mul_k(cur[i], m1, e1 + g) for i in lanes]
            cur = [cur[i] + _round(d[i], g) for i in lanes]
            vals.append(cur)
        # phase j keeps its own difference N(t) - N(t - p), in D's format
        mp, ep = kp[a]
        dp = {}
        for t in range(2 * p, count):
            hi = vals[t - p]
            prev = dp.get(t - p, [(hi[i] - vals[t - 2 * p][i]) << g for i in lanes])
            dd = [prev[i] - _mul_k(hi[i], mp, ep + g) for i in lanes]
            dp[t] = dd
            vals.append([hi[i] + _round(dd[i], g) for i in lanes])
        out.extend(vals[:count])
    return out
