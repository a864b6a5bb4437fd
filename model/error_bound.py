"""A derived upper bound on the pipeline's normal error, per triangle.

The budget (:mod:`arcshade.model.budget`) *measures* the error; this module
*bounds* it from a triangle's vertex-normal angle ``psi``, its arc lengths
and the configuration, so that a designer can read off the worst case of a
word length without a scene, and so that the tests can check every measured
pixel against it. The derivation is in ``docs/error-bound.md``; each term
below names the step of the pipeline it covers.

All functions are array-at-a-time: angles in radians (float64), lengths in
steps, any broadcastable shapes in, the broadcast shape out. Errors are
*chord* lengths between normals, which bound the angle between them to first
order; the final figures are converted to degrees.

Approximation part (the float64 algorithm against ideal slerp), from ``psi``
and the setup formula:

* the constant per-polygon increment, ``Delta(psi)`` (``per-triangle`` only);
* the setup formula's span shortfall, ``psi - 2 sin(psi/2)`` for formula (1),
  the series remainder for ``corrected``; the ``nlerp`` far normal of the
  longest scanline (``per-triangle``);
* the second-order start series, ``phi**3 d (1 - d**2) / 6 <= phi**3 / (9 sqrt 3)``
  with ``phi <= psi``;
* edge errors reach a span through its two end normals, and move its pixels
  by at most :data:`ENDPOINT_GAIN` times their size.

Quantisation part (the fixed-point words against float64), from the word
lengths, guard bits and arc lengths:

* vertex normals rounded to ``normal_frac`` bits, outputs rounded back;
* ``1 - cos theta`` rounded to the state LSB (which for tiny angles is most
  of ``theta``: the coefficient may round to zero);
* relative rounding of the ``coef_bits`` words ``k``, ``k_p``, ``sin phi``,
  reciprocals and span lengths (``offset_frac``);
* the start values ``N(0)``, ``D(1)`` at the state LSB; an error in ``D(1)``
  grows linearly along the arc;
* the recurrence's own roundings: ``k N`` at ``D``'s LSB, which ``N``
  accumulates twice (quadratic in the step count), and ``D`` at ``N``'s
  (linear), with ``lookahead`` phases each taking ``1 / p`` of the steps.

The quantisation part is derived for the ``difference`` form. The ``direct``
form holds ``2 cos phi`` to the state LSB, so its step angle is wrong by up to
``u / (4 sin phi)`` per step, which over ``m`` steps of ``psi / m`` grows as
``m**2 u / psi``: :func:`direct_form_excess_rad` gives that term, and the tests
and ``docs/error-bound.md`` show where it breaks this bound.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .bounds import corrected_span_error_deg, delta_rad, formula1_span_error_deg
from .config import Form, Formats, Method, Mode, PipelineConfig, SetupFormula
from .fixed import Rounding
from .geometry import EDGE_ENDS, Frame

__all__ = [
    "ENDPOINT_GAIN",
    "START_SERIES_COEFFICIENT",
    "ErrorBound",
    "approximation_bound_rad",
    "arc_quantisation_bound",
    "recurrence_rounding_bound",
    "direct_form_excess_rad",
    "error_bound",
    "span_sweep",
    "triangle_psi",
]

#: how far a span's pixels move when its two end normals move by ``e`` each:
#: slerp is 1-Lipschitz in each end (geodesic distance); the constant
#: increment of ``per-triangle`` mode adds up to ``e`` more through the
#: direction ``T`` towards the far end (``sin(t phi) / sin(theta) <= 1 + Delta``)
ENDPOINT_GAIN = 3.0

#: ``max_d d (1 - d**2) / 6`` at ``d = 1/sqrt(3)``: the second-order start's
#: remainder ``sin(d phi) - d sin(phi)`` in units of ``phi**3``
START_SERIES_COEFFICIENT = 1.0 / (9.0 * np.sqrt(3.0))

#: ``|N|`` of the state stays below this (unit normals plus the largest error
#: any valid configuration reaches), so per-component bounds scale by it
_NORM = 1.0 + 1.0 / 16.0

_SQRT3 = np.sqrt(3.0)


def _rounding_fraction(rounding: Rounding) -> float:
    """Largest rounding error, in LSBs, of one shift (``1`` when truncating)."""
    return 1.0 if Rounding(rounding) is Rounding.TRUNCATE else 0.5


# --------------------------------------------------------------------------
# approximation


def _setup_shortfall_rad(theta, steps, setup: SetupFormula):
    """The setup formula's angle shortfall over an arc of ``theta`` in
    ``steps`` steps (both formulas' errors grow with the step count towards
    their long-span limit, so ``steps = inf`` gives the supremum)."""
    theta = np.asarray(theta, dtype=np.float64)
    if setup is SetupFormula.EXACT:
        return np.zeros_like(theta)
    f = formula1_span_error_deg if setup is SetupFormula.PAPER else corrected_span_error_deg
    m = np.clip(np.asarray(steps, dtype=np.float64), 1.0, 2.0**20)
    # the corrected series over-shoots short arcs (psi**3 / (24 m**2)): both ends
    return np.radians(np.maximum(np.abs(f(theta, m)), np.abs(f(theta, 1.0))))


def _nlerp_error_rad(psi, weight=None):
    """Angle between ``nlerp`` and slerp at ``weight`` (by default the worst
    weight in ``[0, 1]``) along an arc of ``psi``: the per-triangle setup takes
    the longest scanline's far normal by ``nlerp``."""
    p = np.asarray(psi, dtype=np.float64)
    if weight is None:
        w, p = np.linspace(0.0, 1.0, 129), p[..., None]
    else:
        w = np.asarray(weight, dtype=np.float64)
    ang = np.arctan2(w * np.sin(p), 1.0 - w + w * np.cos(p))
    err = np.abs(ang - w * p)
    return err.max(axis=-1) if weight is None else err


