"""The perception benchmark's own figures: signed boundary offset and rank correlation."""

import math

import numpy as np
import pytest

from bench import pipeline_eval as pe


def _disc_sd(shape=(120, 160), centre=(80.0, 60.0), radius=30.0):
    yy, xx = np.mgrid[0 : shape[0], 0 : shape[1]].astype(np.float32)
    return np.hypot(xx - centre[0], yy - centre[1]) - np.float32(radius)


def _circle(radius, centre=(80.0, 60.0), n=200):
    a = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    return np.stack([centre[0] + radius * np.cos(a), centre[1] + radius * np.sin(a)], axis=1)


@pytest.mark.parametrize("delta_px", [-2.0, -0.5, 0.0, 0.7, 3.0])
def test_boundary_offset_is_signed_outward_positive(delta_px):
    sd = _disc_sd()
    got = pe.boundary_offset_px([_circle(30.0 + delta_px)], sd)
    # the polygon's chords sit a hair inside the circle
    assert got == pytest.approx(delta_px, abs=0.05)


def test_boundary_offset_leaves_out_the_image_border_and_empty_input():
    sd = _disc_sd()
    frame_edge = np.array([[0.0, 0.0], [159.0, 0.0], [159.0, 119.0], [0.0, 119.0]])
    assert math.isnan(pe.boundary_offset_px([frame_edge], sd))
    assert math.isnan(pe.boundary_offset_px([], sd))


def test_spearman_ranks_with_ties_and_rejects_unequal_lengths():
    assert pe.spearman([1, 2, 3, 4], [10, 20, 30, 40]) == pytest.approx(1.0)
    assert pe.spearman([1, 2, 3, 4], [4, 3, 2, 1]) == pytest.approx(-1.0)
    # a monotone but non-linear relation is still rank 1
    assert pe.spearman([1, 2, 3, 4, 5], [1, 8, 27, 64, 125]) == pytest.approx(1.0)
    # ties take their average rank: ranks (1.5, 1.5, 3) against (1, 2, 3) → r = √3/2
    assert pe.spearman([5, 5, 7], [1, 2, 3]) == pytest.approx(math.sqrt(3) / 2)
    assert math.isnan(pe.spearman([1, 2], [1, 2]))
    with pytest.raises(ValueError, match="differ in length"):
        pe.spearman([1, 2, 3], [1, 2])


def test_summarise_takes_means_minimum_and_cpu_percentiles():
    rows = [
        {
            "iou": iou,
            "f1_1gsd": 0.9,
            "h95_gsd": 1.0,
            "offset_px": off,
            "confidence": 0.5,
            "cpu_ms": ms,
            "stage_ms": {"mask": ms / 2, "total": ms},
            "vertices": 10,
        }
        for iou, off, ms in [(0.9, 0.5, 2.0), (0.8, float("nan"), 4.0), (1.0, -1.5, 3.0)]
    ]
    s = pe.summarise(rows)
    assert s["frames"] == 3
    assert s["iou"] == pytest.approx(0.9) and s["iou_min"] == pytest.approx(0.8)
    assert s["offset_px"] == pytest.approx(-0.5) and s["abs_offset_px"] == pytest.approx(1.0)
    assert s["cpu_p50_ms"] == pytest.approx(3.0)
    assert s["stage_p50_ms"] == {"mask": pytest.approx(1.5)}
    assert pe.summarise([]) == {}
