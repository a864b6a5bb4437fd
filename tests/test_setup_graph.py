"""The setup's arc arithmetic as a graph (model/setup_graph.py) gives the
golden model's integers, edge by edge, in every test configuration."""

from __future__ import annotations

import numpy as np
import pytest
from arcshade.model.config import Form
from arcshade.model.geometry import EDGE_ENDS
from arcshade.model.golden import FixedArith, golden
from arcshade.model.opgraph import evaluate
from arcshade.model.recurrence import arc_prologue, phase_states
from arcshade.model.setup_graph import LANES, edge_graph, prepared

from .conftest import frame_of, random_triangles
from .hard_cases import CONFIGS, stream

SUBPIXEL_BITS = 4


def edge_cases(cfg, frame) -> tuple[dict, dict]:
    """Each flat edge's graph inputs, and the golden model's edge setup."""
    arith = FixedArith(cfg)
    n = arith.normals(frame)
    na = n[:, EDGE_ENDS[:, 0]].reshape(-1, 3)
    nb = n[:, EDGE_ENDS[:, 1]].reshape(-1, 3)
    inputs = {f"na{i}": na[:, i] for i in range(LANES)}
    inputs |= {f"nb{i}": nb[:, i] for i in range(LANES)}
    inputs |= {"dy": frame.edge_dy.reshape(-1), "offset": frame.edge_offset.reshape(-1)}
    arcs = golden(frame, cfg).interp.arcs["edge"]
    want = {f"n0.{i}": arcs.n0[:, i] for i in range(LANES)}
    want |= {f"d1.{i}": arcs.d1[:, i] for i in range(LANES)}
    coef = arcs.coefp if cfg.method.lookahead > 1 else arcs.coef1
    want |= {f"coef.{k}": v for k, v in prepared(coef, cfg).items()}
    if cfg.method.form is Form.DIFFERENCE:
        want |= {"k.mant": arcs.coef1.mant, "k.exp": arcs.coef1.exp}
    ops = arith.ops
    first = arc_prologue(arcs.n0, arcs.d1, cfg.method.form, arcs.coef1, cfg.method.lookahead, ops)
    hi, lo = phase_states(first, cfg.method.form, ops)
    want |= {f"init.{t}.{i}": first[:, t, i] for t in range(first.shape[1]) for i in range(LANES)}
    want |= {f"phase.{j}.{i}": lo[:, j, i] for j in range(lo.shape[1]) for i in range(LANES)}
    return inputs, want


@pytest.mark.parametrize("name", [n for n in CONFIGS], ids=str)
def test_edge_graph_equals_the_golden_model(name):
    cfg, long_span = CONFIGS[name]
    scene = stream(64, 28, long_span, seed=5, count=40)
    rng = np.random.default_rng(11)
    more = random_triangles(rng, 300, 96, 64, min_size=0.3, max_size=60.0, half_angle_deg=40.0)
    for s in (scene, more):
        frame = frame_of(s, SUBPIXEL_BITS)
        g = edge_graph(cfg, SUBPIXEL_BITS, int(frame.edge_dy.max()) + 1)
        inputs, want = edge_cases(cfg, frame)
        # an edge that holds no row centre is never stepped: its words may
        # leave their formats (they wrap, in the RTL too); the others
        # stay within every bound
        rows = frame.edge_rows.reshape(-1) > 0
        got = evaluate(g, {k: v[rows] for k, v in inputs.items()}, check=True)
        for k, v in want.items():
            assert np.array_equal(got[k], v[rows]), k
        evaluate(g, inputs)


@pytest.mark.rtl
def test_scheduled_edge_setup_gives_the_golden_models_words():
    """The edge setup's graph, scheduled and built as logic, gives the
    golden model's edge words for the default scene's edges that hold
    rows, in the cycle its schedule says, under backpressure."""
    from arcshade.model.scene_file import default_scene
    from arcshade.model.schedule import schedule

    from .rtl_util import mismatches, run_unit

    cfg = CONFIGS["default"][0]
    frame = frame_of(default_scene(), SUBPIXEL_BITS)
    coord = cfg.formats.coord
    sched = schedule(edge_graph(cfg, SUBPIXEL_BITS, coord.max_int - coord.min_int))
    inputs, want = edge_cases(cfg, frame)
    rows = np.flatnonzero(frame.edge_rows.reshape(-1) > 0)
    pick = np.random.default_rng(3).choice(rows, size=12, replace=False)
    got, starts, offered = run_unit(sched, {k: v[pick] for k, v in inputs.items()}, pick.size,
                                    seed=5)
    assert mismatches(got, {k: v[pick] for k, v in want.items()}) == []
    assert [o - s for s, o in zip(starts, offered, strict=True)] == [sched.length + 1] * pick.size