def approximation_bound_rad(psi, method: Method, *, edge_steps=np.inf, span_steps=np.inf,
                            edge_step=None, span_step=None, nlerp_weight=None):
    """Bound on the float64 algorithm's error against ideal slerp.

    psi : array_like float, radians, the triangle's largest vertex-normal
        angle (every edge and span arc lies within it)
    method : the configured :class:`~arcshade.model.config.Method`
    edge_steps, span_steps : the longest edge's rows and the longest span's
        pixels (default: unbounded)
    edge_step, span_step : the largest step angle of an edge, of a span
        (default ``psi``: an arc of one step)
    nlerp_weight : the longest scanline's weight ``dy01 / dy02`` (default:
        the worst)
    Returns : ndarray float64, radians, shape of ``psi``

    ``edge = S(psi, edge_steps) + c edge_step**3``;
    ``span = [Delta(psi) + nlerp(psi)] + S(psi, span_steps) + c span_step**3
    + ENDPOINT_GAIN * edge`` (brackets: ``per-triangle`` only; ``S`` the
    setup formula's shortfall, ``c`` :data:`START_SERIES_COEFFICIENT`).
    """
    psi = np.asarray(psi, dtype=np.float64)
    c = START_SERIES_COEFFICIENT if method.start.value == "series" else 0.0
    edge_step = psi if edge_step is None else edge_step
    span_step = psi if span_step is None else span_step
    edge = _setup_shortfall_rad(psi, edge_steps, method.setup) + c * edge_step**3
    span = _setup_shortfall_rad(psi, span_steps, method.setup) + c * span_step**3
    if method.mode is Mode.PER_TRIANGLE:
        span = span + delta_rad(psi) + _nlerp_error_rad(psi, nlerp_weight)
    return span + ENDPOINT_GAIN * edge


# --------------------------------------------------------------------------
# quantisation


