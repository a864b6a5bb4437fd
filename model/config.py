"""The pipeline configuration: every word length, mode and timing parameter.

One :class:`PipelineConfig` drives the golden model, the float algorithm, the
cycle model and (in :mod:`arcshade.hdl`) the elaborated RTL. It loads from
TOML (see ``docs/config.md`` and ``model/default.toml``); unknown keys, wrong
types and impossible word lengths are refused with a :class:`ConfigError`
naming the file, the key and the problem.
"""

from __future__ import annotations

import dataclasses
import enum
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from .effects import INTENSITY_OUTPUT, Effects, LaneMode
from .errors import InputError, read_input, shown, shown_key
from .fixed import FixedFormat, Rounding, WidthError, check_width

__all__ = ["ConfigError", "Mode", "SetupFormula", "Form", "StartStep", "Interpolation",
           "PipelineConfig", "FRONT_END_ONLY"]

#: screen coordinates are unsigned with this many integer bits (4096 pixels)
COORD_INT_BITS = 12
#: fraction bits of the per-edge reciprocal used to form pixel offsets
OFFSET_RECIP_BITS = 40


class ConfigError(InputError):
    """A configuration value is missing, mistyped or impossible."""


class Mode(enum.StrEnum):
    """Where the step coefficient comes from."""

    PER_TRIANGLE = "per-triangle"  #: once per polygon, from its longest scanline (the seed)
    PER_SCANLINE = "per-scanline"  #: once per row, from the row's own angle and length


class SetupFormula(enum.StrEnum):
    """How ``k = 2 (1 - cos(psi/m))`` is formed from ``x = 1 - cos psi``."""

    PAPER = "paper"  #: formula (1): ``k = 2 x / m**2``
    CORRECTED = "corrected"  #: ``k = 2 (x + x**2/6 + 2 x**3/45) / m**2``
    EXACT = "exact"  #: float64 only: ``k = 2 (1 - cos(acos(1 - x)/m))``


class Form(enum.StrEnum):
    """The recurrence's arithmetic form."""

    DIRECT = "direct"  #: ``N(t+1) = 2c N(t) - N(t-1)``
    DIFFERENCE = "difference"  #: ``D(t+1) = D(t) - k N(t)``, ``N(t+1) = N(t) + D(t+1)``


class StartStep(enum.StrEnum):
    """How the first normal and step of an arc are formed."""

    SERIES = "series"  #: second-order series in ``d phi``: the hardware's choice
    EXACT = "exact"  #: float64 only: exact trigonometry (an error-budget reference)


class Interpolation(enum.StrEnum):
    """What the pipeline interpolates, and how: the method or a baseline."""

    ARC = "arc"  #: the normal along great-circle arcs, by the recurrence (the method)
    #: baseline, classic Phong: the normal linearly, then normalised per pixel
    PHONG = "phong"
    #: baseline, Gouraud: the intensity, shaded per vertex by the front end, linearly
    GOURAUD = "gouraud"


def _enum(kind, value, where):
    try:
        return kind(value)
    except ValueError:
        choices = ", ".join(repr(m.value) for m in kind)
        raise ConfigError(f"{where}: {shown(value)} is not one of {choices}") from None


class _Coerced:
    """Accept enum fields as their string values (``Method(mode="per-scanline")``)."""

    def __post_init__(self):
        for f in dataclasses.fields(self):
            default = f.default
            value = getattr(self, f.name)
            if isinstance(default, enum.Enum) and not isinstance(value, type(default)):
                object.__setattr__(self, f.name, _enum(type(default), value, f.name))


