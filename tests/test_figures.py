"""The run's figures (sim/figures.py): their colour map, pooling and layout."""

from __future__ import annotations

import numpy as np
import pytest
from arcshade.sim.figures import (
    BACKGROUND,
    INFERNO,
    VIEW,
    colour,
    compare_figure,
    heatmap_figure,
    pool,
)


def test_the_colour_map_is_inferno():
    """The embedded table against matplotlib's own, rounded to 8 bits."""
    import matplotlib

    want = np.round(matplotlib.colormaps["inferno"](np.arange(256))[:, :3] * 255)
    np.testing.assert_array_equal(INFERNO, want.astype(np.uint8))


def test_pooling_keeps_each_block_s_worst_and_mean():
    rng = np.random.default_rng(3)
    field = rng.uniform(0, 1, (7, 10))
    field[0, :3] = np.nan  # a block partly covered
    field[4:6, 8:10] = np.nan  # and one not at all
    mx, mean = pool(field, 2, "max"), pool(field, 2, "mean")
    assert mx.shape == mean.shape == (4, 5)
    for i in range(4):
        for j in range(5):
            block = field[2 * i:2 * i + 2, 2 * j:2 * j + 2]
            if np.isfinite(block).any():
                assert mx[i, j] == np.nanmax(block)
                assert mean[i, j] == pytest.approx(np.nanmean(block), rel=1e-12)
            else:
                assert np.isnan(mx[i, j]) and np.isnan(mean[i, j])
    assert pool(field, 1, "max") is field


def test_colours_span_zero_to_top_and_uncovered_is_background():
    rgb = colour(np.array([[0.0, 0.5, 1.0, np.nan, 7.0]]), 1.0)
    assert (rgb[0, 0] == INFERNO[0]).all() and (rgb[0, 2] == INFERNO[255]).all()
    assert (rgb[0, 1] == INFERNO[128]).all()
    assert tuple(rgb[0, 3]) == BACKGROUND and (rgb[0, 4] == INFERNO[255]).all()


@pytest.mark.parametrize("h, w", [(1, 1), (3, 500), (500, 3), (64, 64), (513, 513),
                                  (700, 1025)])
def test_figures_of_any_frame_hold_their_text_and_a_frame_near_the_view(h, w):
    rng = np.random.default_rng(h * w)
    field = rng.uniform(0, 0.02, (h, w))
    from PIL import ImageFont

    title = "total normal error, a long title for a narrow frame"
    fig = heatmap_figure(field, title, "degrees (fixed point vs ideal equal-angle)")
    assert fig.dtype == np.uint8 and fig.ndim == 3 and fig.shape[2] == 3
    # the panel: the frame shown at most twice VIEW across, at least half
    shown = (fig != 255).any(axis=2)
    # the title's width, whatever the frame's
    assert fig.shape[1] > ImageFont.load_default(size=15).getbbox(title)[2]
    assert VIEW // 2 <= max(shown.sum(axis=0).max(), shown.sum(axis=1).max()) <= 2 * VIEW + 200
    img = rng.uniform(0, 255, (h, w))
    covered = rng.uniform(0, 1, (h, w)) < 0.8
    fig = compare_figure(img, np.clip(img + rng.integers(-1, 2, (h, w)), 0, 255), covered,
                         "scene (golden)")
    assert fig.shape[0] >= 120 and fig.shape[1] >= 3 * 150


def test_figures_of_nothing_covered_and_of_colour_images():
    nothing = np.full((20, 30), np.nan)
    assert heatmap_figure(nothing, "t", "l").shape[2] == 3
    rgb = np.full((20, 30, 3), 128.0)
    fig = compare_figure(rgb, rgb, np.zeros((20, 30), dtype=bool), "normals as colours")
    assert fig.shape[2] == 3
