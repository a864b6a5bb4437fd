"""The row unit: walks a triangle's rows, steps its edge normals, and forms
each row's span start."""

from __future__ import annotations

from amaranth.hdl import Cat, Module, Mux, Signal, Value, signed, unsigned
from amaranth.lib import data, stream, wiring
from amaranth.lib.wiring import In, Out
from arcshade.model.config import OFFSET_RECIP_BITS, Form, Interpolation, Mode, PipelineConfig
from arcshade.model.raster import centre

from .arc import ArcLogic, tiled_product
from .edge_walker import row_flags, span_bounds, walker_layout, walker_next
from .fixed import node
from .records import LANES, coef_layout, diff_format, span_start_layout, state_format
from .stages import pipelined
from .timed_queue import RAM_LEAD, TimedQueue
from .triangle_setup import ROW_BITS, assign, scaled_of, setup_layout

__all__ = ["RowUnit"]


class RowUnit(wiring.Component):
    """Issues the rows of set-up triangles, one every ``row_interval``
    cycles, and a span start for each row with visible pixels.

    Per row it takes the span from the three edge walkers' bounds (the
    raster of :mod:`arcshade.model.raster`, stepped by
    :mod:`arcshade.hdl.edge_walker`), takes the two active edges'
    normals from their recurrences, and forms the span's first normal, first
    step, first ``2p`` values and phase states, as the golden model does.

    Timing: a triangle is taken in a cycle when it is offered and the
    previous triangle's last row was issued at least ``row_interval`` cycles
    before (one cycle, for a triangle without rows); its row 0 is issued in
    that cycle, later rows every ``row_interval`` cycles. A row with visible
    pixels is issued only when the span-start queue (``row_fifo`` entries)
    has room, and its span start is offered on ``o`` ``row_latency`` cycles
    after it was issued; its arithmetic runs in a pipeline that takes all
    but two of those cycles (:class:`RowLogic`).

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
        cur = Signal(layout, reset_less=True)  # read while `busy`
        busy = Signal()  # rows of `cur` remain
        r = Signal(unsigned(ROW_BITS))
        cool = Signal(range(max(ir, 2)))  # cycles until the next take or issue
        take = Signal()
        m.d.comb += take.eq(self.i.valid & ~busy & (cool == 0))
        m.d.comb += self.i.ready.eq(take)

        tri = Signal(layout)  # the triangle of this cycle's row
        r_now = Signal(unsigned(ROW_BITS))
        m.d.comb += [tri.eq(Mux(take, self.i.payload, cur)), r_now.eq(Mux(take, 0, r))]
        has_row = Signal()
        m.d.comb += has_row.eq((take & (self.i.payload.rows != 0)) | (busy & (cool == 0)))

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

        # -- the row's arithmetic, in a block of its own (it changes only
        # when the row does)
        # the record comes `depth` cycles after its row is issued, when the
        # queue's entry for it is due two cycles after that (its entries in
        # block RAM), or one where the latency leaves no more
        depth = max(cfg.timing.row_latency - 1 - RAM_LEAD, 0)
        m.submodules.queue = queue = TimedQueue(span_start_layout(cfg), cfg.timing.row_fifo,
                                                cfg.timing.row_latency - 1, free_on_read=False,
                                                late=depth)
        wiring.connect(m, queue.o, wiring.flipped(self.o))
        m.submodules.logic = logic = RowLogic(cfg, self.width, depth)
        m.d.comb += [logic.tri.eq(tri), logic.r.eq(r_now)]
        m.d.comb += [logic.bounds[e].eq(walk_now[e][0]) for e in range(3)]
        for e in range(3):
            m.d.comb += [logic.edge_n[e][i].eq(now_n[e][0][i]) for i in range(LANES)]
        # with no stages the record comes in the row's own cycle, with its write
        m.d.comb += (queue.late_payload if depth else queue.i.payload).eq(logic.record)

        # -- the row's flags: whether it shows a pixel, and which short edge
        # it uses. The issue handshake and the rings wait for them, so they
        # come from registers, formed a row ahead: a triangle's row 0's in
        # its setup record, each later row's when the row before is issued
        flags = Signal(2)  # (visible, short_is_1) of row `r` of `cur`
        visible, short_is_1 = Signal(), Signal()
        first = Cat(self.i.payload.first_visible, self.i.payload.first_short_is_1)
        m.d.comb += Cat(visible, short_is_1).eq(Mux(take, first, flags))
        m.d.comb += [logic.visible.eq(visible), logic.short_is_1.eq(short_is_1)]

        issue = Signal()
        m.d.comb += [
            queue.i.valid.eq(has_row & visible),
            issue.eq(has_row & (~visible | queue.i.ready)),
            logic.valid.eq(issue),
        ]

        # -- state updates --------------------------------------------------
        with m.If(cool != 0):
            m.d.sync += cool.eq(cool - 1)
        with m.If(take):
            m.d.sync += cur.eq(self.i.payload)
            with m.If(self.i.payload.rows == 0):
                m.d.sync += cool.eq(0)
        with m.If(issue):
            last = r_now + 1 == tri.rows
            m.d.sync += [r.eq(r_now + 1), busy.eq(~last), cool.eq(ir - 1)]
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


class RowLogic(wiring.Component):
    """The arithmetic of one row: the raster's span, the active edges, the
    offsets and the span start, in a pipeline of ``depth`` stages
    (:func:`~arcshade.hdl.stages.pipelined`): ``record`` is that of the row
    whose inputs came ``depth`` cycles before. Rows are issued (``valid``)
    at least ``row_interval`` cycles apart, so stages that far apart share
    their multipliers, and only the records of issued rows are right. The
    row's flags (:func:`~arcshade.hdl.edge_walker.row_flags`) come with its
    inputs: the row unit forms them a row ahead.

    Parameters
    ----------
    cfg : PipelineConfig
    width : the screen's
    depth : the record's latency in cycles

    Members
    -------
    tri : ``In(setup_layout(cfg))``; r : ``In(unsigned(ROW_BITS))`` the row
    valid : ``In(1)`` the row is issued
    bounds : ``In`` the three edge walkers' bounds at the row
    edge_n : ``In`` the three edges' normals at the row
    visible, short_is_1 : ``In(1)`` the row's flags
    record : ``Out(span_start_layout(cfg))``, ``depth`` cycles later
    """

    def __init__(self, cfg: PipelineConfig, width: int, depth: int = 0):
        self.cfg = cfg
        self.width = width
        self.depth = depth
        st = state_format(cfg)
        super().__init__({
            "tri": In(setup_layout(cfg)),
            "r": In(unsigned(ROW_BITS)),
            "valid": In(1),
            "bounds": In(data.ArrayLayout(walker_layout(cfg)["bound"].shape, 3)),
            "edge_n": In(data.ArrayLayout(data.ArrayLayout(signed(st.width), LANES), 3)),
            "visible": In(1),
            "short_is_1": In(1),
            "record": Out(span_start_layout(cfg)),
        })

    def elaborate(self, platform):
        m = Module()
        stages, record, _ = pipelined(self.row_logic, self.depth,
                                      key=("rows", self.cfg, self.width),
                                      interval=self.cfg.timing.row_interval, valid=self.valid)
        m.submodules.stages = stages
        m.d.comb += assign(self.record, record)
        return m

    def row_logic(self, m: Module) -> dict:
        """The record's values, built into ``m``."""
        cfg = self.cfg
        f = cfg.formats
        p = cfg.method.lookahead
        s = f.subpixel_bits
        al = ArcLogic(m, cfg)

        tri = self.tri
        walkers = [tri.edges[e].walk for e in range(3)]
        bounds = [self.bounds[e] for e in range(3)]
        w = self.width
        visible, short_is_1 = self.visible, self.short_is_1
        y = node(m, tri.first_row + self.r)
        py = node(m, centre(y, s))
        # -- the row's span ---------------------------------------------------
        lo, hi = span_bounds(m, walkers, bounds)
        x0 = node(m, Mux(lo < 0, 0, Mux(lo > w, w, lo)))
        x1 = node(m, Mux(hi < 0, 0, Mux(hi > w, w, hi)))

        def short_of(values):
            return [node(m, Mux(short_is_1, values[1][i], values[2][i])) for i in range(LANES)]

        long_left = tri.long_left
        edge_n = [[Value.cast(self.edge_n[e][i]) for i in range(LANES)] for e in range(3)]
        e_short_n = short_of(edge_n)
        n_left = [node(m, Mux(long_left, edge_n[0][i], e_short_n[i])) for i in range(LANES)]
        n_right = [node(m, Mux(long_left, e_short_n[i], edge_n[0][i])) for i in range(LANES)]

        def edge_field(side_is_long, name):
            e1, e2, e0 = tri.edges[1][name], tri.edges[2][name], tri.edges[0][name]
            return node(m, Mux(side_is_long, e0, Mux(short_is_1, e1, e2)))

        def g_at(side_is_long, px):
            ax, ay = edge_field(side_is_long, "ax"), edge_field(side_is_long, "ay")
            dx, dy = edge_field(side_is_long, "dx"), edge_field(side_is_long, "dy")
            # a node per operation: the pipeline may cut between them
            across, down = node(m, px - ax), node(m, py - ay)
            g = node(m, node(m, dy * across) - node(m, dx * down))
            return g, edge_field(side_is_long, "recip")

        shift = OFFSET_RECIP_BITS - f.offset_frac
        g_l, recip_l = g_at(long_left, centre(lo, s))
        d_l = node(m, tiled_product(m, g_l, recip_l) >> shift)

        # -- the span start -------------------------------------------------
        if cfg.method.mode is Mode.PER_TRIANGLE:
            k = scaled_of(tri.k, f.coef_bits)
            d_s = al.short_offset(d_l, scaled_of(tri.inv_m, f.coef_bits))
        else:
            # the right offset only sizes the span's length: formed where it
            # is read, so that no multiplier is shared with a dead product
            g_r, recip_r = g_at(~long_left, centre(hi - 1, s))
            d_r = node(m, tiled_product(m, node(m, -g_r), recip_r) >> shift)
            length = node(m, ((hi - 1 - lo) << f.offset_frac) + d_l + d_r)
            inv = al.scaled(Mux(length < 0, 0, length), -f.offset_frac).recip(m)
            d_s = al.short_offset(d_l, inv)
        if cfg.method.linear:  # the baselines: a straight line, no coefficient
            k = al.no_coefficient()
            n0, d1 = al.linear_start(n_left, n_right, d_s, inv.minimum_one())
            if cfg.method.interpolation is Interpolation.GOURAUD:  # the intensity alone
                n0, d1 = n0[:1], d1[:1]
        else:
            if cfg.method.mode is Mode.PER_SCANLINE:
                k = al.arc_coefficient(al.chord_x(n_left, n_right), inv.minimum_one())
            n0, d1 = al.arc_start(n_left, n_right, d_s, k, c=al.dot(n_left, n_right))
        if cfg.projects_lanes:  # the span steps N.V, not N
            words = cfg.effects.lane_words(f.normal).tolist()
            n0, d1 = al.project(n0, words), al.project(d1, words)
        c1, cp = al.recurrence_coefficients(k)
        init, phase = al.prologue(n0, d1, c1)
        return {
            "tri": tri.tri, "y": y, "x": lo, "steps": Mux(visible, x1 - lo, 0),
            "hidden": x0 - lo, "init": init, "phase": phase,
            "coef": al.prepare(cp if p > 1 else c1),
        }
