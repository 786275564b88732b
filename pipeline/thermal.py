"""Stage B, Thermal mask: Otsu on a cropped histogram, mask logits, open–close, hole filling.

Otsu's criterion (paper eqs 1–6) for a normalised histogram p(i), i = 0..L−1::

    ω0(t) = Σ_{i≤t} p(i)            ω1(t) = 1 − ω0(t)
    μ0(t) = Σ_{i≤t} i·p(i) / ω0     μ1(t) = Σ_{i>t} i·p(i) / ω1
    σ_B²(t) = ω0·ω1·(μ0 − μ1)²      t* = argmax_t σ_B²(t)

(The paper's eq. 4 prints the sum for μ1 over i ≤ t; the class-1 mean sums over i > t.) The
histogram is *cropped* first: the extreme bins, where the percentile clipping of stage A piles up
the saturated and the cold tails, are excluded so that they cannot drag the threshold.

Temporal stability comes from an EMA of the threshold (kept by the caller, in counts) and of the
*mask logits*: an 8-bit soft mask, 128 at the threshold, ramping linearly over a few proxy levels,
so that pixels hovering at the threshold do not flicker.
"""

from __future__ import annotations

import functools

import cv2
import numpy as np

__all__ = [
    "ambient_gap",
    "class_stats",
    "ema_logits",
    "fill_holes",
    "histogram",
    "logits_from_counts",
    "logits_from_proxy",
    "mask_from_logits",
    "open_close",
    "otsu_threshold",
    "outer_contours",
    "region_has_seed",
    "separation",
    "structuring_element",
]

#: Logit value of the decision boundary (mask = logits >= LOGIT_HALF).
LOGIT_HALF = 128


def class_stats(hist: np.ndarray, t: int, *, crop_bins: int = 0) -> tuple[float, float, float]:
    """(μ0, σ0, μ1): mean and spread of the class ``level <= t`` and mean of ``level > t``.

    Over the cropped histogram; NaN for an empty class.
    """
    hist = np.asarray(hist, dtype=np.float64)
    lo, hi = crop_bins, len(hist) - crop_bins
    i = np.arange(len(hist), dtype=np.float64)
    c0 = slice(lo, t + 1)
    c1 = slice(t + 1, hi)
    n0, n1 = hist[c0].sum(), hist[c1].sum()
    mu0 = float((hist[c0] * i[c0]).sum() / n0) if n0 > 0 else float("nan")
    mu1 = float((hist[c1] * i[c1]).sum() / n1) if n1 > 0 else float("nan")
    var0 = float((hist[c0] * (i[c0] - mu0) ** 2).sum() / n0) if n0 > 0 else float("nan")
    return mu0, float(np.sqrt(var0)), mu1


def separation(hist: np.ndarray, t: int, *, crop_bins: int = 0) -> float:
    """How many cool-class standard deviations the hot-class mean lies above the cool mean.

    A hot mode (fire) gives tens; Otsu splitting one unimodal distribution gives ≈ 3. The
    cool-class spread is floored at one level (quantization).
    """
    mu0, sigma0, mu1 = class_stats(hist, t, crop_bins=crop_bins)
    if not (np.isfinite(mu0) and np.isfinite(mu1)):
        return 0.0
    return (mu1 - mu0) / max(sigma0, 1.0)


def ambient_gap(
    hist: np.ndarray,
    lo: int,
    hi: int,
    *,
    empty_frac: float = 0.02,
    smooth_bins: int = 5,
    peak_frac: float = 0.3,
    rise_factor: float = 2.5,
    rise_frac: float = 0.05,
    rise_total_frac: float = 0.001,
) -> int | None:
    """The gap above unburned ground: the first valley above the coldest major mode in [lo, hi].

    The coldest major mode is the unburned ground (a local maximum holding at least
    ``peak_frac`` of the highest level: a burned area filling much of the frame can outnumber
    it). Above it lie, in order, warm ground (sun, rocks, a hot-gas halo), the cooling burned
    area and the flames. Walking up from the mode, the valley is where the smoothed histogram
    (over ``smooth_bins`` levels) next rises again, by ``rise_factor`` over its lowest value so
    far and to at least ``rise_frac`` of the mode or ``rise_total_frac`` of all pixels
    (whichever is less: unburned ground filling most of the frame dwarfs a burned area spread
    over many levels, which still rises far above the empty gap): the start of the next
    population. The
    threshold is the middle of the run of levels at that valley's floor (levels within
    ``empty_frac`` of the mode or within 25 % of the floor), the level least sensitive to
    either population's spread. Without such a rise, the middle of the first near-empty run
    (at most ``empty_frac`` of the mode); None when there is none below ``hi``.
    """
    h = np.convolve(np.asarray(hist, dtype=np.float64), np.ones(smooth_bins) / smooth_bins, "same")
    if hi <= lo:
        return None
    seg = h[lo : hi + 1]
    top = float(seg.max())
    if top <= 0:
        return None
    rising = np.concatenate([[True], seg[1:] >= seg[:-1]])
    falling = np.concatenate([seg[:-1] > seg[1:], [True]])
    major = np.flatnonzero(rising & falling & (seg >= peak_frac * top))
    peak = lo + int(major[0])
    above = h[peak : hi + 1]
    floor = np.minimum.accumulate(above)
    least = min(rise_frac * h[peak], rise_total_frac * float(np.sum(hist)))
    rises = (above >= rise_factor * np.maximum(floor, 1e-9)) & (above >= least)
    rises[0] = False
    if rises.any():
        end = int(np.argmax(rises))
        valley = int(np.argmin(above[:end]))
        near = above[:end] <= max(1.25 * above[valley], empty_frac * h[peak])
        a = valley
        while a > 0 and near[a - 1]:
            a -= 1
        b = valley
        while b + 1 < end and near[b + 1]:
            b += 1
        return peak + (a + b) // 2
    empty = above <= empty_frac * h[peak]
    if not empty.any():
        return None
    start = int(np.argmax(empty))
    run = empty[start:]
    length = int(np.argmin(run)) if not run.all() else len(run)
    return peak + start + (length - 1) // 2


