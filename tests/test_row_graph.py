"""The row unit's span start as a graph (model/row_graph.py) and its
schedule: checked, sized by the interval, and the latency the cycle model
and the RTL use. (The graph's words against the golden model's: the whole
pipeline, bit for bit, in tests/test_pipeline.py and tests/test_simulators.py.)"""

from __future__ import annotations

import pytest
from arcshade.model.config import ConfigError, PipelineConfig
from arcshade.model.row_graph import row_graph, row_latency, row_schedule
from arcshade.model.schedule import FEWEST, schedule

from .hard_cases import CONFIGS


@pytest.mark.parametrize("name", list(CONFIGS))
def test_the_row_schedule_is_checked_and_gives_the_latency(name):
    """Each configuration's schedule passes ``check`` (operands before
    use, every cycle within the budget, units reserved modulo the
    interval), and the latency is its length and the cycle in which the
    span unit takes the record."""
    cfg = CONFIGS[name][0]
    sched = row_schedule(cfg, 64, 28)
    sched.check()
    assert sched.ii == cfg.timing.row_interval
    assert row_latency(cfg, 64, 28) == sched.length + 2
    # the record's fields, one output each
    outs = set(sched.graph.outputs)
    assert {"tri", "y", "x", "steps", "hidden"} <= outs
    p = cfg.method.lookahead
    assert sum(k.startswith("init.") for k in outs) == 2 * p * 3


def test_a_longer_interval_shares_the_multipliers():
    """A row every 2 cycles binds the products to under three fifths of
    the multipliers a row every cycle needs (56 against 97 tiles: each
    class rounds its units up, and a wide product's tiles are not shared
    piece by piece)."""
    cfg = PipelineConfig()
    g = row_graph(cfg, 64, 28)
    every = schedule(g, FEWEST, interval=1).multiplier_tiles
    second = row_schedule(cfg, 64, 28).multiplier_tiles
    assert 0 < second < every
    assert 5 * second <= 3 * every


def test_a_row_latency_below_the_schedules_is_refused():
    cfg = PipelineConfig()
    need = row_latency(cfg, 64, 28)
    assert row_latency(cfg.replace(timing={"row_latency": need + 5}), 64, 28) == need + 5
    with pytest.raises(ConfigError, match=f"row_latency = {need - 1}: the row unit's schedule "
                                          f"needs {need}"):
        row_latency(cfg.replace(timing={"row_latency": need - 1}), 64, 28)
