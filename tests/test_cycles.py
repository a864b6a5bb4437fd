"""The cycle model on hand-counted streams (the default timing with a setup
latency of 40: a new triangle every 12 cycles, 4 in setup; a row every 2
cycles, start values 16 cycles after issue, 16 queued; pixels out 4 cycles
after their step), and on the default scene with the setup's scheduled
latency."""

from __future__ import annotations

import numpy as np
from arcshade.model import config
from arcshade.model.config import PipelineConfig
from arcshade.model.cycles import cycle_model, pipeline_cycles
from arcshade.model.geometry import Frame
from arcshade.model.scene_file import default_scene

from .conftest import frame_of

UP = np.array([0.0, 0.0, 1.0])


def Timing(**changes) -> config.Timing:  # noqa: N802 (the class it stands for)
    """The default timing with the hand counts' latencies: setup 40, 4
    triangles in it; rows 16, 16 in flight or queued."""
    return config.Timing(**{"setup_cycles": 40, "setup_queue": 4, "row_latency": 16,
                            "row_fifo": 16, **changes})


def frame(tris_px, width=64, height=16):
    v = np.round(np.asarray(tris_px, dtype=float).reshape(-1, 3, 2) * 16).astype(np.int64)
    n = np.broadcast_to(UP, (v.shape[0], 3, 3))
    return Frame.build(v, n, width, height, 4)


# rows of 6 and 2 pixels: (0,0)-(8,0)-(0,2) covers x < 8 - 4y at centres
WEDGE = [(0, 0), (8, 0), (0, 2)]
def dot(x):
    """A triangle covering one pixel: the centre (x + 0.5, 0.5) only."""
    return [(x + 0.25, 0.25), (x + 0.75, 0.25), (x + 0.5, 0.75)]


def test_wedge_rows():
    f = frame([WEDGE])
    assert f.raster.visible.tolist() == [6, 2]


def test_one_triangle():
    # setup 0..40; row 0 issued at 40, its span starts at 56 and steps 6
    # pixels (56..61); row 1 issued at 42, ready at 58, starts at 62 when the
    # span unit is free, steps 62..63. Last pixel out at 63 + 4: total 68.
    c = cycle_model(frame([WEDGE]), Timing())
    assert c.total == 68
    assert c.pixel_cycle.tolist() == [60, 61, 62, 63, 64, 65, 66, 67]
    assert c.span_busy == 8 and c.hidden_steps == 0 and c.rows_issued == 2


def test_rows_are_issued_on_the_row_intervals_grid():
    # setup 0..41: the record is offered at 41, an odd cycle, and the row
    # unit takes it on the next grid cycle of row_interval 2, 42: its rows
    # are two cycles later than with a setup of 40 (pixels 62..69, not 60..67)
    c = cycle_model(frame([WEDGE]), Timing(setup_cycles=41))
    assert c.pixel_cycle.tolist() == [62, 63, 64, 65, 66, 67, 68, 69]
    # with a row every cycle there is no grid: offered at 41, taken at 41
    c = cycle_model(frame([WEDGE]), Timing(setup_cycles=41, row_interval=1))
    assert c.pixel_cycle[0] == 41 + 16 + 4


def test_two_triangles_overlap_setup_with_rows():
    # the second triangle enters setup at 12 and is ready at 52; its row 0
    # is issued then and starts at 68 (52 + 16), four cycles after the first
    # triangle's last step (63); its row 1 (issued 54, ready 70) steps at
    # 74..75, and leaves at 79: total 80, the span unit idle for 56 cycles
    # before the first span, 4 between the triangles and 4 at the end
    c = cycle_model(frame([WEDGE, WEDGE]), Timing())
    assert c.total == 80
    assert c.total - c.span_busy == 56 + 4 + 4


def test_two_triangles_back_to_back_at_setup_interval_8():
    # at 8 the second triangle is ready at 48 and its rows start at 64 (row
    # ready 48 + 16) right behind the first triangle's last step (63): the
    # span unit never idles after cycle 56
    c = cycle_model(frame([WEDGE, WEDGE]), Timing(setup_interval=8))
    assert c.total == 68 + 8
    assert c.total - c.span_busy == 56 + 4