def recurrence_rounding_bound(t, formats: Formats, lookahead: int):
    """Bound on one component of the span state's rounding error after ``t``
    steps of the difference-form recurrence, in units of 1 (a unit normal).

    t : array_like int, steps from ``N(0)``
    formats : word lengths; lookahead : phases ``p``
    Returns : ndarray float64

    ``N(0)`` and ``N(1) = N(0) + D(1)`` are the start words themselves (their
    own errors are the start's), so ``N(t)`` has ``t - 1`` roundings of the
    loop. A rounding error in ``D`` at step ``s`` reaches ``N(t)`` with gain
    ``sin((t-s) phi) / sin(phi) <= t - s``; one in ``N`` with gain at most
    ``1 / cos(phi / 2)``, below ``1.01`` for every step angle the pipeline
    takes. The first ``2p`` values come from the one-step loop; each phase
    then advances ``p`` pixels a step, carrying the prologue's error in its
    first two values (its ``D`` twice, growing linearly).
    """
    t = np.asarray(t, dtype=np.float64)
    r = _rounding_fraction(formats.rounding)
    u = 2.0 ** -formats.state_frac
    ud = u * 2.0 ** -formats.diff_guard_bits
    p = float(lookahead)

    def one_step(n):  # n roundings of the one-step loop
        return r * ud * n * (n + 1) / 2 + 1.01 * r * u * n

    pro = one_step(np.maximum(np.minimum(t, 2 * p - 1) - 1, 0.0))
    s = np.maximum(np.ceil((t - (2 * p - 1)) / p), 0.0)  # phase steps
    phase = one_step(s) + one_step(2 * p - 2) * (1 + 2 * s)
    return np.where(t < 2 * p, pro, phase)


def _coefficient_relative(formats: Formats, method: Method, steps, measured_length: bool):
    """Relative error of the loop coefficient ``k_p`` of an arc of ``steps``:
    ``from_int`` of ``1 - cos``, the reciprocal (one ULP), two products, for
    a ``measured_length`` (a per-scanline span's, from its two edge offsets)
    the length's ``offset_frac`` rounding (twice, as ``k ~ 1/m**2``), and for
    ``lookahead`` ``p`` two more roundings per doubling of ``4 sin**2``.
    Edge lengths and the longest scanline's come from exact integers."""
    ulp = 2.0 ** (1 - formats.coef_bits)
    m = np.maximum(np.asarray(steps, dtype=np.float64), 1.0)
    length = 2.0 * (2.0 * 2.0 ** -formats.offset_frac) / m if measured_length else 0.0
    doublings = int(np.log2(method.lookahead))
    # k's own error is also in the prologue's start values: counted twice
    return 2.0 * (4.0 * ulp + length) + 3.0 * ulp * doublings


def _arc_angle(x):
    """The arc angle of ``x = 1 - cos theta`` (radians; ``x`` clipped to ``[0, 2]``)."""
    return 2.0 * np.arcsin(np.sqrt(np.clip(x, 0.0, 2.0) / 2.0))


def _x_rounding_rad(theta, dx, theta_lo=None):
    """Largest angle error of ``acos(1 - x)`` when ``x = 1 - cos theta`` is off
    by up to ``dx``, for any arc angle in ``[theta_lo, theta]`` (by default
    ``theta`` alone).

    Above ``a = acos(1 - dx)`` the error falls with the angle (``acos(1 - x)``
    is concave in ``x``), so the least angle of the range is the worst. Below
    ``a`` the word is under one rounding step: it rounds to zero, never up,
    and the error is the arc itself, at most ``min(theta, a)``. An arc whose
    angle is below ``a`` is therefore not stepped at all; a span of such arcs
    holds its first normal.
    """
    theta = np.asarray(theta, dtype=np.float64)
    lo = theta if theta_lo is None else np.minimum(np.asarray(theta_lo, np.float64), theta)
    a = _arc_angle(dx)
    x = 2.0 * np.sin(np.maximum(lo, a) / 2.0) ** 2
    above = np.maximum(_arc_angle(x + dx) - _arc_angle(x),
                       _arc_angle(x) - _arc_angle(np.maximum(x - dx, 0.0)))
    return np.where(lo < a, np.minimum(theta, a), above)


