"""Stage C (edges) and the boundary band, on synthetic arrays with known answers."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from pipeline import band, edges, thermal


def test_hysteresis_keeps_weak_edge_connected_to_strong_and_drops_isolated_weak():
    nms = np.zeros((20, 20), np.float32)
    nms[5, 2:12] = 30.0  # weak run …
    nms[5, 12] = 80.0  # … touching a strong pixel
    nms[15, 3:10] = 30.0  # weak run on its own
    out = edges.hysteresis(nms, low=20.0, high=50.0)
    assert out[5, 2:13].all()
    assert not out[15].any()
    assert out.dtype == bool and out.shape == nms.shape


def test_nms_thins_a_blurred_step_to_one_pixel_per_row():
    img = np.zeros((40, 40), np.float32)
    img[:, 20:] = 200.0
    img = cv2.GaussianBlur(img, (0, 0), 2.0)
    e, *_ = edges.edge_map(img, low=10.0, high=40.0)
    rows = e[3:-3].sum(axis=1)
    assert np.all(rows == 1)
    cols = np.flatnonzero(e[20])
    assert cols[0] in (19, 20)


def test_direction_table_agrees_with_arctan2():
    rng = np.random.default_rng(3)
    gx = rng.normal(0, 50, 5000).astype(np.float32)
    gy = rng.normal(0, 50, 5000).astype(np.float32)
    a = edges.direction_bins(gx, gy, use_table=True)
    b = edges.direction_bins(gx, gy, use_table=False)
    # the table quantizes the direction to ~1/64 rad: disagreement only at bin boundaries
    assert np.mean(a != b) < 0.02


@settings(max_examples=25, deadline=None)
@given(arrays(np.uint8, (12, 17), elements=st.integers(0, 255)))
def test_edge_map_shapes_and_dtypes(img):
    e, mag, gx, gy = edges.edge_map(img, low=20.0, high=50.0)
    assert e.shape == img.shape and e.dtype == bool
    for a in (mag, gx, gy):
        assert a.shape == img.shape and a.dtype == np.float32
    # hysteresis output is a subset of the weak threshold
    assert np.all(mag[e] >= 20.0 - 1e-3)


def test_resample_closed_gives_uniform_spacing_and_normals_point_outwards():
    mask = np.zeros((120, 120), np.uint8)
    cv2.circle(mask, (60, 60), 40, 255, -1)
    contour = thermal.outer_contours(mask)[0]
    for pts0 in (contour, contour[::-1]):  # either orientation
        pts = band.resample_closed(pts0, step_px=1.0, smooth=1)
        step = np.hypot(*np.diff(np.vstack([pts, pts[:1]]), axis=0).T)
        assert np.allclose(step, step.mean(), rtol=0.05) and abs(step.mean() - 1.0) < 0.05
        n = band.outward_normals(pts)
        radial = (pts - 60.0) / np.hypot(*(pts - 60.0).T)[:, None]
        assert np.all(np.sum(n * radial, axis=1) > 0.9)


def test_threshold_crossing_of_a_linear_ramp():
    offsets = band.band_offsets(half_width_px=2.0, step_px=0.5)
    # values fall from 200 to 0 across the band; level 110 is crossed at offset +0.2
    strip = (100.0 - 50.0 * offsets)[:, None].repeat(3, axis=1).astype(np.float32)
    x = band.threshold_crossing(strip, offsets, level=90.0)
    assert np.allclose(x, 0.2, atol=1e-6)
    flat = np.full((len(offsets), 2), 50.0, np.float32)
    assert np.isnan(band.threshold_crossing(flat, offsets, level=90.0)).all()


def test_strip_maps_follow_the_homography():
    pts = np.array([[10.0, 20.0], [30.0, 40.0]])
    nrm = np.array([[1.0, 0.0], [0.0, 1.0]])
    offsets = band.band_offsets(half_width_px=1.0, step_px=0.5)
    h = np.array([[2.0, 0, 5.0], [0, 2.0, -3.0], [0, 0, 1.0]])
    mx, my = band.strip_maps(pts, nrm, offsets, homography=h)
    assert mx.shape == (len(offsets), 2)
    assert np.allclose(mx[:, 0], 2 * (10 + offsets) + 5)
    assert np.allclose(my[:, 1], 2 * (40 + offsets) - 3)


def test_border_samples_are_flagged():
    pts = np.array([[0.0, 5.0], [3.0, 3.0], [9.0, 2.0], [4.0, 7.0]])
    assert band.border_mask(pts, (8, 10)).tolist() == [True, False, True, True]


def test_half_max_crossing_finds_the_edge_of_a_hot_blurred_step_not_its_halo():
    offsets = np.arange(-4.0, 2.01, 0.5, dtype=np.float32)
    # inside 250, outside 10, the step at offset -1.0 blurred linearly over ±1 px: the
    # half-maximum (130) is crossed at -1.0 although a low threshold (40) is crossed further out
    profile = np.interp(offsets, [-2.0, 0.0], [250.0, 10.0]).astype(np.float32)
    strip = np.repeat(profile[:, None], 4, axis=1)
    x = band.half_max_crossing(strip, offsets, floor=40.0)
    assert np.allclose(x, -1.0, atol=1e-6)
    low = band.threshold_crossing(strip, offsets, level=40.0)
    assert np.all(low > -0.5)


def test_half_max_crossing_never_goes_below_the_floor():
    offsets = np.arange(-4.0, 2.01, 0.5, dtype=np.float32)
    profile = np.interp(offsets, [-2.0, 0.0], [60.0, 10.0]).astype(np.float32)
    x = band.half_max_crossing(profile[:, None], offsets, floor=50.0)
    # the half maximum (35) is below the floor: the floor's crossing (-1.6) is used
    assert x[0] == pytest.approx(-1.6, abs=1e-6)
