"""The snapshot pictures explain themselves: thermal.png has a kelvin colour bar that reads the
picture's colours, world.png a legend for every mark, headings in degrees from north."""

from __future__ import annotations

import math
from types import SimpleNamespace

import cv2
import numpy as np
import pytest

from emberline.cli import main
from pipeline.camera import CameraPose
from sim.views import (
    BAR_PANEL_PX,
    THERMAL_BAR_TITLE,
    colour_bar_ticks_k,
    false_colour_thermal,
    heading_deg_from_north,
    thermal_with_colour_bar,
    world_legend,
)

GAIN_K, OFFSET_K = 0.04, 200.0


def _frame(kelvin: np.ndarray, calibrated: bool = True) -> SimpleNamespace:
    counts = np.round((kelvin - OFFSET_K) / GAIN_K).astype(np.uint16)
    return SimpleNamespace(
        thermal_counts=counts, counts_to_kelvin=(GAIN_K, OFFSET_K) if calibrated else None
    )


def _ground_and_flame() -> np.ndarray:
    kelvin = np.full((60, 80), 300.0)
    kelvin[:, 60:] = 900.0
    return kelvin


@pytest.mark.parametrize(
    ("yaw_rad", "heading_deg"),
    [(0.0, 90.0), (math.pi / 2, 0.0), (math.pi, 270.0), (-math.pi / 2, 180.0)],
)
def test_headings_for_people_are_clockwise_from_north(yaw_rad, heading_deg):
    assert heading_deg_from_north(yaw_rad) == pytest.approx(heading_deg)


def test_the_colour_bar_reads_the_pictures_colours():
    frame = _frame(_ground_and_flame())
    img = thermal_with_colour_bar(frame)
    plain = false_colour_thermal(frame)
    assert img.shape == (60, 80 + BAR_PANEL_PX, 3)
    np.testing.assert_array_equal(img[:, :80], plain)  # the picture itself is unchanged
    bar_column = img[:, 80:].reshape(-1, 3)
    hottest = plain[0, 70]  # the flame is the display range's top: the bar's top colour
    assert (np.abs(bar_column.astype(int) - hottest).sum(axis=1) == 0).any()
    assert "K" in THERMAL_BAR_TITLE


def test_colour_bar_ticks_span_the_range_in_kelvin():
    ticks = colour_bar_ticks_k(299.0, 900.0)
    assert ticks == sorted(ticks) and len(ticks) >= 4
    assert ticks[0] == 299.0 and ticks[-1] == 900.0
    assert all(299.0 <= k <= 900.0 for k in ticks)
    assert all(k % 10 == 0 for k in ticks[1:-1])  # the ones between are round


def test_world_legend_names_every_mark_with_the_heading_from_north():
    pose = CameraPose(0.0, 0.0, 100.0, math.radians(30.0), -math.pi / 2)  # ENU: 30° CCW of east
    legend = dict(world_legend([pose], residence_s=10.0))
    assert set(legend) == {"footprint", "vehicle", "burning", "burned"}
    assert "060 deg from north" in legend["vehicle"]
    assert "10 s" in legend["burning"]


def test_snapshot_writes_the_colour_bar_and_the_legend(tmp_path, capsys):
    rc = main(["sim", "snapshot", "--scenario", "calm", "--t", "5", "--out", str(tmp_path)])
    assert rc == 0
    assert "deg from north" in capsys.readouterr().out
    thermal = cv2.imread(str(tmp_path / "thermal.png"))
    assert thermal.shape == (512, 640 + BAR_PANEL_PX, 3)
    world = cv2.imread(str(tmp_path / "world.png"))
    corner = world[:160, world.shape[1] // 2 :].reshape(-1, 3).astype(int)
    cyan = np.all(np.abs(corner - (255, 255, 0)) < 30, axis=1)  # the footprint swatch
    assert cyan.sum() > 20
