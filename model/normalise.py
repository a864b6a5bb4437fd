"""Per-pixel normalisation: the classic Phong baseline's extra unit.

A linearly interpolated normal is shorter than one: between unit vertex
normals at most 90 degrees apart, ``|N|**2 = sum w_i**2 + 2 sum w_i w_j
(n_i . n_j) >= sum w_i**2 >= 1/3``. The baseline divides it by its length
with a reciprocal square root from a table and Newton steps, in the state
format (``Fs = state_frac`` fraction bits), as the RTL's normalisation unit
(:mod:`arcshade.hdl.normalise_unit`) does word for word:

1. ``s = |N|**2``: three squares, one adder tree, one rounding to ``Fs``;
2. the seed ``y = table[s >> (Fs - T + 1)]``: ``T`` index bits over
   ``[0, 2)``, each entry ``1/sqrt`` of its bin's centre (at most 2);
3. per Newton step ``y = y (3 - s y**2) / 2``: three products, each rounded;
4. ``N y``: one product per lane, rounded to ``Fs``.

Scaling a vector does not turn it, so the normalisation adds no angle error
of its own beyond its roundings; its relative error shows in the shaded
intensity. :func:`rsqrt_plan` picks the table and the steps so that the
length is within a quarter of an output LSB.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .fixed import Rounding, shift_round

__all__ = ["RsqrtPlan", "rsqrt_plan", "rsqrt_table", "normalise_words", "normalise_float",
           "NORMALISE_STAGES_FIXED", "NEWTON_STAGES"]

#: the squared lengths the table is sized for: ``[1/3, 1]`` (see the module
#: docstring) with margin for the input and stepping roundings
S_RANGE = (0.3, 1.1)
#: the largest table, in index bits (4096 entries)
MAX_TABLE_BITS = 12
#: pipeline stages besides the Newton steps: the squared length, the table
#: read and the final products
NORMALISE_STAGES_FIXED = 3
#: pipeline stages per Newton step: one per product
NEWTON_STAGES = 3


@dataclass(frozen=True)
class RsqrtPlan:
    """The normalisation unit's sizes.

    table_bits : index bits of the seed table (``2**table_bits`` entries)
    newton_steps : Newton steps after the seed
    seed_error : the seed's largest relative error over :data:`S_RANGE`
    length_error : the relative error of ``N y`` after the steps, before
        the roundings (``e' = 1.5 e**2 + 0.5 |e|**3`` per step)
    """

    table_bits: int
    newton_steps: int
    seed_error: float
    length_error: float

    @property
    def stages(self) -> int:
        """Cycles the unit adds to every pixel."""
        return NORMALISE_STAGES_FIXED + NEWTON_STAGES * self.newton_steps


def _seed_error(table_bits: int, state_frac: int) -> float:
    h = 2.0 ** -(table_bits - 1)
    lo_bin, hi_bin = int(S_RANGE[0] / h), int(S_RANGE[1] / h)
    edges = np.arange(lo_bin, hi_bin + 1) * h
    c = edges + h / 2
    seed = np.floor(2.0**state_frac / np.sqrt(c) + 0.5) / 2.0**state_frac
    lo = np.maximum(edges, S_RANGE[0])
    hi = np.minimum(edges + h, S_RANGE[1])
    # y0 sqrt(s) - 1 at the ends of each bin (it is monotonic in s)
    return float(np.maximum(np.abs(seed * np.sqrt(lo) - 1), np.abs(seed * np.sqrt(hi) - 1)).max())


def rsqrt_plan(normal_frac: int, state_frac: int) -> RsqrtPlan:
    """The smallest table, with one Newton step if it fits in
    :data:`MAX_TABLE_BITS` index bits, else two, that leaves the length
    within ``2**-(normal_frac + 2)`` relative (a quarter of an output LSB)."""
    target = 2.0 ** -(normal_frac + 2)
    for steps in (1, 2):
        for t in range(4, MAX_TABLE_BITS + 1):
            e0 = e = _seed_error(t, state_frac)
            for _ in range(steps):
                e = 1.5 * e * e + 0.5 * e**3
            if e <= target:
                return RsqrtPlan(t, steps, e0, e)
    raise ValueError(f"no reciprocal square root plan for normal_frac = {normal_frac}")


def rsqrt_table(table_bits: int, state_frac: int) -> np.ndarray:
    """``(2**table_bits,)`` int64 seeds, ``Fs`` fraction bits: entry ``i``
    is ``1/sqrt`` of the centre of ``[i, i + 1) 2**-(table_bits - 1)``,
    the centres below ``1/4`` held at ``1/sqrt(1/4) = 2``."""
    c = (np.arange(1 << table_bits) + 0.5) * 2.0 ** -(table_bits - 1)
    return np.floor(2.0**state_frac / np.sqrt(np.maximum(c, 0.25)) + 0.5).astype(np.int64)


def normalise_words(n, normal_frac: int, state_frac: int, rounding: Rounding) -> np.ndarray:
    """``(P, 3)`` int64 state words divided by their length, as the
    normalisation unit computes them: ``(P, 3)`` int64, ``Fs`` fraction bits."""
    n = np.asarray(n, dtype=np.int64)
    fs = state_frac
    plan = rsqrt_plan(normal_frac, fs)
    t = plan.table_bits
    s = shift_round(np.einsum("pi,pi->p", n, n), fs, rounding)
    idx = np.minimum(np.maximum(s, 0) >> (fs - t + 1), (1 << t) - 1)
    y = rsqrt_table(t, fs)[idx]
    three = np.int64(3) << fs
    for _ in range(plan.newton_steps):
        y2 = shift_round(y * y, fs, rounding)
        sy2 = shift_round(s * y2, fs, rounding)
        y = shift_round(y * (three - sy2), fs + 1, rounding)
    return shift_round(n * y[:, None], fs, rounding)


def normalise_float(n) -> np.ndarray:
    """``(P, 3)`` float64 rows divided by their length (zero rows stay zero)."""
    n = np.asarray(n, dtype=np.float64)
    norm = np.linalg.norm(n, axis=1, keepdims=True)
    return n / np.where(norm > 0, norm, 1.0)