def arc_quantisation_bound(theta, steps, formats: Formats, method: Method, *,
                           measured_length: bool = False, coefficient_arc=None):
    """Bound on the chord between an arc's fixed-point and float64 values at
    any of its ``steps`` values, the arc's two end normals being equal in both.

    theta : array_like float, radians, the arc's angle (at most ``pi / 2``)
    steps : array_like int, values on the arc (pixels of a span, rows of an edge)
    measured_length : the arc's length is measured in ``offset_frac`` words
        (per-scanline spans) rather than exact integers
    coefficient_arc : ``(lo, hi)``, radians, the range of the angle of the arc
        the coefficient is set up from (default ``(theta, theta)``): a range
        reaching below one rounding step of ``1 - cos`` may set up no step at all
    Returns : ndarray float64 (a chord of unit normals; radians to first order)
    """
    theta = np.asarray(theta, dtype=np.float64)
    n = np.maximum(np.asarray(steps, dtype=np.float64), 1.0)
    r = _rounding_fraction(formats.rounding)
    u = 2.0 ** -formats.state_frac
    ulp = 2.0 ** (1 - formats.coef_bits)
    corrected = method.setup is SetupFormula.CORRECTED
    # 1 - cos theta: one rounding, three more through the corrected polynomial
    dx = r * u * (4.0 if corrected else 1.0)
    lo, hi = (theta, theta) if coefficient_arc is None else coefficient_arc
    coefficient = _x_rounding_rad(hi, dx, lo) + theta * _coefficient_relative(
        formats, method, n, measured_length)
    # start: the tangent T = Nb - (Na.Nb) Na (two roundings), sin(phi)/|T|
    # (five relative roundings), N(0) (two roundings), D(1) (three)
    tangent = 2.0 * _SQRT3 * r * u * _NORM + theta * 5.0 * ulp
    start = _SQRT3 * r * u * (2.0 + 3.0 * n)
    loop = _SQRT3 * recurrence_rounding_bound(n, formats, method.lookahead) * _NORM
    return coefficient + tangent + start + loop


def direct_form_excess_rad(theta, steps, formats: Formats):
    """What the ``direct`` form adds to :func:`arc_quantisation_bound`:
    ``2 cos phi`` held to the state LSB moves the step angle by up to
    ``r u / (2 sin phi)``, ``steps`` times; and each step's product is
    rounded at the state LSB, not ``D``'s (quadratic growth).

    theta : radians; steps : values on the arc. Returns : radians.
    """
    theta = np.asarray(theta, dtype=np.float64)
    n = np.maximum(np.asarray(steps, dtype=np.float64), 1.0)
    r = _rounding_fraction(formats.rounding)
    u = 2.0 ** -formats.state_frac
    phi = np.maximum(theta / n, 1e-300)
    return n * r * u / (2.0 * np.sin(phi)) + _SQRT3 * r * u * n * (n + 1) / 2


# --------------------------------------------------------------------------
# per triangle


@dataclass(frozen=True)
class ErrorBound:
    """The bound for each triangle of a frame (``T`` triangles, degrees).

    psi_deg : (T,) largest vertex-normal angle
    longest_span, longest_edge : (T,) pixels of its longest span, rows of its
        longest edge
    approximation_deg, quantisation_deg, total_deg : (T,) the bounds
    covers_form : the bound's quantisation part is derived for the
        configured recurrence form (``False`` for ``direct``)
    """

    psi_deg: np.ndarray
    longest_span: np.ndarray
    longest_edge: np.ndarray
    approximation_deg: np.ndarray
    quantisation_deg: np.ndarray
    total_deg: np.ndarray
    covers_form: bool


def _angle(a, b):
    """Angle between ``(..., 3)`` unit vectors, radians, by the half chord."""
    return 2.0 * np.arcsin(np.clip(np.linalg.norm(a - b, axis=-1) / 2.0, 0.0, 1.0))


def triangle_psi(normals) -> np.ndarray:
    """``(T, 3, 3)`` unit normals -> ``(T,)`` largest pairwise angle, radians."""
    n = np.asarray(normals, dtype=np.float64)
    pairs = ((0, 1), (1, 2), (0, 2))
    return np.stack([_angle(n[:, a], n[:, b]) for a, b in pairs], axis=-1).max(
        axis=-1, initial=0.0)


