"""The whole pipeline: triangle records in, pixel records out."""

from __future__ import annotations

from amaranth.hdl import Module
from amaranth.lib import stream, wiring
from amaranth.lib.wiring import In, Out
from arcshade.model.config import Interpolation, PipelineConfig
from arcshade.model.row_graph import row_latency
from arcshade.model.setup_graph import setup_latency, setup_schedule

from .normalise_unit import NormaliseUnit
from .records import field_at, pixel_layout, span_start_layout
from .row_unit import RowUnit
from .scheduled_unit import ScheduledUnit
from .shading_unit import ShadingUnit
from .span_recurrence import SpanRecurrence
from .triangle_setup import setup_layout, triangle_layout

__all__ = ["TriangleSetup", "Pipeline", "PixelUnits", "pixel_units"]


class TriangleSetup(wiring.Component):
    """The triangle setup: a triangle record in, its setup record (sorted
    vertices, the raster's walkers, per-edge recurrences, the polygon's
    coefficient, row 0's flags) out.

    One :class:`~arcshade.hdl.scheduled_unit.ScheduledUnit` runs the
    setup's graph (:func:`~arcshade.model.setup_graph.triangle_graph`) in a
    modulo schedule: a triangle may enter on every ``setup_interval``-th
    cycle, its record is offered :func:`setup_latency` cycles later, and at
    most ``setup_queue`` triangles are in flight or waiting for the row
    unit. The schedule binds the graph's products to as few multipliers of
    each class as the interval needs, its quotients and roots to pipelined
    digit recurrences, and keeps every cycle's logic within the budget of
    :mod:`arcshade.model.schedule`.

    Parameters
    ----------
    cfg : PipelineConfig
    width, height : the screen (the record holds row 0's flags, which clip
        to it)

    Members
    -------
    i : ``In(stream.Signature(triangle_layout(cfg)))``
    o : ``Out(stream.Signature(setup_layout(cfg)))``
    """

    def __init__(self, cfg: PipelineConfig, width: int, height: int):
        self.cfg = cfg
        self.width = width
        self.height = height
        super().__init__({
            "i": In(stream.Signature(triangle_layout(cfg))),
            "o": Out(stream.Signature(setup_layout(cfg))),
        })

    def elaborate(self, platform):
        cfg, t = self.cfg, self.cfg.timing
        m = Module()
        sched = setup_schedule(cfg, self.width, self.height)
        m.submodules.unit = unit = ScheduledUnit(
            sched, queue=t.setup_queue, latency=setup_latency(cfg, self.width, self.height))
        m.d.comb += [unit.i.valid.eq(self.i.valid), self.i.ready.eq(unit.i.ready),
                     self.o.valid.eq(unit.o.valid), unit.o.ready.eq(self.o.ready)]
        for name in sched.graph.inputs:
            m.d.comb += unit.i.payload[name].eq(field_at(self.i.payload, name))
        for name in sched.graph.outputs:
            m.d.comb += field_at(self.o.payload, name).eq(unit.o.payload[name])
        return m


class Pipeline(wiring.Component):
    """Triangle setup, row unit and span unit, joined by timed queues, with
    the schedule of :func:`arcshade.model.cycles.cycle_model`; for the
    Phong baseline the normalisation unit after the span unit; when
    ``cfg.effects`` shade, the shading unit last. The span
    unit steps only the effects' lanes.

    Parameters
    ----------
    cfg : PipelineConfig
    width, height : the screen (elaboration-time constants)

    Members
    -------
    i : ``In(stream.Signature(triangle_layout(cfg)))`` -- triangle records
    o : ``Out(stream.Signature(pixel_layout(cfg)))`` -- pixel records
    """

    def __init__(self, cfg: PipelineConfig, width: int, height: int):
        row_latency(cfg, width, height)  # a latency below the schedule's: ConfigError
        self.cfg = cfg
        self.width = width
        self.height = height
        super().__init__({
            "i": In(stream.Signature(triangle_layout(cfg))),
            "o": Out(stream.Signature(pixel_layout(cfg))),
        })

    def elaborate(self, platform):
        m = Module()
        cfg = self.cfg
        m.submodules.setup = setup = TriangleSetup(cfg, self.width, self.height)
        m.submodules.rows = rows = RowUnit(cfg, self.width, self.height)
        wiring.connect(m, wiring.flipped(self.i), setup.i)
        wiring.connect(m, setup.o, rows.i)
        pixel_units(m, cfg, rows.o, wiring.flipped(self.o))
        return m


def pixel_units(m: Module, cfg: PipelineConfig, spans_in, pixels_out) -> None:
    """The per-pixel end of the pipeline, into ``m``: the span unit, for the
    Phong baseline the normalisation unit, and when ``cfg.effects`` shade the
    shading unit, from span starts ``spans_in`` to pixel records ``pixels_out``."""
    m.submodules.spans = spans = SpanRecurrence(cfg)
    wiring.connect(m, spans_in, spans.i)
    lanes = spans.o
    if cfg.method.interpolation is Interpolation.PHONG:
        m.submodules.normalise = normalise = NormaliseUnit(cfg)
        wiring.connect(m, lanes, normalise.i)
        lanes = normalise.o
    if cfg.effects.shade:
        m.submodules.shading = shading = ShadingUnit(cfg)
        wiring.connect(m, lanes, shading.i)
        lanes = shading.o
    wiring.connect(m, lanes, pixels_out)


class PixelUnits(wiring.Component):
    """:func:`pixel_units` on its own: what every pixel passes through after
    the row unit (for synthesis: the part that runs one pixel per clock).

    Members
    -------
    i : ``In(stream.Signature(span_start_layout(cfg)))`` -- span starts
    o : ``Out(stream.Signature(pixel_layout(cfg)))`` -- pixel records
    """

    def __init__(self, cfg: PipelineConfig):
        self.cfg = cfg
        super().__init__({
            "i": In(stream.Signature(span_start_layout(cfg))),
            "o": Out(stream.Signature(pixel_layout(cfg))),
        })

    def elaborate(self, platform):
        m = Module()
        pixel_units(m, self.cfg, wiring.flipped(self.i), wiring.flipped(self.o))
        return m
