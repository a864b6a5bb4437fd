"""A per-pixel Python reference of the span recurrence (difference form).

Deliberately plain: Python integers, one pixel at a time, written from the
recurrence's definition rather than from the vectorised driver. Tests use it
to check :func:`~arcshade.model.recurrence.run_arcs`; the benchmark uses it
as the straightforward loop the golden model is measured against.
"""

from __future__ import annotations

__all__ = ["difference_arcs"]


def _mul_k(v: int, mant: int, exp: int) -> int:
    """``v * mant * 2**exp`` rounded half up (``exp <= 0``)."""
    s = -exp
    p = v * mant
    return (p + (1 << (s - 1))) >> s if s > 0 else p


def difference_arcs(n, n0, d1, k1, kp, p: int) -> list[list[int]]:
    """Values of arcs in the difference form with ``p`` phases.

    n : values per arc; n0, d1 : per arc, lists of lane integers;
    k1, kp : per arc ``(mant, exp)`` of ``k`` and ``k_p``.
    Returns the values of all arcs, concatenated, one list of lanes each.
    """
    out: list[list[int]] = []
    for a, count in enumerate(n):
        lanes = range(len(n0[a]))
        vals = [list(n0[a])]
        d = list(d1[a])
        cur = [vals[0][i] + d[i] for i in lanes]
        vals.append(cur)
        m1, e1 = k1[a]
        for _ in range(2, min(2 * p, count)):
            d = [d[i] - _mul_k(cur[i], m1, e1) for i in lanes]
            cur = [cur[i] + d[i] for i in lanes]
            vals.append(cur)
        mp, ep = kp[a]
        for t in range(2 * p, count):
            hi, lo = vals[t - p], vals[t - 2 * p]
            vals.append([2 * hi[i] - lo[i] - _mul_k(hi[i], mp, ep) for i in lanes])
        out.extend(vals[:count])
    return out
