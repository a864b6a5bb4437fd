"""What a scene asks the pipeline to compute: its lanes and shading units.

The span recurrence is linear in its state, so it can step any projection
``N.V`` of the normal as well as the normal itself. A scene without lights
needs the normal's three components. A lit scene needs only what its shading
terms read: ``N.L`` per light for diffuse, ``N.H`` per light for Blinn
specular (``H`` halfway between the light and the viewer along ``+z``).
Each distinct vector becomes a *lane* of its own: the row unit projects a
span's first normal and step onto it, and the span unit steps the lane.
A one-light diffuse scene steps one lane instead of three.

:class:`Effects` is the elaboration-time description that the golden model
(:func:`arcshade.model.golden.golden`), the cycle model and the RTL
(:mod:`arcshade.hdl`) all read from :class:`~arcshade.model.config.PipelineConfig`.
:func:`scene_effects` derives it from a scene; :func:`all_effects` gives the
full set that ``arcshade run --effects all`` forces for comparison (three
normal lanes, dot products per pixel, every unit).

The shading unit's words (``docs/design.md``, "Shading unit"), with
``F = normal_frac``:

* lane values and dot products: ``sfix(1, F)``, clamped to ``[0, 1]``;
* the power ``max(N.H, 0) ** s`` by repeated squaring, each product rounded
  to ``F`` bits (one pipeline stage per bit of ``s``);
* weights ``255 w`` as unsigned words with :data:`WEIGHT_FRAC` fraction bits
  (``w`` = light intensity times the material coefficient, at most
  :data:`MAX_WEIGHT`), ambient ``255 a`` with ``F + WEIGHT_FRAC``;
* the intensity ``floor(255 (a + sum w P) + 1/2)`` clamped to ``[0, 255]``.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from .errors import InputError
from .fixed import FixedFormat, Rounding, shift_round

__all__ = [
    "EFFECT_CHOICES",
    "INTENSITY_BITS",
    "MAX_POWER",
    "MAX_LIGHTS",
    "MAX_WEIGHT",
    "WEIGHT_FRAC",
    "Effects",
    "LaneMode",
    "Term",
    "all_effects",
    "scene_effects",
    "INTENSITY_OUTPUT",
    "shade_float",
    "shade_value",
    "shade_words",
    "vertex_intensities",
]

#: fraction bits of the shading weights ``255 w``
WEIGHT_FRAC = 12
#: bits of the output intensity
INTENSITY_BITS = 8
#: the largest specular exponent the shading unit raises to
MAX_POWER = 1024
#: the largest weight (light intensity times coefficient) a term holds: a
#: term above it is at full intensity wherever its factor exceeds 1/256
MAX_WEIGHT = 256.0

#: the most lights a scene may have: two terms each, and the shading unit's
#: sum of ``2 * MAX_LIGHTS`` products of ``2 * 28``-bit words stays in int64
MAX_LIGHTS = 16

#: ``--effects``: derive them from the scene, or force the full set
EFFECT_CHOICES = ("scene", "all")

#: the viewer's direction, screen space (the halfway vector's other half)
VIEWER = (0.0, 0.0, 1.0)


class LaneMode(enum.StrEnum):
    """What the span unit's lanes hold."""

    NORMAL = "normal"  #: the normal's x, y, z (dot products per pixel, if shaded)
    DOTS = "dots"  #: one projection ``N.V`` per distinct shading vector


@dataclass(frozen=True)
class Term:
    """One shading term ``weight * max(N.vector, 0) ** power``.

    kind : ``"diffuse"`` or ``"specular"``; light : the light's index
    vector : (3,) unit vector, screen space (``L`` or ``H``)
    weight : light intensity times the material coefficient
    power : 1 for diffuse, the shininess for specular
    """

    kind: str
    light: int
    vector: tuple
    weight: float
    power: int

    @property
    def name(self) -> str:
        if self.kind == "intensity":
            return "I"
        return f"N.{'L' if self.kind == 'diffuse' else 'H'}{self.light}"