def _longest_scanline(frame: Frame):
    """``(T,)`` the longest scanline's weight ``dy01 / dy02`` along the long
    edge and its length in pixels (the row through the middle vertex)."""
    v = frame.verts.astype(np.float64)
    dy01, dy02 = v[:, 1, 1] - v[:, 0, 1], v[:, 2, 1] - v[:, 0, 1]
    tall = dy02 > 0
    dy = np.where(tall, dy02, 1.0)
    cross = np.abs((v[:, 1, 0] - v[:, 0, 0]) * dy02 - dy01 * (v[:, 2, 0] - v[:, 0, 0]))
    return np.where(tall, dy01 / dy, 0.0), np.where(tall, cross / dy, 0.0) / frame.one


def _shortest_span(frame: Frame, method: Method) -> np.ndarray:
    """``(T,)`` pixels of the arc a span steps along: per triangle the longest
    scanline (its step serves every row), per scanline the shortest visible
    row's edge-to-edge length."""
    if method.mode is Mode.PER_TRIANGLE:
        return _longest_scanline(frame)[1]
    t = frame.triangles
    r = frame.raster
    dy = frame.edge_dy.astype(np.float64) * frame.one
    d_l = frame.g_left / np.maximum(dy[r.tri, frame.left], 1.0)
    d_r = -frame.g_right / np.maximum(dy[r.tri, frame.right], 1.0)
    length = (r.hi - 1 - r.lo) + d_l + d_r
    out = np.full(t, np.inf)
    live = frame.steps > 0
    np.minimum.at(out, r.tri[live], length[live])
    return out


def error_bound(frame: Frame, cfg: PipelineConfig) -> ErrorBound:
    """The derived bound for every triangle of ``frame`` under ``cfg``.

    Valid for ``psi`` up to 90 degrees (the front end splits wider
    triangles); the bound is monotone in ``psi`` and in the arc lengths, so a
    triangle's largest arc values bound all of its arcs.
    """
    f, m = cfg.formats, cfg.method
    t = frame.triangles
    psi = triangle_psi(frame.normals)
    span = np.zeros(t)
    np.maximum.at(span, frame.raster.tri, frame.steps)
    edge = frame.edge_rows.max(axis=1, initial=0).astype(np.float64) if t else np.zeros(0)
    r = _rounding_fraction(f.rounding)
    q_in = _SQRT3 * r * 2.0 ** -f.normal_frac  # one rounded vertex normal
    n = frame.normals
    edge_angle = np.stack([_angle(n[:, a], n[:, b]) for a, b in EDGE_ENDS], axis=-1)
    weight, longest = _longest_scanline(frame)
    # the arcs' angles as the setup sees them: from rounded vertex normals
    # (each within q_in), for the polygon's increment through the rounded,
    # renormalised far normal of the longest scanline as well
    wobble = 2.0 * q_in
    stepped = np.where(frame.edge_rows > 0, edge_angle, np.inf).min(axis=1, initial=np.inf)
    q_edge = 2.0 * q_in + arc_quantisation_bound(
        psi, edge, f, m, coefficient_arc=(np.maximum(np.minimum(stepped, psi) - wobble, 0.0),
                                          psi))
    if m.mode is Mode.PER_TRIANGLE:
        # every span steps by the longest scanline's arc theta_s over its m
        # pixels; no row is wider than that one, so no pixel travels further
        # than theta_s and an error in theta_s reaches each at most once
        far = n[:, 0] + weight[:, None] * (n[:, 2] - n[:, 0])
        far = far / np.maximum(np.linalg.norm(far, axis=-1, keepdims=True), 1e-300)
        theta_s = _angle(n[:, 1], far)
        wobble_s = 3.0 * q_in + 3.0 * _SQRT3 * r * 2.0 ** -f.state_frac
        step_arc = np.minimum(theta_s + wobble_s, psi)
        q_span = arc_quantisation_bound(
            psi, span, f, m, coefficient_arc=(np.maximum(theta_s - wobble_s, 0.0), step_arc))
        # the polygon's step comes from the vertex normals (rounded) through
        # the longest scanline's far normal (rounded, renormalised): a
        # relative error of the increment, at most a whole arc's worth
        q_span = q_span + 2.0 * (2.0 * q_in + 3.0 * _SQRT3 * r * 2.0 ** -f.state_frac
                                 + psi * 4.0 * 2.0 ** (1 - f.coef_bits))
    else:
        # a row's arc may hold any angle up to psi (a row near a vertex holds almost none)
        step_arc = psi
        q_span = arc_quantisation_bound(psi, span, f, m, measured_length=True,
                                        coefficient_arc=(np.zeros_like(psi), psi))
    # the span's start offset is an offset_frac word (the row unit's
    # reciprocal multiply, floor): an error of 2**-P pixels moves every pixel
    # of the span by that times its step angle, which a sliver makes large
    # (the whole arc at most). Per triangle every span steps by the polygon's
    # angle, the longest scanline's arc over its pixels (an arc under one
    # pixel rescales its offsets by the same 1 / m); per scanline a row's
    # own arc, at most psi, over its length
    gradient = step_arc / np.maximum(_shortest_span(frame, m), 1e-300)
    q_offset = np.minimum(2.0 * 2.0 ** -f.offset_frac * gradient, psi)
    quant = q_span + q_offset + ENDPOINT_GAIN * q_edge + q_in  # q_in: the output rounding
    # the largest step angles: an edge's angle over its rows; a span's in
    # per-triangle mode the polygon's (the longest scanline over its length),
    # per scanline at most psi (a sliver's row may hold all of it)
    edge_step = (edge_angle / np.maximum(frame.edge_rows, 1)).max(axis=1, initial=0.0)
    span_step = psi / np.maximum(longest, 1.0) if m.mode is Mode.PER_TRIANGLE else psi
    approx = approximation_bound_rad(psi, m, edge_steps=edge, span_steps=span,
                                     edge_step=edge_step, span_step=span_step,
                                     nlerp_weight=weight)
    return ErrorBound(
        psi_deg=np.degrees(psi),
        longest_span=span,
        longest_edge=edge,
        approximation_deg=np.degrees(approx),
        quantisation_deg=np.degrees(quant),
        total_deg=np.degrees(approx + quant),
        covers_form=m.form is Form.DIFFERENCE,
    )


