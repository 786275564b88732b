"""Stages A and B on small synthetic arrays with known answers."""

from __future__ import annotations

import cv2
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from pipeline import sense, thermal


def brute_force_otsu(hist: np.ndarray, lo: int, hi: int) -> int:
    """Equations 1–6 literally, one candidate threshold at a time, over bins [lo, hi)."""
    p = hist[lo:hi] / hist[lo:hi].sum()
    levels = np.arange(lo, hi)
    best_t, best = None, -1.0
    for k in range(len(p)):
        w0 = p[: k + 1].sum()
        w1 = 1.0 - w0
        if w0 <= 1e-12 or w1 <= 1e-12:
            continue
        mu0 = (levels[: k + 1] * p[: k + 1]).sum() / w0
        mu1 = (levels[k + 1 :] * p[k + 1 :]).sum() / w1
        s = w0 * w1 * (mu0 - mu1) ** 2
        if s > best + 1e-12:
            best, best_t = s, lo + k
    return best_t


@settings(max_examples=60, deadline=None)
@given(
    arrays(np.int64, 64, elements=st.integers(0, 1000)),
    st.integers(0, 3),
)
def test_otsu_matches_brute_force_equations_1_to_6(hist, crop):
    kept = hist[crop : len(hist) - crop]
    if np.count_nonzero(kept) < 2:
        return
    t, eta = thermal.otsu_threshold(hist.astype(float), crop_bins=crop)
    expected = brute_force_otsu(hist.astype(float), crop, len(hist) - crop)
    # ties between equal σ_B² may resolve to another level with the same score
    p = hist.astype(float)
    assert t == expected or np.isclose(_sigma_b(p, crop, t), _sigma_b(p, crop, expected), rtol=1e-9)
    assert 0.0 <= eta <= 1.0


def _sigma_b(hist, crop, t):
    lo, hi = crop, len(hist) - crop
    p = hist[lo:hi] / hist[lo:hi].sum()
    i = np.arange(lo, hi)
    k = t - lo
    w0 = p[: k + 1].sum()
    w1 = 1 - w0
    return (
        w0 * w1 * ((i[: k + 1] * p[: k + 1]).sum() / w0 - (i[k + 1 :] * p[k + 1 :]).sum() / w1) ** 2
    )


def test_cropped_histogram_ignores_clipped_tails():
    hist = np.zeros(256)
    hist[60:70] = 100.0  # background
    hist[120:130] = 40.0  # fire
    hist[255] = 5000.0  # saturated pile-up in the top bin
    t_uncropped, _ = thermal.otsu_threshold(hist, crop_bins=0)
    t, eta = thermal.otsu_threshold(hist, crop_bins=1)
    assert 69 <= t < 120
    assert eta > 0.9
    assert not 69 <= t_uncropped < 120


def test_single_gaussian_mode_has_low_separability():
    rng = np.random.default_rng(1)
    img = np.clip(rng.normal(120, 12, (200, 200)), 0, 255).astype(np.uint8)
    _, eta = thermal.otsu_threshold(thermal.histogram(img), crop_bins=1)
    assert 0.55 < eta < 0.7


def test_scaling_clips_spikes_and_is_monotone():
    rng = np.random.default_rng(0)
    counts = rng.integers(30000, 31000, (64, 80)).astype(np.uint16)
    counts[5, 5] = 65535  # hot pixel
    counts[6, 6] = 0  # dead pixel
    lo, hi = sense.counts_range(counts, low_pct=1.0, high_pct=99.0, subsample=1)
    assert 30000 <= lo < hi <= 31000
    proxy = sense.scale_counts(counts, lo=lo, hi=hi)
    assert proxy.dtype == np.uint8 and proxy.shape == counts.shape
    assert proxy[5, 5] == 255 and proxy[6, 6] == 0
    order = np.argsort(counts.ravel(), kind="stable")
    assert np.all(np.diff(proxy.ravel()[order].astype(int)) >= 0)


@settings(max_examples=30, deadline=None)
@given(arrays(np.uint16, (16, 24), elements=st.integers(0, 65535)))
def test_scaling_shape_dtype_and_range(counts):
    lo, hi = sense.counts_range(counts, low_pct=0.5, high_pct=99.5, subsample=1)
    assert lo < hi
    proxy = sense.scale_counts(counts, lo=lo, hi=hi)
    assert proxy.shape == counts.shape and proxy.dtype == np.uint8
    assert np.all(proxy[counts <= lo] == 0) and np.all(proxy[counts >= hi] == 255)


def test_luminance_of_bgr_is_single_channel_uint8():
    img = np.zeros((4, 5, 3), np.uint8)
    img[..., 1] = 200
    y = sense.luminance(img)
    assert y.shape == (4, 5) and y.dtype == np.uint8 and 100 < y[0, 0] < 130


def test_hole_is_filled():
    mask = np.zeros((50, 50), np.uint8)
    cv2.circle(mask, (25, 25), 15, 255, -1)
    cv2.circle(mask, (25, 25), 5, 0, -1)  # an unburned island inside
    filled = thermal.fill_holes(mask)
    assert filled[25, 25] == 255
    assert np.count_nonzero(filled) > np.count_nonzero(mask)
    assert np.array_equal(filled[mask > 0], mask[mask > 0])