@dataclass(frozen=True)
class Effects:
    """The lanes and shading units the pipeline is elaborated with.

    shade : the pipeline ends in the shading unit and outputs an 8-bit
        intensity beside its lanes (``False``: it outputs normals)
    lanes : :class:`LaneMode`
    ambient : the ambient term (``0``: no ambient unit)
    terms : tuple of :class:`Term`
    """

    shade: bool = False
    lanes: LaneMode = LaneMode.NORMAL
    ambient: float = 0.0
    terms: tuple = ()

    def __post_init__(self):
        object.__setattr__(self, "lanes", LaneMode(self.lanes))
        object.__setattr__(self, "terms", tuple(
            t if isinstance(t, Term) else Term(**{**t, "vector": tuple(t["vector"])})
            for t in self.terms))
        if self.lanes is LaneMode.DOTS and not self.terms:
            raise InputError("effects: dot-product lanes need at least one shading term")
        for t in self.terms:
            if not 1 <= t.power <= MAX_POWER:
                raise InputError(f"effects: {t.name}: power {t.power} is outside [1, {MAX_POWER}]")

    # -- lanes -------------------------------------------------------------
    @property
    def lane_vectors(self) -> np.ndarray:
        """(L, 3) float64 the lanes' directions (the axes for normal lanes;
        terms that read the same vector share its lane)."""
        if self.lanes is LaneMode.NORMAL:
            return np.eye(3)
        out = []
        for t in self.terms:
            if t.vector not in out:
                out.append(t.vector)
        return np.array(out, dtype=np.float64)

    @property
    def lane_count(self) -> int:
        return len(self.lane_vectors)

    @property
    def lane_names(self) -> list[str]:
        if self.lanes is LaneMode.NORMAL:
            return ["N.x", "N.y", "N.z"]
        names = [[] for _ in range(self.lane_count)]
        for t, lane in zip(self.terms, self.term_lanes, strict=True):
            names[lane].append(t.name)
        return ["=".join(n) for n in names]

    @property
    def term_lanes(self) -> tuple:
        """Each term's lane (dot lanes only)."""
        vecs = [tuple(v) for v in self.lane_vectors.tolist()]
        return tuple(vecs.index(tuple(float(c) for c in t.vector)) for t in self.terms)

    def lane_words(self, normal: FixedFormat) -> np.ndarray:
        """(L, 3) int64 the lane directions in the normal format."""
        return normal.quantise(self.lane_vectors)

    def term_words(self, normal: FixedFormat) -> np.ndarray:
        """(K, 3) int64 each term's vector in the normal format."""
        vecs = np.array([t.vector for t in self.terms], dtype=np.float64).reshape(-1, 3)
        return normal.quantise(vecs)

    # -- shading -----------------------------------------------------------
    @property
    def units(self) -> list[str]:
        """The shading units elaborated: ambient, diffuse, specular."""
        if not self.shade:
            return []
        kinds = {t.kind for t in self.terms}
        return [u for u in ("ambient", "diffuse", "specular", "intensity")
                if (u == "ambient" and self.ambient > 0) or u in kinds]

    @property
    def power_bits(self) -> int:
        """Squaring stages of the power unit (the longest exponent's bits)."""
        return max((t.power.bit_length() for t in self.terms), default=1)

    @property
    def shade_latency(self) -> int:
        """Cycles the shading unit adds to every pixel: one for the dot
        products and clamp, one per squaring stage, one for the weighted sum."""
        return 2 + self.power_bits if self.shade else 0

    def weight_words(self) -> np.ndarray:
        """(K,) int64 ``255 w`` with :data:`WEIGHT_FRAC` fraction bits."""
        w = np.array([min(t.weight, MAX_WEIGHT) for t in self.terms], dtype=np.float64)
        return np.floor(255.0 * w * (1 << WEIGHT_FRAC) + 0.5).astype(np.int64)

    def ambient_word(self, normal_frac: int) -> int:
        """``255 a`` with ``normal_frac + WEIGHT_FRAC`` fraction bits."""
        a = min(self.ambient, MAX_WEIGHT)
        return int(np.floor(255.0 * a * 2.0 ** (normal_frac + WEIGHT_FRAC) + 0.5))

    # -- report and files --------------------------------------------------
    def describe(self) -> dict:
        return {"lanes": self.lane_count, "lane_kind": self.lanes.value,
                "lane_names": self.lane_names, "units": self.units,
                "shade_latency": self.shade_latency}

    def to_dict(self) -> dict:
        return {"shade": self.shade, "lanes": self.lanes.value, "ambient": self.ambient,
                "terms": [{"kind": t.kind, "light": t.light, "vector": list(t.vector),
                           "weight": t.weight, "power": t.power} for t in self.terms]}

    @classmethod
    def from_dict(cls, data: dict, where: str = "effects") -> Effects:
        """The effects of a configuration's ``[effects]`` table (as
        :meth:`to_dict` writes it), every value checked: a wrong one raises
        :class:`InputError` naming its key."""
        _known_keys(data, {"shade", "lanes", "ambient", "terms"}, where)
        shade = data.get("shade", False)
        if not isinstance(shade, bool):
            raise InputError(f"{where}.shade: expected true or false, got {shade!r}")
        lanes = data.get("lanes", "normal")
        if lanes not in tuple(LaneMode):
            raise InputError(f"{where}.lanes: expected one of "
                             f"{', '.join(m.value for m in LaneMode)}, got {lanes!r}")
        ambient = _weight(data.get("ambient", 0.0), f"{where}.ambient")
        terms = data.get("terms", [])
        if not isinstance(terms, list) or not all(isinstance(t, dict) for t in terms):
            raise InputError(f"{where}.terms: expected an array of tables")
        return cls(shade, lanes, ambient,
                   tuple(_term(t, f"{where}.terms[{i}]") for i, t in enumerate(terms)))