def span_sweep(cfg: PipelineConfig, lengths, psi_deg: float = 20.0) -> dict:
    """Measured quantisation error and its bound on one long span per length.

    Each span is the one row of a thin triangle through its middle vertex,
    ``L`` pixels long, its end normals ``psi_deg`` apart.

    lengths : sequence of int, span lengths (at most ``4000``)
    Returns : ``{"length": (K,) int, "measured_deg": (K,), "bound_deg": (K,)}``
    """
    from .budget import error_budget
    from .golden import golden
    from .scenes import ScreenTriangles

    lengths = np.asarray(lengths, dtype=np.int64)
    k = lengths.size
    half = np.radians(psi_deg) / 2.0
    y = 4.0 * np.arange(k, dtype=np.float64)[:, None] + np.array([1.6, 2.5, 3.4])
    x = np.stack([np.full(k, 2.0), 2.0 + lengths, np.full(k, 2.0)], axis=-1)
    verts = np.stack([x, y], axis=-1)

    def towards(azimuth_deg, angle):
        a = np.radians(azimuth_deg)
        return np.array([np.sin(angle) * np.cos(a), np.sin(angle) * np.sin(a), np.cos(angle)])

    tri_normals = np.array([towards(0, half), towards(180, half), towards(90, 0.5 * half)])
    scene = ScreenTriangles(int(lengths.max()) + 8, 4 * k + 4, verts,
                            np.broadcast_to(tri_normals, (k, 3, 3)).copy())
    sb = cfg.formats.subpixel_bits
    frame = Frame.build(scene.quantised_verts(sb), scene.normals, scene.width, scene.height, sb)
    gold = golden(frame, cfg)
    budget = error_budget(frame, cfg, gold)
    measured = np.zeros(k)
    np.maximum.at(measured, frame.raster.tri[gold.interp.row], budget.errors["quantisation"])
    return {"length": lengths, "measured_deg": measured,
            "bound_deg": error_bound(frame, cfg).quantisation_deg}