def test_open_close_removes_specks_and_closes_cracks():
    mask = np.zeros((60, 60), np.uint8)
    mask[10:50, 10:50] = 255
    mask[30, 10:50] = 0  # one-pixel crack
    mask[2, 2] = 255  # isolated speck
    out = thermal.open_close(mask, radius_px=1)
    assert out[2, 2] == 0
    assert out[30, 30] == 255


@settings(max_examples=25, deadline=None)
@given(arrays(np.uint8, (20, 30), elements=st.sampled_from([0, 255])))
def test_fill_holes_is_idempotent_and_superset(mask):
    once = thermal.fill_holes(mask)
    assert np.array_equal(thermal.fill_holes(once), once)
    assert np.all(once[mask > 0] == 255)


def test_logits_cross_128_at_threshold_and_ema_damps_flicker():
    proxy = np.arange(256, dtype=np.uint8).reshape(16, 16)
    logits = thermal.logits_from_proxy(proxy, threshold_level=100, ramp_levels=20)
    mask = thermal.mask_from_logits(logits) > 0
    assert np.array_equal(mask.ravel(), np.arange(256) > 100)
    prev = np.full_like(logits, 0)
    blended = thermal.ema_logits(logits, prev, alpha=0.5)
    assert blended.max() <= 128  # one hot frame after a cold one is not yet fire at α = 0.5


def test_small_regions_are_dropped_by_area():
    mask = np.zeros((80, 80), np.uint8)
    cv2.circle(mask, (40, 40), 20, 255, -1)
    mask[5:7, 5:7] = 255
    contours = thermal.outer_contours(mask, min_area_px=10)
    assert len(contours) == 1


def test_ambient_gap_sits_between_unburned_ground_and_burned_area():
    hist = np.zeros(256)
    hist[40:60] = 1000.0  # unburned ground
    hist[90:140] = 50.0  # cooling burned area, above an empty gap
    gap = thermal.ambient_gap(hist, 1, 200)
    assert 60 < gap < 90
    assert abs(gap - 75) <= 3


def test_ambient_gap_sits_above_the_coldest_mode_even_when_the_burned_area_outnumbers_it():
    hist = np.zeros(256)
    hist[20:30] = 400.0  # unburned ground, a narrow mode
    hist[30:45] = 30.0  # warm ground and a halo tail above it
    hist[60:120] = 900.0  # the burned area fills most of the frame
    hist[150:250] = 20.0  # flames
    gap = thermal.ambient_gap(hist, 1, 140)
    assert 30 <= gap < 60


def test_ambient_gap_finds_a_small_burned_area_behind_a_frame_of_unburned_ground():
    # a fire cut by the frame edge: unburned ground fills 80 % of the frame, the burned area
    # (hundreds of pixels per level, spread over 50 levels) is dwarfed by its mode
    hist = np.zeros(256)
    hist[0:6] = [1200, 3000, 6600, 4000, 1000, 200]  # unburned ground
    hist[6:10] = [30, 12, 6, 3]
    hist[24:80] = 50.0  # cooling burned area
    hist[80:200] = 8.0  # flames
    gap = thermal.ambient_gap(hist, 1, 80)
    assert 8 <= gap < 24
    # a few stray warm pixels (sunlit rocks) are no population: the gap is not drawn to them
    hist[24:40] = 0.0
    hist[16] = 12.0
    assert 16 < thermal.ambient_gap(hist, 1, 80) < 40
    assert thermal.ambient_gap(hist, 1, 80, rise_total_frac=0.0) < 16


def test_ambient_gap_is_none_for_a_single_population():
    rng = np.random.default_rng(2)
    img = np.clip(rng.normal(100, 10, (200, 200)), 0, 255).astype(np.uint8)
    hist = thermal.histogram(img)
    t, _ = thermal.otsu_threshold(hist, crop_bins=1)
    assert thermal.ambient_gap(hist, 1, t) is None


def test_region_seed_test_is_exact_per_region():
    mask = np.zeros((60, 60), np.uint8)
    cv2.rectangle(mask, (5, 5), (25, 25), 255, -1)
    cv2.rectangle(mask, (35, 35), (55, 55), 255, -1)
    seed = np.zeros_like(mask)
    seed[40, 40] = 255
    contours = thermal.outer_contours(mask)
    flags = sorted(thermal.region_has_seed(c, seed) for c in contours)
    assert flags == [False, True]


def test_logits_from_counts_equal_scaling_then_logit_table():
    rng = np.random.default_rng(5)
    counts = rng.integers(5000, 40000, (64, 64)).astype(np.uint16)
    lo, hi = 6000, 38000
    per_level = (hi - lo) / 255.0
    threshold_level = 100
    via_proxy = thermal.logits_from_proxy(
        sense.scale_counts(counts, lo=lo, hi=hi), threshold_level=threshold_level, ramp_levels=24
    )
    direct = thermal.logits_from_counts(
        counts,
        threshold_counts=lo + (threshold_level + 0.5) * per_level,
        counts_per_level=per_level,
        ramp_levels=24,
    )
    # the proxy rounds counts to levels first: the two differ by at most one level's slope
    assert np.max(np.abs(direct.astype(int) - via_proxy.astype(int))) <= 6
    assert np.mean((direct >= 128) == (via_proxy >= 128)) > 0.99
