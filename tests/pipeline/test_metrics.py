"""Quality metrics on masks and polygons with known answers."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from pipeline import metrics


def _disc(r, centre=(50, 50), shape=(100, 100)):
    m = np.zeros(shape, np.uint8)
    cv2.circle(m, centre, r, 1, -1)
    return m.astype(bool)


def test_fill_polylines_covers_exactly_the_pixel_centres_inside():
    square = np.array([[10.0, 10.0], [19.0, 10.0], [19.0, 19.0], [10.0, 19.0]])
    mask = metrics.fill_polylines([square], [True], (30, 30))
    assert mask.sum() == 100 and mask[10:20, 10:20].all()
    assert not metrics.fill_polylines([square], [False], (30, 30)).any()


def test_fill_polylines_of_disjoint_fronts_adds_them():
    a = np.array([[1.0, 1.0], [5.0, 1.0], [5.0, 5.0], [1.0, 5.0]])
    b = a + 10
    assert metrics.fill_polylines([a, b], [True, True], (20, 20)).sum() == 50


def test_iou_known_values():
    a = np.zeros((10, 10), bool)
    a[:, :5] = True
    b = np.zeros((10, 10), bool)
    b[:, 2:7] = True
    assert metrics.iou(a, b) == pytest.approx(30 / 70)
    assert metrics.iou(a, a) == 1.0
    assert metrics.iou(np.zeros((3, 3), bool), np.zeros((3, 3), bool)) == 1.0


def test_boundary_f1_tolerance():
    truth = _disc(30)
    assert metrics.boundary_f1(truth, truth, 1.0) == 1.0
    grown = _disc(33)
    assert metrics.boundary_f1(grown, truth, 1.0) < 0.1
    assert metrics.boundary_f1(grown, truth, 3.5) == 1.0
    assert metrics.boundary_f1(np.zeros_like(truth), truth, 2.0) == 0.0


def test_hausdorff95_of_concentric_discs_is_the_radius_difference():
    assert metrics.hausdorff95_px(_disc(34), _disc(30)) == pytest.approx(4.0, abs=0.6)
    assert metrics.hausdorff95_px(_disc(30), _disc(30)) == 0.0


def test_signed_offsets_sign_convention():
    truth = _disc(30)
    assert np.median(metrics.signed_offsets_px(_disc(33), truth)) > 2  # prediction outside
    assert np.median(metrics.signed_offsets_px(_disc(27), truth)) < -2


def test_jitter_is_zero_for_a_steady_boundary_even_if_the_front_moves():
    truths = [_disc(25 + k) for k in range(5)]  # a growing fire
    preds = [_disc(27 + k) for k in range(5)]  # a steady 2 px bias is not jitter
    assert metrics.jitter_gsd(preds, truths) < 0.3  # rasterization noise only


def test_jitter_measures_the_wobble():
    truths = [_disc(30)] * 6
    preds = [_disc(30 + (2 if k % 2 else -2)) for k in range(6)]  # ±2 px flip-flop
    assert metrics.jitter_gsd(preds, truths) == pytest.approx(2.0, abs=0.3)


def test_vertex_count():
    assert metrics.vertex_count([np.zeros((4, 2)), np.zeros((7, 2))]) == 11