@dataclass(frozen=True)
class Formats(_Coerced):
    """Word lengths.

    normal_frac : fraction bits of the normals entering and leaving the
        pipeline (signed, one integer bit: ``sfix(1, normal_frac)``).
    guard_bits : extra fraction bits of the recurrence state, the edge state
        and the setup cosines (``state_frac = normal_frac + guard_bits``).
    diff_guard_bits : further fraction bits of the difference ``D`` of the
        difference form (``state_frac + diff_guard_bits``).
    coef_bits : significant bits of the scaled words (``k``, ``sin phi``,
        reciprocals): mantissa plus per-triangle exponent.
    offset_frac : fraction bits of pixel/row offsets and span lengths.
    subpixel_bits : fraction bits of screen-space vertex coordinates.
    rounding : rounding of every product and shift in the datapath.
    """

    normal_frac: int = 15
    guard_bits: int = 8
    diff_guard_bits: int = 8
    coef_bits: int = 18
    offset_frac: int = 12
    subpixel_bits: int = 4
    rounding: Rounding = Rounding.HALF_UP

    @property
    def state_frac(self) -> int:
        return self.normal_frac + self.guard_bits

    @property
    def normal(self) -> FixedFormat:
        return FixedFormat(True, 1, self.normal_frac)

    @property
    def state(self) -> FixedFormat:
        return FixedFormat(True, 1, self.state_frac)

    @property
    def coord(self) -> FixedFormat:
        return FixedFormat(True, COORD_INT_BITS, self.subpixel_bits)


@dataclass(frozen=True)
class Method(_Coerced):
    """The algorithm's options.

    mode, setup, form, start : see :class:`Mode`, :class:`SetupFormula`,
        :class:`Form`, :class:`StartStep`.
    lookahead : the span recurrence's loop is split into this many interleaved
        phases (each steps ``lookahead`` pixels with coefficient ``k_p``), so
        that the loop-carried multiply may take ``lookahead`` clock cycles.
    subdivide_below : a triangle whose ``cos psi`` (the least pairwise cosine
        of its vertex normals) is below this is flagged for subdivision.
    subdivide_depth : the front end splits a flagged triangle into four, and
        its parts again, at most this many levels (``0``: flag only).
    interpolation : :class:`Interpolation`; the baselines step each edge
        and span linearly (the recurrence with ``k = 0``), by each span's
        own length, so they need ``mode = "per-scanline"``.
    """

    mode: Mode = Mode.PER_TRIANGLE
    setup: SetupFormula = SetupFormula.PAPER
    form: Form = Form.DIFFERENCE
    start: StartStep = StartStep.SERIES
    lookahead: int = 2
    subdivide_below: float = 0.77
    subdivide_depth: int = 3
    interpolation: Interpolation = Interpolation.ARC

    @property
    def linear(self) -> bool:
        """A baseline: edges and spans are stepped linearly."""
        return self.interpolation is not Interpolation.ARC


@dataclass(frozen=True)
class Timing:
    """The intended RTL's timing, in clock cycles (see ``docs/design.md``).

    setup_cycles : latency of one triangle's setup, from its acceptance to
        its record's offer: 0 (the default) for as many cycles as the
        setup's schedule needs (``model/setup_graph.setup_latency``), or a
        number at least that large.
    setup_interval : cycles between two triangles entering setup.
    setup_queue : triangles in setup or set up and waiting for the row unit.
    row_interval : cycles between two rows leaving the row unit (its edge
        recurrences are loop-carried).
    row_latency : from a row's issue to its span start's offer: 0 (the
        default) for as many cycles as the row unit's schedule needs
        (``model/row_graph.row_latency``), or a number at least that large.
    row_fifo : span starts being formed or queued in front of the span unit.
    pixel_latency : from a span's first step to its first pixel at the output.
    """

    setup_cycles: int = 0
    setup_interval: int = 12
    #: 24: the setup's schedule takes about 200 cycles a triangle, so some
    #: 17 triangles are in flight at a triangle every 12 cycles; with 24
    #: the default scene runs at 1.083 cycles a pixel, with 4 at 1.57
    setup_queue: int = 24
    row_interval: int = 2
    row_latency: int = 0
    #: 96: the row unit's schedule takes about 140 cycles a row, so some 70
    #: rows are in flight at a row every 2 cycles
    row_fifo: int = 96
    pixel_latency: int = 4


#: fields the RTL is not elaborated from: the front end splits flagged
#: triangles up to ``subdivide_depth`` levels before the stream reaches the
#: pipeline (``subdivide_below`` stays: the setup computes the flag itself)
FRONT_END_ONLY = {"method": ("subdivide_depth",)}


