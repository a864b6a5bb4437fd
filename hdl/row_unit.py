"""The row unit: walks a triangle's rows, steps its edge normals, and forms
each row's span start."""

from __future__ import annotations

from amaranth.hdl import Cat, Module, Mux, Signal, signed, unsigned
from amaranth.lib import stream, wiring
from amaranth.lib.wiring import In, Out
from arcshade.model.config import Form, PipelineConfig
from arcshade.model.row_graph import row_latency, row_schedule

from .arc import ArcLogic
from .edge_walker import row_flags, walker_layout, walker_next
from .fixed import node
from .records import LANES, coef_layout, diff_format, field_at, span_start_layout, state_format
from .scheduled_unit import ScheduledUnit
from .triangle_setup import ROW_BITS, setup_layout

__all__ = ["RowUnit"]


class RowUnit(wiring.Component):
    """Issues the rows of set-up triangles, one every ``row_interval``
    cycles, and a span start for each row with visible pixels.

    Per row it takes the span from the three edge walkers' bounds (the
    raster of :mod:`arcshade.model.raster`, stepped by
    :mod:`arcshade.hdl.edge_walker`), takes the two active edges'
    normals from their recurrences, and forms the span's first normal, first
    step, first ``2p`` values and phase states, as the golden model does.

    Timing: rows are issued on a grid of ``row_interval`` cycles from
    reset. A triangle is taken on a grid cycle when it is offered and the
    previous triangle has no rows left to issue; its row 0 is issued in
    that cycle, later rows on the grid cycles after. A row with visible
    pixels is issued only when the span-start queue (``row_fifo`` entries,
    counting the rows whose span starts are still being formed) has room,
    from the cycle after the span unit takes one; its span start is
    offered on ``o`` a cycle before
    :func:`~arcshade.model.row_graph.row_latency` cycles after it was
    issued. The span start is a run of the row graph
    (:func:`~arcshade.model.row_graph.row_graph`) in a
    :class:`~arcshade.hdl.scheduled_unit.ScheduledUnit`, modulo
    ``row_interval``; the edges' recurrences and walkers, which carry from
    row to row, are the unit's own registers.

    Parameters
    ----------
    cfg : PipelineConfig
    width, height : the screen

    Members
    -------
    i : ``In(stream.Signature(setup_layout(cfg)))`` -- set-up triangles
    o : ``Out(stream.Signature(span_start_layout(cfg)))`` -- span starts
    """

    def __init__(self, cfg: PipelineConfig, width: int, height: int):
        self.cfg = cfg
        self.width = width
        self.height = height
        super().__init__({
            "i": In(stream.Signature(setup_layout(cfg))),
            "o": Out(stream.Signature(span_start_layout(cfg))),
        })

    def elaborate(self, platform):
        m = Module()
        cfg = self.cfg
        p = cfg.method.lookahead
        ir = cfg.timing.row_interval
        layout = setup_layout(cfg)
        st = state_format(cfg)
        dfmt = diff_format(cfg) if cfg.method.form is Form.DIFFERENCE else st
        al = ArcLogic(m, cfg)

        # -- control -----------------------------------------------------
        # rows are issued on the grid of the interval, where the row
        # logic's modulo schedule may start a run (a triangle is taken on it
        # too, with its row 0)
        m.submodules.logic = logic = ScheduledUnit(
            row_schedule(cfg, self.width, self.height), queue=cfg.timing.row_fifo,
            latency=row_latency(cfg, self.width, self.height) - 1)  # then the span's first step
        m.d.comb += [self.o.valid.eq(logic.o.valid), logic.o.ready.eq(self.o.ready)]
        for name in logic.sched.graph.outputs:
            m.d.comb += field_at(self.o.payload, name).eq(logic.o.payload[name])
        cur = Signal(layout, reset_less=True)  # read while `busy`
        busy = Signal()  # rows of `cur` remain
        r = Signal(unsigned(ROW_BITS))
        take = Signal()
        m.d.comb += take.eq(self.i.valid & ~busy & logic.on_grid)
        m.d.comb += self.i.ready.eq(take)

        tri = Signal(layout)  # the triangle of this cycle's row
        r_now = Signal(unsigned(ROW_BITS))
        m.d.comb += [tri.eq(Mux(take, self.i.payload, cur)), r_now.eq(Mux(take, 0, r))]
        has_row = Signal()
        m.d.comb += has_row.eq((take & (self.i.payload.rows != 0)) | (busy & logic.on_grid))

        # -- edge recurrences: per edge a ring of p (N, D) slots ----------
        ring_n = [[[Signal(signed(st.width), name=f"e{e}_s{k}_n{i}") for i in range(LANES)]
                   for k in range(p)] for e in range(3)]
        ring_d = [[[Signal(signed(dfmt.width), name=f"e{e}_s{k}_d{i}") for i in range(LANES)]
                   for k in range(p)] for e in range(3)]
        ring_j = [Signal(range(p + 1), name=f"e{e}_j") for e in range(3)]
        now_n, now_d, now_j = [], [], []
        for e in range(3):
            edge = self.i.payload.edges[e]
            now_n.append([[node(m, Mux(take, edge.init[k][i], ring_n[e][k][i]))
                           for i in range(LANES)] for k in range(p)])
            now_d.append([[node(m, Mux(take, 0, ring_d[e][k][i])) for i in range(LANES)]
                          for k in range(p)])
            now_j.append(node(m, Mux(take, 0, ring_j[e])))

        # -- the raster's walkers: each edge's bound at the row -------------
        wl = walker_layout(cfg)
        walk = [(Signal(wl["bound"].shape, name=f"e{e}_bound"),
                 Signal(wl["rem"].shape, name=f"e{e}_rem")) for e in range(3)]
        walk_now = [(node(m, Mux(take, self.i.payload.edges[e].walk.bound, walk[e][0])),
                     node(m, Mux(take, self.i.payload.edges[e].walk.rem, walk[e][1])))
                    for e in range(3)]

        # -- the row's arithmetic: a run of the row graph for each visible row
        for name in logic.sched.graph.inputs:
            kind, *path = name.split(".")
            if kind == "r":
                value = r_now
            elif kind == "bound":
                value = walk_now[int(path[0])][0]
            elif kind == "edge_n":
                value = now_n[int(path[0])][0][int(path[1])]
            elif kind == "short_is_1":
                continue  # below, with the row's flags
            else:
                value = field_at(tri, name)
            m.d.comb += logic.i.payload[name].eq(value)

        # -- the row's flags: whether it shows a pixel, and which short edge
        # it uses. The issue handshake and the rings wait for them, so they
        # come from registers, formed a row ahead: a triangle's row 0's in
        # its setup record, each later row's when the row before is issued
        flags = Signal(2)  # (visible, short_is_1) of row `r` of `cur`
        visible, short_is_1 = Signal(), Signal()
        first = Cat(self.i.payload.first_visible, self.i.payload.first_short_is_1)
        m.d.comb += Cat(visible, short_is_1).eq(Mux(take, first, flags))
        m.d.comb += logic.i.payload.short_is_1.eq(short_is_1)

        # a row without a visible pixel is issued without a run
        issue = Signal()
        m.d.comb += [
            logic.i.valid.eq(has_row & visible),
            issue.eq(has_row & (~visible | logic.i.ready)),
        ]

        # -- state updates --------------------------------------------------
        with m.If(take):
            m.d.sync += cur.eq(self.i.payload)
        with m.If(issue):
            last = r_now + 1 == tri.rows
            m.d.sync += [r.eq(r_now + 1), busy.eq(~last)]
        with m.Elif(take):
            m.d.sync += [r.eq(0), busy.eq(self.i.payload.rows != 0)]

        # every row is issued once, in order: each walker steps to the next,
        # and the next row's flags come from the walkers there
        walkers = [tri.edges[e].walk for e in range(3)]
        nxt = [walker_next(m, walkers[e], *walk_now[e]) for e in range(3)]
        for e in range(3):
            with m.If(issue):
                m.d.sync += [walk[e][0].eq(nxt[e][0]), walk[e][1].eq(nxt[e][1])]
            with m.Elif(take):
                m.d.sync += [walk[e][0].eq(walk_now[e][0]), walk[e][1].eq(walk_now[e][1])]
        next_flags = row_flags(m, cfg, walkers, [b for b, _ in nxt], tri.first_row + r_now + 1,
                               tri.mid_y, self.width)
        with m.If(issue):
            m.d.sync += flags.eq(Cat(*next_flags))
        with m.Elif(take):
            m.d.sync += flags.eq(first)

        # each ring's next (N, D) from its slot 0. Edges 1 and 2 (the short
        # ones) are never served in the same row, so one recurrence datapath
        # serves whichever the row uses; edge 0 (the long one) has its own
        short_coef = Signal(coef_layout(cfg))
        m.d.comb += short_coef.eq(Mux(short_is_1, tri.edges[1].coef, tri.edges[2].coef))

        def of(name, values):
            # per-edge lane vectors: the long edge's, or the row's short edge's
            if name == "long":
                return values[0]
            return [node(m, Mux(short_is_1, values[1][i], values[2][i])) for i in range(LANES)]

        advanced = {}
        for name, coef in {"long": tri.edges[0].coef, "short": short_coef}.items():
            n0 = of(name, [now_n[e][0] for e in range(3)])
            d0 = of(name, [now_d[e][0] for e in range(3)])
            if ir >= 2:
                # the loop's multiply gets a register of its own: slot 0 holds
                # still for row_interval >= 2 cycles before it is used (rows
                # that need it are never issued in a take's cycle), and so do
                # the row and its short edge, which the cycle before an issue
                # already shows
                prods = al.product(of(name, [ring_n[e][0] for e in range(3)]), coef)
                held = [Signal(signed(len(v)), name=f"{name}_prod{i}")
                        for i, v in enumerate(prods)]
                m.d.sync += [h.eq(v) for h, v in zip(held, prods, strict=True)]
                advanced[name] = al.combine(n0, d0, held, coef)
            else:
                advanced[name] = al.step(n0, d0, coef)

        # each ring: keep, or advance if its edge served this row
        for e in range(3):
            edge = tri.edges[e]
            if e == 0:
                served = issue
            elif e == 1:
                served = issue & short_is_1
            else:
                served = issue & ~short_is_1
            new_n, new_d = advanced["long" if e == 0 else "short"]
            j = now_j[e]
            with m.If(served):
                for k in range(p - 1):
                    m.d.sync += [ring_n[e][k][i].eq(now_n[e][k + 1][i]) for i in range(LANES)]
                    m.d.sync += [ring_d[e][k][i].eq(now_d[e][k + 1][i]) for i in range(LANES)]
                with m.If(j < p):
                    # rows p .. 2p-1 come from the prologue, with their phase state
                    for jj in range(p):
                        with m.If(j == jj):
                            m.d.sync += [ring_n[e][p - 1][i].eq(edge.init[jj + p][i])
                                         for i in range(LANES)]
                            m.d.sync += [ring_d[e][p - 1][i].eq(edge.phase[jj][i])
                                         for i in range(LANES)]
                    m.d.sync += ring_j[e].eq(j + 1)
                with m.Else():
                    m.d.sync += [ring_n[e][p - 1][i].eq(new_n[i]) for i in range(LANES)]
                    m.d.sync += [ring_d[e][p - 1][i].eq(new_d[i]) for i in range(LANES)]
            with m.Elif(take):
                for k in range(p):
                    m.d.sync += [ring_n[e][k][i].eq(now_n[e][k][i]) for i in range(LANES)]
                    m.d.sync += [ring_d[e][k][i].eq(0) for i in range(LANES)]
                m.d.sync += ring_j[e].eq(0)
        return m
