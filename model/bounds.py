"""Closed-form error bounds of per-polygon spherical-angular normal interpolation.

Two approximations are analysed, each as vectorised numpy functions (any
array shape in, the same shape out, float64):

Constant increment per polygon
    A triangle ``ABC`` whose base ``AC`` is its longest span (``m`` pixels)
    has a midline of ``m / 2`` pixels joining the edge midpoints, where the
    normals are ``N_AB`` and ``N_BC`` (slerp at ``w = 1/2``). With
    ``psi1, psi2, psi3`` the angles (NA, NB), (NB, NC), (NA, NC) and ``psi_s``
    the angle (N_AB, N_BC), the base steps by ``phi_m = psi3 / m`` and the
    midline by ``phi_s = psi_s / (m / 2)``. Stepping the midline by ``phi_m``
    instead leaves it short by ``psi_s - psi3 / 2`` at its far end
    (:func:`midline_error_rad`). That error is largest when
    ``psi1 = psi2 = psi3 = psi`` (the largest vertex-normal angle).

    :func:`delta_rad` is the published worst-case bound
    ``Delta(psi) = 2 asin(sin(psi/4) / cos(psi/2)) - psi/2``. It is an upper
    bound, not the exact worst case: the exact value for the equal-angle
    triangle is ``2 asin(tan(psi/2) / 2) - psi/2`` (:func:`delta_equilateral_rad`),
    about ``3/4`` of ``Delta``. The bound's derivation takes the half-chord
    between the chord midpoints as ``sin(psi/4)`` while it is
    ``|NA - NC| / 4 = sin(psi/2) / 2 = sin(psi/4) cos(psi/4)``. Leading terms:
    ``Delta ~ psi**3 / 16``, exact ``~ 3 psi**3 / 64``.

    :func:`dcos_abs` / :func:`dcos_rel` are the same bound on cosines,
    ``Dcos = cos(psi_s) - cos(psi/2)`` written in ``c = cos psi``. Because
    ``psi_s > psi/2`` both are **negative**: the constant increment
    underestimates the midline angle, so the true midline-end cosine is below
    ``cos(psi/2)``. Their exact equal-angle counterparts are
    :func:`dcos_equilateral_abs` / :func:`dcos_equilateral_rel`.

Per-span cosine of the step angle
    The recurrence ``N(t+1) = 2 cos(phi) N(t) - N(t-1)`` needs
    ``cos(phi) = cos(psi / m)``. Formula (1) approximates it by
    ``(cos psi - 1) / m**2 + 1`` (:func:`formula1_cos`). Then ``m`` steps
    cover ``m acos(c) = 2 m asin(sin(psi/2) / m)``, which tends to
    ``2 sin(psi/2)`` (not ``psi``) as ``m`` grows: the span ends short by
    ``psi - 2 sin(psi/2) ~ psi**3 / 24``, nearly independent of ``m``.
    :func:`corrected_cos` uses the series ``psi**2 / 2 = x + x**2/6 +
    2 x**3/45 + O(x**4)`` in ``x = 1 - cos psi`` instead, which removes most
    of that shortfall.

    The error functions are signed, ``covered - exact``: negative means the
    last normal falls short of the far normal. They evaluate the arc cosine
    through ``acos(1 - e) = 2 asin(sqrt(e / 2))`` so that long spans
    (``1 - c`` tiny) keep full precision.

:func:`paper_figures` plots the three error curves and returns the key numbers.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .plotting import pyplot

__all__ = [
    "delta_rad",
    "delta_deg",
    "delta_equilateral_rad",
    "delta_equilateral_deg",
    "midline_error_rad",
    "dcos_abs",
    "dcos_rel",
    "dcos_equilateral_abs",
    "dcos_equilateral_rel",
    "formula1_cos",
    "formula1_step_error_deg",
    "formula1_span_error_deg",
    "corrected_cos",
    "corrected_step_error_deg",
    "corrected_span_error_deg",
    "paper_figures",
]


# --------------------------------------------------------------------------
# constant increment per polygon: angle and cosine bounds


def delta_rad(psi):
    """Published worst-case midline angle error of a constant increment.

    ``Delta(psi) = 2 asin(sin(psi/4) / cos(psi/2)) - psi/2``.

    psi : array_like float, radians, largest vertex-normal angle of the
        triangle, ``0 <= psi < 2 pi / 3`` (the ``asin`` argument reaches 1 at
        ``psi = 120 deg``).
    Returns : ndarray float64 of the same shape, radians, ``>= 0``.

    An upper bound on :func:`delta_equilateral_rad` (ratio ``-> 4/3`` as
    ``psi -> 0``); leading term ``psi**3 / 16``.
    """
    psi = np.asarray(psi, dtype=np.float64)
    return 2.0 * np.arcsin(np.sin(psi / 4.0) / np.cos(psi / 2.0)) - psi / 2.0


def delta_deg(psi_deg):
    """:func:`delta_rad` in degrees: ``psi_deg`` (degrees) -> Delta (degrees)."""
    return np.degrees(delta_rad(np.radians(np.asarray(psi_deg, dtype=np.float64))))


def midline_error_rad(psi1, psi2, psi3):
    """Exact midline-end angle error ``psi_s - psi3 / 2`` of a constant increment.

    psi1, psi2, psi3 : array_like float (broadcast together), radians, the
        angles between (NA, NB), (NB, NC) and (NA, NC); they must be the sides
        of a spherical triangle (each ``<= pi`` and at most the sum of the
        other two).
    Returns : ndarray float64, radians; ``psi_s`` is the angle between the
        edge-midpoint normals ``N_AB = slerp(NA, NB, 1/2)`` and
        ``N_BC = slerp(NB, NC, 1/2)``.

    From ``N_AB . N_BC = (1 + cos psi1 + cos psi2 + cos psi3) /
    (4 cos(psi1/2) cos(psi2/2))`` it follows that
    ``sin**2(psi_s/2) = (sin**2(psi3/2) - (cos(psi1/2) - cos(psi2/2))**2) /
    (4 cos(psi1/2) cos(psi2/2))``, which is evaluated here without
    cancellation (``cos a - cos b = -2 sin((a+b)/2) sin((a-b)/2)``).
    """
    h1 = np.asarray(psi1, dtype=np.float64) / 2.0
    h2 = np.asarray(psi2, dtype=np.float64) / 2.0
    h3 = np.asarray(psi3, dtype=np.float64) / 2.0
    dc = -2.0 * np.sin((h1 + h2) / 2.0) * np.sin((h1 - h2) / 2.0)
    s2 = (np.sin(h3) ** 2 - dc**2) / (4.0 * np.cos(h1) * np.cos(h2))
    psi_s = 2.0 * np.arcsin(np.sqrt(np.clip(s2, 0.0, 1.0)))
    return psi_s - h3


def delta_equilateral_rad(psi):
    """Exact worst-case midline angle error: ``2 asin(tan(psi/2) / 2) - psi/2``.

    psi : array_like float, radians, ``0 <= psi <= 2 atan 2`` (about
        127 deg, where ``tan(psi/2) / 2`` reaches 1).
    Returns : ndarray float64, radians; equals
        ``midline_error_rad(psi, psi, psi)``, the maximum of
        :func:`midline_error_rad` over all triangles with sides ``<= psi``.
        Leading term ``3 psi**3 / 64``.
    """
    psi = np.asarray(psi, dtype=np.float64)
    return 2.0 * np.arcsin(np.tan(psi / 2.0) / 2.0) - psi / 2.0


def delta_equilateral_deg(psi_deg):
    """:func:`delta_equilateral_rad` in degrees (degrees in, degrees out)."""
    psi = np.radians(np.asarray(psi_deg, dtype=np.float64))
    return np.degrees(delta_equilateral_rad(psi))


def dcos_abs(c):
    """Published worst-case cosine error of a constant increment (signed).

    ``Dcos(c) = cos(2 asin(sqrt(1/(1+c) - 1/sqrt(2+2c)))) - sqrt((1+c)/2)``,
    i.e. ``cos(psi/2 + Delta(psi)) - cos(psi/2)`` with ``c = cos psi``.

    c : array_like float, dimensionless cosine of the largest vertex-normal
        angle, ``-1/2 < c <= 1``.
    Returns : ndarray float64, dimensionless, ``<= 0`` (the midline-end
        cosine is overestimated by ``|Dcos|``).
    """
    c = np.asarray(c, dtype=np.float64)
    arg = 1.0 / (1.0 + c) - 1.0 / np.sqrt(2.0 + 2.0 * c)
    return np.cos(2.0 * np.arcsin(np.sqrt(np.clip(arg, 0.0, None)))) - np.sqrt((1.0 + c) / 2.0)


def dcos_rel(c):
    """:func:`dcos_abs` relative to ``cos(psi/2) = sqrt((1+c)/2)``.

    c : array_like float, dimensionless, ``-1/2 < c <= 1``.
    Returns : ndarray float64, a signed fraction (not percent), ``<= 0``.
    """
    c = np.asarray(c, dtype=np.float64)
    return dcos_abs(c) / np.sqrt((1.0 + c) / 2.0)


def dcos_equilateral_abs(c):
    """Exact worst-case cosine error: ``(1+3c)/(2(1+c)) - sqrt((1+c)/2)``.

    ``cos(psi_s) = 1 - tan**2(psi/2) / 2 = (1 + 3c) / (2 (1 + c))`` for the
    equal-angle triangle, ``c = cos psi``.

    c : array_like float, dimensionless, ``-1 < c <= 1``.
    Returns : ndarray float64, dimensionless, ``<= 0``; ``|result| <=
        |dcos_abs(c)|``.
    """
    c = np.asarray(c, dtype=np.float64)
    return (1.0 + 3.0 * c) / (2.0 * (1.0 + c)) - np.sqrt((1.0 + c) / 2.0)


def dcos_equilateral_rel(c):
    """:func:`dcos_equilateral_abs` relative to ``sqrt((1+c)/2)`` (signed fraction)."""
    c = np.asarray(c, dtype=np.float64)
    return dcos_equilateral_abs(c) / np.sqrt((1.0 + c) / 2.0)


# --------------------------------------------------------------------------
# cosine of the step angle


def _one_minus_cos(psi):
    """``1 - cos psi = 2 sin**2(psi/2)`` without cancellation (float64 array)."""
    return 2.0 * np.sin(np.asarray(psi, dtype=np.float64) / 2.0) ** 2


def _step_angle(one_minus_c):
    """``acos(1 - e)`` for ``e = 1 - c`` in ``[0, 2]``, radians, full precision."""
    return 2.0 * np.arcsin(np.sqrt(np.clip(one_minus_c, 0.0, 2.0) / 2.0))


def formula1_cos(psi, m):
    """Formula (1): ``cos(psi / m) ~ (cos psi - 1) / m**2 + 1``.

    psi : array_like float, radians, span angle ``acos(Na . Nb)`` in ``[0, pi]``.
    m : array_like float or int (broadcast with ``psi``), steps in the span,
        ``>= 1``.
    Returns : ndarray float64, dimensionless approximate step cosine.
    """
    m = np.asarray(m, dtype=np.float64)
    return (np.cos(np.asarray(psi, dtype=np.float64)) - 1.0) / m**2 + 1.0


def formula1_step_error_deg(psi, m):
    """Per-step angle error of formula (1), ``acos(formula1_cos) - psi/m``.

    psi : array_like float, radians, ``[0, pi]``; m : array_like, steps ``>= 1``.
    Returns : ndarray float64, degrees, signed (``< 0``: the step is short).
    """
    m = np.asarray(m, dtype=np.float64)
    psi = np.asarray(psi, dtype=np.float64)
    return np.degrees(_step_angle(_one_minus_cos(psi) / m**2) - psi / m)


def formula1_span_error_deg(psi, m):
    """Angle error at the end of an ``m``-step span under formula (1).

    ``m * formula1_step_error_deg(psi, m)``. As ``m -> inf`` it tends to
    ``-(psi - 2 sin(psi/2)) ~ -psi**3 / 24`` (radians): about ``-0.342 deg``
    at 30 deg and ``-0.807 deg`` at 40 deg.

    psi : array_like float, radians; m : array_like, steps ``>= 1``.
    Returns : ndarray float64, degrees, signed (``< 0``: the span is short).
    """
    return np.asarray(m, dtype=np.float64) * formula1_step_error_deg(psi, m)


def _corrected_one_minus_cos(psi, m):
    x = _one_minus_cos(psi)
    m = np.asarray(m, dtype=np.float64)
    return (x + x**2 / 6.0 + 2.0 * x**3 / 45.0) / m**2


def corrected_cos(psi, m):
    """Step cosine from the series in ``x = 1 - cos psi``.

    ``cos(psi / m) ~ 1 - (x + x**2/6 + 2 x**3/45) / m**2``; the bracket is
    ``psi**2 / 2 + O(x**4)``.

    psi : array_like float, radians, ``[0, pi]``; m : array_like, steps ``>= 1``.
    Returns : ndarray float64, dimensionless approximate step cosine.
    """
    return 1.0 - _corrected_one_minus_cos(psi, m)


def corrected_step_error_deg(psi, m):
    """Per-step angle error of :func:`corrected_cos`, ``acos(c) - psi/m``.

    psi : array_like float, radians; m : array_like, steps ``>= 1``.
    Returns : ndarray float64, degrees, signed.
    """
    psi = np.asarray(psi, dtype=np.float64)
    m = np.asarray(m, dtype=np.float64)
    return np.degrees(_step_angle(_corrected_one_minus_cos(psi, m)) - psi / m)


def corrected_span_error_deg(psi, m):
    """Angle error at the end of an ``m``-step span under :func:`corrected_cos`.

    ``m * corrected_step_error_deg(psi, m)``; for long spans about
    ``-0.0005 deg`` at 30 deg and ``-0.004 deg`` at 40 deg. Short spans add
    ``+psi**3 / (24 m**2)`` from the dropped ``psi**4 / m**4`` term of
    ``1 - cos(psi/m)``.

    psi : array_like float, radians; m : array_like, steps ``>= 1``.
    Returns : ndarray float64, degrees, signed.
    """
    return np.asarray(m, dtype=np.float64) * corrected_step_error_deg(psi, m)


# --------------------------------------------------------------------------
# figures




def paper_figures(out_dir) -> dict[str, float]:
    """Write the three error plots as PNG files and return the key numbers.

    out_dir : str or Path, created if missing. Files written:
        ``fig2_formula1_error.png`` (|span error| of formula (1) and of the
        corrected series, degrees, over psi in 0..90 deg),
        ``fig7_delta.png`` (Delta and the exact worst case, degrees, over psi
        in 0..60 deg) and ``fig8_cosine_error.png`` (|Dcos| and |dcos| in %
        over cos psi in [0.5, 1]).

    Returns : dict of float, all angles in degrees:
        ``delta_30_deg``, ``delta_39_deg``, ``delta_60_deg`` (:func:`delta_deg`),
        ``delta_equilateral_30_deg`` (exact worst case at 30 deg),
        ``dcos_rel_077_percent`` (:func:`dcos_rel` at ``c = 0.77``, signed, %),
        ``dcos_equilateral_rel_077_percent`` (exact, signed, %),
        ``formula1_span_error_{30,40}_deg_m256`` and
        ``corrected_span_error_{30,40}_deg_m256`` (signed, degrees).
    """
    plt = pyplot()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)

    # Fig. 2: span error of formula (1) and of the corrected series
    psi_deg = np.linspace(0.0, 90.0, 721)[1:]
    psi = np.radians(psi_deg)
    fig, ax = plt.subplots(figsize=(7.0, 4.8), dpi=100)
    for m in (2, 4, 8, 16, 64, 256):
        ax.semilogy(psi_deg, np.abs(formula1_span_error_deg(psi, m)), label=f"(1), m = {m}")
    ax.semilogy(
        psi_deg,
        np.abs(corrected_span_error_deg(psi, 256)),
        "k--",
        label="series in 1 - cos psi, m = 256",
    )
    ax.set_xlim(0.0, 90.0)
    ax.set_xlabel("span angle psi (deg)")
    ax.set_ylabel("|angle error at span end| (deg)")
    ax.set_title("Span-end angle error of the step cosine (1) and of the corrected series")
    ax.grid(True, which="both", alpha=0.4)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "fig2_formula1_error.png", format="png")
    plt.close(fig)

    # Fig. 7: Delta over psi
    psi_deg = np.linspace(0.0, 60.0, 601)
    fig, ax = plt.subplots(figsize=(7.0, 4.8), dpi=100)
    ax.plot(psi_deg, delta_deg(psi_deg), label="Delta(psi) = 2 asin(sin(psi/4)/cos(psi/2)) - psi/2")
    ax.plot(
        psi_deg,
        delta_equilateral_deg(psi_deg),
        "--",
        label="exact worst case 2 asin(tan(psi/2)/2) - psi/2",
    )
    d30 = float(delta_deg(30.0))
    ax.plot([30.0], [d30], "ro")
    ax.annotate(
        f"30 deg: {d30:.3f} deg",
        (30.0, d30),
        xytext=(8.0, 1.2),
        arrowprops={"arrowstyle": "->"},
    )
    ax.set_xlim(0.0, 60.0)
    ax.set_xlabel("largest vertex-normal angle psi (deg)")
    ax.set_ylabel("midline angle error (deg)")
    ax.set_title("Worst-case angle error of a constant per-polygon increment")
    ax.grid(True, alpha=0.4)
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    fig.savefig(out / "fig7_delta.png", format="png")
    plt.close(fig)

    # Fig. 8: absolute and relative cosine error over cos psi
    c = np.linspace(0.5, 1.0, 501)
    fig, (ax_a, ax_r) = plt.subplots(1, 2, figsize=(11.0, 4.6), dpi=100)
    ax_a.plot(c, np.abs(dcos_abs(c)), label="|Dcos| (bound)")
    ax_a.plot(c, np.abs(dcos_equilateral_abs(c)), "--", label="exact worst case")
    ax_r.plot(c, 100.0 * np.abs(dcos_rel(c)), label="|dcos| (bound)")
    ax_r.plot(c, 100.0 * np.abs(dcos_equilateral_rel(c)), "--", label="exact worst case")
    for ax, value in ((ax_a, abs(float(dcos_abs(0.77)))), (ax_r, 100 * abs(float(dcos_rel(0.77))))):
        ax.axvline(0.77, color="r", lw=0.8, ls=":")
        ax.plot([0.77], [value], "ro")
        ax.annotate(f"cos psi = 0.77: {value:.4g}", (0.77, value), xytext=(0.8, value * 1.1))
        ax.set_xlim(0.5, 1.0)
        ax.set_xlabel("cos psi")
        ax.grid(True, alpha=0.4)
        ax.legend(fontsize=8)
    ax_a.set_ylabel("|cos psi_s - cos(psi/2)|")
    ax_a.set_title("Absolute cosine error (value is negative)")
    ax_r.set_ylabel("|relative cosine error| (%)")
    ax_r.set_title("Relative cosine error (value is negative)")
    fig.tight_layout()
    fig.savefig(out / "fig8_cosine_error.png", format="png")
    plt.close(fig)

    r30, r40 = np.radians(30.0), np.radians(40.0)
    return {
        "delta_30_deg": float(delta_deg(30.0)),
        "delta_39_deg": float(delta_deg(39.0)),
        "delta_60_deg": float(delta_deg(60.0)),
        "delta_equilateral_30_deg": float(delta_equilateral_deg(30.0)),
        "dcos_rel_077_percent": 100.0 * float(dcos_rel(0.77)),
        "dcos_equilateral_rel_077_percent": 100.0 * float(dcos_equilateral_rel(0.77)),
        "formula1_span_error_30_deg_m256": float(formula1_span_error_deg(r30, 256)),
        "formula1_span_error_40_deg_m256": float(formula1_span_error_deg(r40, 256)),
        "corrected_span_error_30_deg_m256": float(corrected_span_error_deg(r30, 256)),
        "corrected_span_error_40_deg_m256": float(corrected_span_error_deg(r40, 256)),
    }