@dataclass(frozen=True)
class PipelineConfig:
    formats: Formats = field(default_factory=Formats)
    method: Method = field(default_factory=Method)
    timing: Timing = field(default_factory=Timing)
    #: the lanes and shading units (``arcshade run`` derives them from the scene)
    effects: Effects = field(default_factory=Effects)

    def __post_init__(self):
        self.validate()

    # ------------------------------------------------------------------
    def validate(self, where: str = "config") -> None:
        f, m, t = self.formats, self.method, self.timing
        ranges = {
            "formats.normal_frac": (f.normal_frac, 4, 28),
            "formats.guard_bits": (f.guard_bits, 0, 24),
            "formats.diff_guard_bits": (f.diff_guard_bits, 0, 16),
            "formats.coef_bits": (f.coef_bits, 8, 30),
            "formats.offset_frac": (f.offset_frac, 2, 16),
            "formats.subpixel_bits": (f.subpixel_bits, 1, 8),
            "method.lookahead": (m.lookahead, 1, 16),
            "method.subdivide_depth": (m.subdivide_depth, 0, 8),
            "timing.setup_cycles": (t.setup_cycles, 0, 10_000),
            "timing.setup_interval": (t.setup_interval, 1, 10_000),
            "timing.setup_queue": (t.setup_queue, 1, 1024),
            "timing.row_interval": (t.row_interval, 1, 1000),
            "timing.row_latency": (t.row_latency, 0, 10_000),
            "timing.row_fifo": (t.row_fifo, 1, 1024),
            "timing.pixel_latency": (t.pixel_latency, 1, 1000),
        }
        for key, (v, lo, hi) in ranges.items():
            if not lo <= v <= hi:
                raise ConfigError(f"{where}: {key} = {v} is outside [{lo}, {hi}]")
        if m.lookahead & (m.lookahead - 1):
            raise ConfigError(f"{where}: method.lookahead = {m.lookahead} must be a power of two")
        if f.offset_frac < f.subpixel_bits:
            raise ConfigError(
                f"{where}: formats.offset_frac = {f.offset_frac} must be at least "
                f"formats.subpixel_bits = {f.subpixel_bits} (row offsets are exact)"
            )
        if not 0.0 < m.subdivide_below <= 1.0:
            raise ConfigError(
                f"{where}: method.subdivide_below = {m.subdivide_below} must be in (0, 1]"
            )
        if m.linear and m.mode is not Mode.PER_SCANLINE:
            raise ConfigError(
                f"{where}: method.interpolation = '{m.interpolation.value}' steps each span "
                "by its own length: it needs method.mode = 'per-scanline'"
            )
        if m.interpolation is Interpolation.GOURAUD and \
                self.effects not in (Effects(), INTENSITY_OUTPUT):
            raise ConfigError(
                f"{where}: method.interpolation = 'gouraud' shades at the vertices from the "
                "scene's lights: leave [effects] out (the pipeline only scales the intensity)"
            )
        if m.interpolation is Interpolation.PHONG and self.effects.lanes is not LaneMode.NORMAL:
            raise ConfigError(
                f"{where}: method.interpolation = 'phong' normalises the normal: "
                "it needs effects.lanes = 'normal'"
            )
        for key, fx in (("method.setup", m.setup), ("method.start", m.start)):
            if fx.value == "exact":
                raise ConfigError(
                    f"{where}: {key} = 'exact' is a float64 reference, not a hardware option"
                )
        fs = f.state_frac
        if fs > 28:
            raise ConfigError(
                f"{where}: formats.normal_frac + formats.guard_bits = {fs} (state_frac) "
                "exceeds 28, so squares of state words overflow int64"
            )
        try:
            # magnitudes (sign excluded) of the widest intermediate of each stage
            check_width(2 * (fs + 1) + 2, f"{where}: a dot product of state words ({fs} bits)")
            check_width(f.coef_bits + fs + 3, f"{where}: k * N in the recurrence")
            check_width(2 * f.coef_bits + 2, f"{where}: a scaled-word product or square root")
            check_width((fs + 3) + (fs + 2), f"{where}: 2c * N in the direct form")
            check_width(fs + f.diff_guard_bits + 4, f"{where}: the difference D")
            if f.diff_guard_bits > f.coef_bits - 3:
                raise WidthError(
                    f"{where}: formats.diff_guard_bits = {f.diff_guard_bits} exceeds "
                    f"coef_bits - 3 = {f.coef_bits - 3} (k N would need a left shift)"
                )
            check_width(
                f.offset_frac + 2 + fs + 2, f"{where}: offset * step in the span start"
            )
            coord = COORD_INT_BITS + f.subpixel_bits
            check_width(2 * coord + 2, f"{where}: an edge function")
            check_width(coord + 4 + OFFSET_RECIP_BITS, f"{where}: offset * reciprocal")
        except WidthError as e:
            raise ConfigError(str(e)) from None

    @property
    def projects_lanes(self) -> bool:
        """The row unit projects each span's start onto the effects'
        dot-product lanes (the Gouraud baseline's one lane is its intensity)."""
        return self.effects.lanes is LaneMode.DOTS and \
            self.method.interpolation is not Interpolation.GOURAUD

    # ------------------------------------------------------------------
    def replace(self, **sections) -> PipelineConfig:
        """A copy with fields replaced: ``cfg.replace(formats={'guard_bits': 4})``."""
        new = {}
        for name, changes in sections.items():
            if isinstance(changes, Effects):
                new[name] = changes
            else:
                new[name] = dataclasses.replace(getattr(self, name), **changes)
        return dataclasses.replace(self, **new)

    def to_dict(self) -> dict:
        out = {}
        for sec in dataclasses.fields(self):
            obj = getattr(self, sec.name)
            if isinstance(obj, Effects):
                if obj != Effects():  # the default is left out: configs stay as they were
                    out[sec.name] = obj.to_dict()
                continue
            out[sec.name] = {
                f.name: (v.value if isinstance(v, enum.Enum) else v)
                for f in dataclasses.fields(obj)
                for v in [getattr(obj, f.name)]
            }
        return out

    def rtl_dict(self) -> dict:
        """:meth:`to_dict` without the fields that only the front end reads
        (:data:`FRONT_END_ONLY`): two configurations with equal ``rtl_dict``
        elaborate the same RTL, so built artefacts are keyed by it."""
        out = self.to_dict()
        for section, names in FRONT_END_ONLY.items():
            out[section] = {k: v for k, v in out[section].items() if k not in names}
        return out

    @classmethod
    def from_dict(cls, data: dict, where: str = "config") -> PipelineConfig:
        sections = {}
        kinds = {"formats": Formats, "method": Method, "timing": Timing, "effects": Effects}
        for name, value in data.items():
            if name not in kinds:
                raise ConfigError(
                    f"{where}: unknown section [{shown_key(name)}] "
                    f"(expected one of {', '.join(kinds)})"
                )
            if not isinstance(value, dict):
                raise ConfigError(f"{where}: [{name}] must be a table")
            if name == "effects":
                try:
                    sections[name] = Effects.from_dict(value, f"{where}: effects")
                except InputError as e:
                    raise ConfigError(str(e)) from None
                continue
            sections[name] = _section(kinds[name], value, f"{where}: {name}")
        try:
            return cls(**sections)
        except ConfigError as e:
            raise ConfigError(str(e).replace("config:", f"{where}:", 1)) from None

    @classmethod
    def load(cls, path: str | Path) -> PipelineConfig:
        path = Path(path)
        text = read_input(path, ConfigError)
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as e:
            raise ConfigError(f"{path}: not valid TOML ({e})") from None
        cfg = cls.from_dict(data, str(path))
        cfg.validate(str(path))
        return cfg


def _section(kind, table: dict, where: str):
    known = {f.name: f for f in dataclasses.fields(kind)}
    values = {}
    for key, v in table.items():
        if key not in known:
            raise ConfigError(
                f"{where}.{shown_key(key)}: unknown key (expected one of {', '.join(known)})"
            )
        default = known[key].default
        if isinstance(default, enum.Enum):
            if not isinstance(v, str):
                raise ConfigError(f"{where}.{key}: expected a string, got {type(v).__name__}")
            values[key] = _enum(type(default), v, f"{where}.{key}")
        elif isinstance(default, float):
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ConfigError(f"{where}.{key}: expected a number, got {type(v).__name__}")
            values[key] = float(v)
        else:
            if isinstance(v, bool) or not isinstance(v, int):
                raise ConfigError(f"{where}.{key}: expected an integer, got {type(v).__name__}")
            values[key] = v
    return kind(**values)
