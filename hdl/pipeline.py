"""The whole pipeline: triangle records in, pixel records out."""

from __future__ import annotations

from amaranth.hdl import Module, Signal
from amaranth.lib import stream, wiring
from amaranth.lib.wiring import In, Out
from arcshade.model.config import ConfigError, Interpolation, PipelineConfig

from .normalise_unit import NormaliseUnit
from .records import pixel_layout, span_start_layout
from .row_unit import RowUnit
from .shading_unit import ShadingUnit
from .span_recurrence import SpanRecurrence
from .stages import pipelined
from .timed_queue import RAM_LEAD, TimedQueue
from .triangle_setup import (
    EDGE_CYCLES,
    assign,
    setup_layout,
    shared_triangle_setup,
    triangle_layout,
    triangle_setup,
)

__all__ = ["TriangleSetup", "Pipeline", "PixelUnits", "pixel_units"]


class TriangleSetup(wiring.Component):
    """Accepts a triangle every ``timing.setup_interval`` cycles and offers
    its setup record (sorted vertices, per-edge recurrences, the polygon's
    coefficient) ``timing.setup_cycles`` later, with up to
    ``timing.setup_queue`` triangles in flight or waiting.

    An accepted triangle is held in a register. When the timing leaves room
    (``setup_interval >= 3`` and ``setup_cycles >= 4``: the default's 12 and
    40 do), one edge datapath forms the three edges after acceptance, one
    every :attr:`edge_spacing` cycles (4 by default); the edge arithmetic is
    most of the setup's multipliers, so this divides them by nearly three.
    Otherwise three copies form the record in the cycle after acceptance.
    The logic is a pipeline (:func:`~arcshade.hdl.stages.pipelined`) whose
    stages ``edge_spacing`` apart share their multipliers.

    The accepted triangle is written into a :class:`TimedQueue` at once,
    and its record when the logic has formed it, so the stage accepts in
    exactly the cycles a queue written on acceptance would, and offers each
    record ``setup_cycles`` after acceptance. The logic reads a register,
    not the input port, and the row unit reads the queue's entries, not the
    logic.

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

    @property
    def shares_edges(self) -> bool:
        """One edge datapath serves the three edges, one per cycle: the held
        triangle stays for them (``setup_interval >= 3``), and the queue
        behind them keeps a latency of at least one cycle
        (``setup_cycles - 3 >= 1``)."""
        t = self.cfg.timing
        return t.setup_interval >= EDGE_CYCLES and t.setup_cycles > EDGE_CYCLES

    @property
    def edge_spacing(self) -> int:
        """Cycles between the edges that the edge datapath forms: as many as
        leave each edge's inputs that far from every other's, the next
        triangle's too (``3 * spacing <= setup_interval``), so that stages
        as far apart share their multipliers; and a cycle of the latency
        after them. 1 without the shared datapath."""
        t = self.cfg.timing
        if not self.shares_edges:
            return 1
        spacing = t.setup_interval // EDGE_CYCLES
        while (EDGE_CYCLES - 1) * spacing + 1 >= t.setup_cycles:
            spacing -= 1
        return spacing

    def elaborate(self, platform):
        cfg, t = self.cfg, self.cfg.timing
        if t.setup_cycles < 2:
            raise ConfigError(f"timing.setup_cycles = {t.setup_cycles}: the RTL pipeline "
                              "needs at least 2 (the setup's input register)")
        m = Module()
        spacing = self.edge_spacing
        cycles = (EDGE_CYCLES - 1) * spacing + 1 if self.shares_edges else 1
        # the logic's pipeline stages: the latency left after the input
        # register and the edge cycles, less the cycles the queue takes
        # (two where the latency leaves them: its entries in block RAM)
        depth = max(t.setup_cycles - cycles - RAM_LEAD, 0)
        # an accepted triangle is written into the queue at once, and its
        # record `cycles + depth` cycles later, when the logic has formed it
        m.submodules.queue = queue = TimedQueue(setup_layout(cfg), t.setup_queue,
                                                t.setup_cycles, free_on_read=True,
                                                late=cycles + depth)
        held = Signal(triangle_layout(cfg), reset_less=True)  # read while `pending`
        pending = Signal()  # the edge cycles of `held` are running
        step = Signal(range(EDGE_CYCLES))  # the edge they form next
        phase = Signal(range(spacing))  # cycles until they form it
        forming = Signal()  # an edge of `held` is formed in this cycle
        si = t.setup_interval
        cool = Signal(range(max(si, 2)))
        m.d.comb += [
            queue.i.valid.eq(self.i.valid & (cool == 0)),
            self.i.ready.eq((cool == 0) & queue.i.ready),
            forming.eq(pending & (phase == 0)),
        ]
        last = EDGE_CYCLES - 1 if self.shares_edges else 0
        take = self.i.valid & self.i.ready
        with m.If(take):
            m.d.sync += [held.eq(self.i.payload), cool.eq(si - 1), pending.eq(1), step.eq(0),
                         phase.eq(0)]
        with m.Else():
            with m.If(cool != 0):
                m.d.sync += cool.eq(cool - 1)
            with m.If(forming & (step == last)):
                m.d.sync += pending.eq(0)
            with m.Elif(pending & (phase == spacing - 1)):
                m.d.sync += [step.eq(step + 1), phase.eq(0)]
            with m.Elif(pending):
                m.d.sync += phase.eq(phase + 1)

        def logic(lm):
            if self.shares_edges:
                return shared_triangle_setup(lm, cfg, held, step, forming, self.width,
                                             self.height)
            return triangle_setup(lm, cfg, held, self.width, self.height)

        # the cycles that form an edge are `spacing` apart, and the last
        # edge's is `spacing` before the next triangle's first (a triangle
        # every `setup_interval`, the edge datapath used only three times)
        m.submodules.logic, record, _ = pipelined(logic, depth,
                                                   key=("setup", cfg, self.width, self.height),
                                                   interval=spacing if self.shares_edges else si,
                                                   valid=forming)
        m.d.comb += assign(queue.late_payload, record)
        wiring.connect(m, queue.o, wiring.flipped(self.o))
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
        t = cfg.timing
        if t.row_latency < 2:
            raise ConfigError(f"timing.row_latency = {t.row_latency}: the RTL pipeline needs "
                              "at least 2 (the span start's queue)")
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
