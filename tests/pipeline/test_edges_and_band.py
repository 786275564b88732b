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


def _blurred_step(offsets, edge_px, sigma_px, inside, outside):
    from math import erf

    z = (offsets - edge_px) / (sigma_px * np.sqrt(2.0))
    return outside + (inside - outside) * 0.5 * (1.0 - np.vectorize(erf)(z))


def test_steepest_fall_finds_a_blurred_step_not_its_halo():
    offsets = np.arange(-10.0, 4.01, 0.5, dtype=np.float32)
    # a hot front at -3 px (PSF 1.3 px) with a broad warm halo reaching far outside it: a low
    # threshold is crossed out in the halo, the steepest fall stays on the step
    step = _blurred_step(offsets, -3.0, 1.3, 800.0, 300.0)
    halo = 60.0 * np.exp(-np.maximum(offsets + 3.0, 0.0) / 6.0)
    profile = (step + halo).astype(np.float32)
    strip = np.repeat(profile[:, None], 3, axis=1)
    x, fall = band.steepest_fall(strip, offsets)
    assert np.allclose(x, -3.0, atol=0.15)
    assert np.all(fall > 100.0)
    assert np.interp(330.0, profile[::-1], offsets[::-1]) > 1.0  # where a threshold would put it


def test_steepest_fall_of_a_flat_profile_is_no_edge():
    offsets = np.arange(-4.0, 4.01, 0.5, dtype=np.float32)
    strip = np.full((len(offsets), 2), 300.0, np.float32)
    x, fall = band.steepest_fall(strip, offsets, min_fall=1.0)
    assert np.all(np.isnan(x)) and np.all(fall == 0.0)


def test_steepest_fall_can_prefer_the_outer_edge():
    offsets = np.arange(-10.0, 4.01, 0.5, dtype=np.float32)
    # a very hot patch inside (-7 px) and the fire's own rim (-1 px), a third as steep
    profile = _blurred_step(offsets, -7.0, 1.0, 900.0, 400.0) + _blurred_step(
        offsets, -1.0, 1.0, 170.0, 0.0
    )
    strip = profile.astype(np.float32)[:, None]
    assert band.steepest_fall(strip, offsets)[0][0] == pytest.approx(-7.0, abs=0.15)
    outer = band.steepest_fall(strip, offsets, outer_frac=0.3)[0][0]
    assert outer == pytest.approx(-1.0, abs=0.15)