def histogram(proxy: np.ndarray, levels: int = 256) -> np.ndarray:
    """Counts per level of an 8-bit image: ndarray of float64, shape (levels,)."""
    return cv2.calcHist([proxy], [0], None, [levels], [0, levels]).ravel().astype(np.float64)


def otsu_threshold(hist: np.ndarray, *, crop_bins: int = 0) -> tuple[int, float]:
    """Otsu threshold t* of a histogram, excluding ``crop_bins`` bins at each end.

    Parameters
    ----------
    hist : ndarray, shape (L,)
        Non-negative counts per level.
    crop_bins : int
        Bins ignored at each end (the cropped histogram).

    Returns
    -------
    t : int
        Threshold level: class 0 is ``level <= t``, class 1 is ``level > t``. For a histogram
        with fewer than two occupied levels inside the crop, the mid level of the crop.
    separability : float
        η = σ_B²(t*)/σ_T² in [0, 1]; near 1 for two well separated modes, ≈ 0.64 for one
        Gaussian mode, 0 for a degenerate histogram.
    """
    hist = np.asarray(hist, dtype=np.float64)
    n_levels = hist.shape[0]
    lo, hi = crop_bins, n_levels - crop_bins  # kept bins: [lo, hi)
    if hi - lo < 2:
        raise ValueError(f"otsu_threshold: crop_bins={crop_bins} leaves fewer than 2 bins")
    p = hist[lo:hi]
    total = p.sum()
    if total <= 0:
        return (lo + hi - 1) // 2, 0.0
    p = p / total
    i = np.arange(lo, hi, dtype=np.float64)
    omega0 = np.cumsum(p)  # eq 1
    omega1 = 1.0 - omega0  # eq 2
    cum_mean = np.cumsum(i * p)
    mean_total = cum_mean[-1]
    with np.errstate(divide="ignore", invalid="ignore"):
        mu0 = cum_mean / omega0  # eq 3
        mu1 = (mean_total - cum_mean) / omega1  # eq 4 (class-1 sum over i > t)
        sigma_b2 = omega0 * omega1 * (mu0 - mu1) ** 2  # eq 5
    sigma_b2 = np.where((omega0 > 1e-12) & (omega1 > 1e-12), sigma_b2, -1.0)
    k = int(np.argmax(sigma_b2))  # eq 6
    var_total = float(np.sum(p * (i - mean_total) ** 2))
    if sigma_b2[k] < 0 or var_total <= 0:
        return (lo + hi - 1) // 2, 0.0
    return lo + k, float(min(1.0, sigma_b2[k] / var_total))


@functools.lru_cache(maxsize=64)
def _logit_lut(threshold_level: float, ramp_levels: float) -> np.ndarray:
    level = np.arange(256, dtype=np.float64)
    logit = LOGIT_HALF + (level - threshold_level - 0.5) * (LOGIT_HALF / ramp_levels)
    return np.clip(np.rint(logit), 0, 255).astype(np.uint8)


def logits_from_proxy(
    proxy: np.ndarray, *, threshold_level: float, ramp_levels: float
) -> np.ndarray:
    """Soft mask (logits) of an 8-bit temperature proxy, by a precomputed 256-entry table.

    Parameters
    ----------
    proxy : ndarray of uint8, shape (H, W)
    threshold_level : float
        Threshold in proxy levels: levels ``> threshold_level`` map to logits ``>= 128``.
    ramp_levels : float
        Proxy levels over which the logit ramps from 128 to 256 (its slope is 128/ramp).

    Returns
    -------
    ndarray of uint8, shape (H, W)
    """
    lut = _logit_lut(round(float(threshold_level) * 4.0) / 4.0, float(ramp_levels))
    return cv2.LUT(proxy, lut)