#: the kinds of shading term
TERM_KINDS = ("diffuse", "specular", "intensity")
#: how far from 1 a term's vector's length may be: the vectors are unit
#: vectors in float64, and a table written by :meth:`Effects.to_dict` gives
#: them back to the last bit
UNIT_TOLERANCE = 1e-9


def _known_keys(data: dict, known: set, where: str, required: bool = False) -> None:
    for k in data:
        if k not in known:
            raise InputError(f"{where}.{k}: unknown key (expected one of "
                             f"{', '.join(sorted(known))})")
    missing = sorted(known - set(data)) if required else []
    if missing:
        raise InputError(f"{where}: missing {', '.join(missing)}")


def _real(value) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and np.isfinite(value)


def _weight(value, where: str) -> float:
    if not _real(value) or value < 0:
        raise InputError(f"{where}: expected a finite number >= 0, got {value!r}")
    return float(value)


def _integer(value, lo: int, hi: int, where: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise InputError(f"{where}: expected an integer in [{lo}, {hi}], got {value!r}")
    return value


def _term(t: dict, where: str) -> Term:
    _known_keys(t, {"kind", "light", "vector", "weight", "power"}, where, required=True)
    if t["kind"] not in TERM_KINDS:
        raise InputError(f"{where}.kind: expected one of {', '.join(TERM_KINDS)}, "
                         f"got {t['kind']!r}")
    v = t["vector"]
    if not (isinstance(v, list) and len(v) == 3 and all(map(_real, v))
            and abs(float(np.linalg.norm(v)) - 1.0) <= UNIT_TOLERANCE):
        raise InputError(f"{where}.vector: expected a unit vector of 3 finite numbers, "
                         f"got {v!r}")
    return Term(t["kind"], _integer(t["light"], 0, MAX_LIGHTS - 1, f"{where}.light"),
                tuple(float(c) for c in v), _weight(t["weight"], f"{where}.weight"),
                _integer(t["power"], 1, MAX_POWER, f"{where}.power"))


# --------------------------------------------------------------------------
# from a scene


def _terms(scene, every_unit: bool) -> tuple:
    from .scene_file import Material

    mat = scene.material if scene.material is not None else Material()
    view = np.array(VIEWER)
    terms = []
    for i, (light, strength) in enumerate(zip(scene.lights, scene.intensities, strict=True)):
        light = np.asarray(light, dtype=np.float64)
        if every_unit or (mat.diffuse > 0 and strength > 0):
            terms.append(Term("diffuse", i, tuple(light.tolist()),
                              float(strength * mat.diffuse), 1))
        if every_unit or (mat.specular > 0 and strength > 0):
            h = light + view
            norm = np.linalg.norm(h)
            # a light straight behind the viewer has no halfway vector: its
            # highlight is nowhere on a visible surface
            h = h / norm if norm > 1e-12 else view
            terms.append(Term("specular", i, tuple(h.tolist()),
                              float(strength * mat.specular), _power(mat.shininess)))
    return tuple(terms), float(mat.ambient)


def _power(shininess: float) -> int:
    s = float(shininess)
    if s != int(s) or not 1 <= s <= MAX_POWER:
        raise InputError(f"material.shininess: {s:g} must be a whole number in "
                         f"[1, {MAX_POWER}] (the shading unit raises by repeated squaring)")
    return int(s)


def scene_effects(scene) -> Effects:
    """What ``scene`` (a :class:`~arcshade.model.scenes.ScreenTriangles`)
    calls for: normal lanes and no shading without lights; else one lane
    per distinct vector its terms read (when that is fewer than the normal's
    three components), and only the units they use."""
    if len(scene.lights) == 0:
        return Effects()
    terms, ambient = _terms(scene, every_unit=False)
    if not terms:  # lights of no strength: ambient alone reads no lane
        return Effects(True, LaneMode.NORMAL, ambient, ())
    dots = Effects(True, LaneMode.DOTS, ambient, terms)
    # three or more vectors: stepping the normal's three components and
    # forming the dot products per pixel takes fewer lanes
    return dots if dots.lane_count < 3 else Effects(True, LaneMode.NORMAL, ambient, terms)


def all_effects(scene) -> Effects:
    """The full set for comparison: three normal lanes, and for a lit scene
    the dot products, diffuse, specular and ambient units of every light."""
    if len(scene.lights) == 0:
        return Effects()
    terms, ambient = _terms(scene, every_unit=True)
    return Effects(True, LaneMode.NORMAL, ambient, terms)


# --------------------------------------------------------------------------
# the shading unit, bit-true


def shade_words(lanes, effects: Effects, normal_frac: int, rounding: Rounding) -> np.ndarray:
    """The shading unit on ``(P, L)`` int64 lane words ``sfix(1, F)``:
    ``(P,)`` int64 8-bit intensities (see the module docstring)."""
    lanes = np.asarray(lanes, dtype=np.int64)
    f = normal_frac
    one = np.int64(1) << f
    if effects.lanes is LaneMode.NORMAL:
        # per-pixel dot products with the terms' vectors: exact products, one rounding
        dots = shift_round(lanes @ effects.term_words(FixedFormat(True, 1, f)).T, f, rounding)
    else:
        dots = lanes[:, list(effects.term_lanes)]
    base = np.clip(dots, 0, one)
    powers = np.array([t.power for t in effects.terms], dtype=np.int64)
    result = np.full_like(base, one)
    first = np.ones(len(effects.terms), dtype=bool)  # the result is still 1
    for bit in range(effects.power_bits):
        use = ((powers >> bit) & 1).astype(bool)
        product = shift_round(result * base, f, rounding)
        result = np.where(use & first, base, np.where(use, product, result))
        first &= ~use
        if bit + 1 < effects.power_bits:
            base = shift_round(base * base, f, rounding)
    acc = effects.ambient_word(f) + result @ effects.weight_words() if len(effects.terms) else \
        np.full(len(lanes), effects.ambient_word(f), dtype=np.int64)
    total = shift_round(np.asarray(acc, dtype=np.int64), f + WEIGHT_FRAC, Rounding.HALF_UP)
    return np.clip(total, 0, (1 << INTENSITY_BITS) - 1)


def shade_value(normals, effects: Effects) -> np.ndarray:
    """The terms in float64 on ``(P, 3)`` normals (normalised first):
    ``(P,)`` float64 ``a + sum w max(N.V, 0)**s``, unclamped."""
    n = np.asarray(normals, dtype=np.float64)
    n = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    i = np.full(len(n), min(effects.ambient, MAX_WEIGHT))
    for t in effects.terms:
        i += min(t.weight, MAX_WEIGHT) * np.clip(n @ np.asarray(t.vector), 0.0, 1.0) ** t.power
    return i


def shade_float(normals, effects: Effects) -> np.ndarray:
    """The same terms in float64 on ``(P, 3)`` normals (normalised first):
    ``(P,)`` float64 intensities ``floor(255 i + 1/2)`` clamped to ``[0, 255]``,
    the reference the shading unit is measured against."""
    return np.clip(np.floor(255.0 * shade_value(normals, effects) + 0.5), 0, 255)


#: the Gouraud baseline's output stage: its one lane is the intensity, which
#: the shading unit scales to 8 bits (``floor(255 I + 1/2)``, clamped)
INTENSITY_OUTPUT = Effects(True, LaneMode.DOTS, 0.0,
                           (Term("intensity", 0, (1.0, 0.0, 0.0), 1.0, 1),))


def vertex_intensities(normals, effects: Effects) -> np.ndarray:
    """The Gouraud baseline's front end: ``(T, 3, 3)`` unit vertex normals
    shaded in float64 by ``effects``' terms and clamped to ``[0, 1]``,
    as ``(T, 3, 3)`` "normals" ``(I, 0, 0)`` for the pipeline to interpolate
    (the front end rounds them to ``sfix(1, normal_frac)`` like normals)."""
    n = np.asarray(normals, dtype=np.float64)
    i = np.clip(shade_value(n.reshape(-1, 3), effects), 0.0, 1.0).reshape(n.shape[:2])
    out = np.zeros(n.shape, dtype=np.float64)
    out[..., 0] = i
    return out
