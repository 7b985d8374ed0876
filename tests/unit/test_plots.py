"""The annotated figures: cloud views standing on the ground, preview frames with a time
stamp and a colour bar in counts, the compare montage scaled per tile."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pytest

from taichi_chaff.footage.compare import STRETCH, stretch
from taichi_chaff.plots.run import VIEWS, cloud_figure
from taichi_chaff.render import frames


@pytest.fixture
def cloud():
    """40 foils above a ground at y = 2 m, the first 10 lying on it."""
    rng = np.random.default_rng(0)
    pos = rng.uniform([0.0, 3.0, -4.0], [30.0, 12.0, 4.0], (40, 3))
    grounded = np.zeros(40, np.int8)
    grounded[:10] = 1
    pos[:10, 1] = 2.0
    return pos, grounded


def test_cloud_views_stand_on_the_ground(cloud):
    pos, grounded = cloud
    fig = cloud_figure(pos, grounded, 0.5, 2.0)
    try:
        axes = fig.axes
        assert [ax.get_title() for ax in axes] == [name for name, _, _ in VIEWS]
        assert [ax.get_xlabel() for ax in axes] == ["x_g / m", "x_g / m", "z_g / m"]
        assert "t = 0.50 s" in fig.get_suptitle()
        for ax, (_, i, j) in zip(axes, VIEWS):
            bottom, top = ax.get_ylim()
            if j == 1:  # the height: from the ground up
                assert bottom == 2.0 and top > pos[:, 1].max()
            else:
                assert bottom < pos[:, j].min()
            assert ax.get_aspect() == 1.0
            airborne, lying = ax.collections
            assert np.array_equal(lying.get_offsets(), pos[:10][:, [i, j]])
            assert np.array_equal(airborne.get_offsets(), pos[10:][:, [i, j]])
            assert not np.allclose(lying.get_facecolor()[0, :3], airborne.get_facecolor()[0, :3])
    finally:
        plt.close(fig)


def test_cloud_views_without_ground_fit_the_cloud(cloud):
    pos, grounded = cloud
    fig = cloud_figure(pos, grounded, 0.05, None)
    try:
        assert all(ax.get_ylim()[0] < pos[:, j].min() for ax, (_, _, j) in zip(fig.axes, VIEWS))
    finally:
        plt.close(fig)


def test_time_stamp():
    assert frames.time_stamp(0.5) == "t = 0.500 s"
    assert frames.time_stamp(1.23456) == "t = 1.235 s"


def test_colour_bar_labels_are_the_counts_of_the_preview_colours():
    floor, bits, height = 1023, 14, 512
    lut, cmap = frames.preview_lut(floor, bits), frames.palette("ironbow")
    top, bottom = frames.bar_row(lut, 2**bits - 1, 0, 100), frames.bar_row(lut, floor, 0, 100)
    assert (top, bottom) == (0, 100)
    assert frames.bar_row(lut, int(np.searchsorted(lut, 128)), 0, 100) == 50  # LUT half way: mid bar
    panel, ticks = frames.colour_bar(lut, cmap, floor, bits, height)
    assert panel.shape[0] == height and panel.shape[1] % 2 == 0
    assert [c for _, c in ticks] == [16383, 11023, 2023, 1123, 1033, 1023]
    assert [c for _, c in ticks] == frames.bar_ticks(floor, bits)
    colours = cmap[:, 0].astype(int)  # BGR of each LUT value
    x = 6  # inside the bar
    for row, counts in ticks:
        shown = int(np.argmin(np.abs(colours - panel[row, x].astype(int)).sum(axis=1)))
        assert abs(shown - int(lut[counts])) <= 2, (row, counts, shown, lut[counts])
    rows = [row for row, _ in ticks]
    assert rows == sorted(rows) and rows[0] < rows[-1] < height


def test_preview_annotation_leaves_the_frame_and_adds_the_bar():
    lut, cmap = frames.preview_lut(100, 12), frames.palette("inferno")
    panel, _ = frames.colour_bar(lut, cmap, 100, 12, 64)
    frame = np.full((64, 80, 3), 90, np.uint8)
    out = frames.annotate(frame, panel, 0.25)
    assert out.shape == (64, 80 + panel.shape[1], 3)
    assert np.array_equal(out[:, 80:], panel)
    assert np.all(out[40:, :80] == 90) and not np.all(out[:10, :40] == 90)  # the stamp at top left
    assert np.all(frame == 90)  # drawn on a copy


def test_montage_stretch_is_per_tile():
    rng = np.random.default_rng(1)
    dim = rng.normal(0.0, 0.5, (100, 120)).astype(np.float32)
    dim[40:50, 50:60] += 3.0  # a faint cloud
    bright = dim * 1000.0 + 5000.0
    for img in (dim, bright):
        out = stretch(img)
        lo, hi = np.percentile(img, STRETCH)
        assert out.dtype == np.uint8 and out[img <= lo].max() == 0 and out[img >= hi].min() == 255
        assert out[45, 55] > 200  # the faint cloud is bright, not black
    gap = np.abs(stretch(dim).astype(int) - stretch(bright))
    assert gap.max() <= 1  # each tile scaled by its own levels
    assert np.all(np.diff(stretch(np.linspace(0.0, 1.0, 1000)[None])[0].astype(int)) >= 0)