def logits_from_counts(
    thermal_counts: np.ndarray,
    *,
    threshold_counts: float,
    counts_per_level: float,
    ramp_levels: float,
) -> np.ndarray:
    """Mask logits straight from raw counts: the proxy scaling and the logit table in one pass.

    Both maps are linear, so ``logit = 127.5 + (counts − threshold)·slope`` with
    ``slope = (128/ramp_levels)/counts_per_level``, saturated to 0..255, equals
    :func:`logits_from_proxy` of the proxy (up to its rounding), without building the proxy.

    Parameters
    ----------
    thermal_counts : ndarray of uint16 or uint8, shape (H, W)
    threshold_counts : float
        Counts above which a pixel is (weakly) hot: logits >= 128.
    counts_per_level : float
        Counts per proxy level, ``(hi − lo)/255`` of the frame's radiometric scaling.
    ramp_levels : float

    Returns
    -------
    ndarray of uint8, shape (H, W)
    """
    slope = (LOGIT_HALF / ramp_levels) / max(counts_per_level, 1e-9)
    zero_at = threshold_counts - 127.5 / slope  # counts whose logit is 0
    if zero_at > 0:
        shifted = cv2.subtract(thermal_counts, np.array([zero_at], dtype=np.float64))
        return cv2.convertScaleAbs(shifted, alpha=slope)
    return cv2.convertScaleAbs(thermal_counts, alpha=slope, beta=-zero_at * slope)


def ema_logits(new: np.ndarray, previous: np.ndarray | None, *, alpha: float) -> np.ndarray:
    """``alpha·new + (1 − alpha)·previous`` on uint8 logits (``previous`` None → ``new``)."""
    if previous is None or previous.shape != new.shape or alpha >= 1.0:
        return new
    return cv2.addWeighted(new, alpha, previous, 1.0 - alpha, 0.0)


def mask_from_logits(logits: np.ndarray) -> np.ndarray:
    """Binary mask (uint8 0/255) where logits >= 128."""
    return cv2.compare(logits, LOGIT_HALF - 1, cv2.CMP_GT)


@functools.lru_cache(maxsize=16)
def structuring_element(radius_px: int) -> np.ndarray:
    """Elliptical structuring element of radius ``radius_px`` (precomputed once per radius)."""
    d = 2 * int(radius_px) + 1
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (d, d))


def open_close(mask: np.ndarray, *, radius_px: int) -> np.ndarray:
    """Morphological opening then closing of a uint8 0/255 mask with a disc of ``radius_px``."""
    if radius_px <= 0:
        return mask
    se = structuring_element(int(radius_px))
    opened = cv2.morphologyEx(mask, cv2.MORPH_OPEN, se)
    return cv2.morphologyEx(opened, cv2.MORPH_CLOSE, se, borderType=cv2.BORDER_REPLICATE)


def outer_contours(mask: np.ndarray, *, min_area_px: float = 0.0) -> list[np.ndarray]:
    """Outer boundaries of the regions of a uint8 mask, larger than ``min_area_px``.

    Returns
    -------
    list of ndarray of int32, shape (N, 2)
        (x, y) pixel centres of each region's boundary pixels, in order (OpenCV's border
        following); holes are ignored, which is what hole filling means for a perimeter.
    """
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    out = []
    for c in contours:
        # a contour's polygon area underestimates the region by ~half a pixel per boundary
        # pixel; count those so a small spot fire is judged by its pixel area
        area = cv2.contourArea(c) + 0.5 * len(c) + 1.0
        if area >= min_area_px:
            out.append(c.reshape(-1, 2))
    return out


def region_has_seed(contour: np.ndarray, seed_mask: np.ndarray) -> bool:
    """True when the region bounded by ``contour`` (N, 2) holds a nonzero pixel of ``seed_mask``."""
    c = contour.reshape(-1, 1, 2).astype(np.int32)
    x, y, w, h = cv2.boundingRect(c)
    sub = seed_mask[y : y + h, x : x + w]
    if not sub.any():
        return False
    region = np.zeros((h, w), np.uint8)
    cv2.drawContours(region, [c], -1, 255, thickness=cv2.FILLED, offset=(-x, -y))
    return bool(cv2.countNonZero(cv2.bitwise_and(region, sub)))


def fill_holes(mask: np.ndarray) -> np.ndarray:
    """Hole filling: every region of a uint8 0/255 mask with its interior holes set to 255."""
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    filled = np.zeros_like(mask)
    cv2.drawContours(filled, contours, -1, 255, thickness=cv2.FILLED)
    return filled