def test_setup_bound_stream_of_single_pixels():
    # n one-pixel triangles: setup accepts one per 12 cycles, so triangle i
    # is set up by 12 i + 40 (when the fifth enters, at 48, the first has
    # left, at 40); its pixel steps 16 cycles later and leaves
    # 4 after that: total 12 (n - 1) + 61.
    n = 6
    c = cycle_model(frame([dot(2 * i) for i in range(n)]), Timing())
    assert c.pixels == n
    assert c.total == 12 * (n - 1) + 61


def test_setup_queue_bound_stream_of_single_pixels():
    # at a triangle every 8 cycles the fifth must wait until the row unit
    # takes the first (at 40): its place is free from 41, and the next cycle
    # of the grid of 8 is 48. So triangle i (i >= 4) is accepted at
    # 8 i + 16 and set up by 8 i + 56; its pixel steps 16 cycles later and
    # leaves 4 after that: total 8 (n - 1) + 77.
    n = 6
    c = cycle_model(frame([dot(2 * i) for i in range(n)]), Timing(setup_interval=8))
    assert c.pixels == n
    assert c.pixel_cycle.tolist()[4:] == [8 * i + 76 for i in (4, 5)]
    assert c.total == 8 * (n - 1) + 77


def test_pixels_off_screen_left_are_stepped_not_output():
    # the wedge moved 3 pixels left: rows of 6 and 2 covered pixels, of
    # which 3 and 0 are visible
    f = frame([[(x - 3, y) for x, y in WEDGE]])
    assert f.raster.visible.tolist() == [3, 0]
    c = cycle_model(f, Timing())
    # row 0 steps its 3 hidden pixels (56..58) then 3 visible (59..61);
    # row 1 has no visible pixel and is issued but not queued
    assert c.pixel_cycle.tolist() == [63, 64, 65]
    assert c.hidden_steps == 3 and c.total == 66


def test_queue_depth_one_stalls_the_row_unit():
    t = Timing(row_fifo=1)
    c = cycle_model(frame([WEDGE]), t)
    # row 1 may issue only when row 0 is popped (56): ready at 72
    assert c.pixel_cycle.tolist()[-2:] == [76, 77]
    assert c.total == 78


def test_a_later_shading_unit_delays_the_frame_by_its_latency():
    """The shading unit's latency only delays each pixel: the replay with
    it equals the replay without it, moved by as much."""
    f = frame_of(default_scene(64))
    timing = Timing()
    base = cycle_model(f, timing)
    for extra in (1, 7):
        later = cycle_model(f, timing, extra)
        assert later.total == base.total_at(extra) == base.total + extra
        np.testing.assert_array_equal(later.pixel_cycle, base.pixel_cycle + extra)


def test_default_scene_meets_the_throughput_target():
    """At most 1.10 cycles per shaded pixel on the default scene."""
    c = pipeline_cycles(frame_of(default_scene()), PipelineConfig())
    assert c.per_pixel <= 1.10
    # the span unit's busy cycles are a lower bound
    assert c.total >= c.span_busy


def test_the_report_says_which_unit_bounds_the_frame():
    """The default scene at 256 x 256 is bound by its pixels; at 64 x 64 its
    1104 triangles cover about 2600 pixels and the span unit waits on the
    setup (12 cycles a triangle) most of the time. The waits and the busy
    cycles account for the idle time, but for the first span's latency and
    the last pixel's."""
    timing = PipelineConfig().timing
    for size, bound in ((256, "pixels"), (64, "setup")):
        c = pipeline_cycles(frame_of(default_scene(size)), PipelineConfig())
        assert c.bound_by == bound, (size, c.to_dict())
        first_span = min(c.pixel_cycle) - timing.pixel_latency  # no wait before it
        assert c.wait_setup + c.wait_rows + c.span_busy + first_span < c.total
        assert c.total - (c.wait_setup + c.wait_rows + c.span_busy + first_span) \
            <= timing.pixel_latency + 1
    # setup every 40 cycles: the rows keep up, the setup does not
    slow = cycle_model(frame_of(default_scene(64)), Timing(setup_interval=40))
    assert slow.wait_setup > 10 * slow.wait_rows
