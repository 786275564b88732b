"""Stages A (Sense) and B (Thermal mask) and the sub-pixel thermal boundary they give.

``thermal_front`` turns raw counts into the boundaries that stages C–E refine: the proxy
histogram on a subsample, Otsu's t* and the ambient-gap weak threshold (EMA-smoothed in counts),
mask logits with their EMA on the hot window of the frame, open–close, seeded outer contours
(hole filling), and along each contour's normals the half-maximum crossing of the raw counts.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np

from . import band, sense, thermal
from .config import PipelineConfig, ResolvedParams
from .state import PipelineState

__all__ = ["ThermalFront", "thermal_front"]

#: Offsets (thermal px, + outwards) searched for the steepest fall around the contour: the mask
#: contour may run well out in a halo, never far inside the fire.
_EDGE_OFFSETS = np.arange(-10.0, 4.01, 0.5, dtype=np.float32)
#: The outermost fall at least this fraction of the steepest one is the fire's edge.
_OUTER_FRAC = 1.0


@dataclass(frozen=True)
class ThermalFront:
    """Result of stages A–B for one frame: the boundaries the later stages refine."""

    logits: np.ndarray  # uint8 (H, W), EMA-smoothed
    mask: np.ndarray  # uint8 0/255 (H, W), regularized (not hole-filled)
    boundaries: list[np.ndarray]  # sub-pixel thermal boundary per region, (N, 2)
    normals: list[np.ndarray]  # outward unit normals, (N, 2)
    on_border: list[np.ndarray]  # bool (N,), samples running along the image border
    threshold_counts: float | None


def _thresholds_counts(
    proxy: np.ndarray,
    lo: int,
    hi: int,
    cfg: PipelineConfig,
    counts_to_kelvin: tuple[float, float] | None,
) -> tuple[float, float] | None:
    """(strong, weak) thresholds in counts; None when the frame holds nothing hot.

    strong: Otsu's t* on the cropped histogram. weak: in the histogram cropped to the cool
    class (levels <= t*), the middle of the empty gap above the unburned-ground peak, which
    separates unburned ground from the cooling burned area (``thermal.ambient_gap``); with no
    such gap there is nothing to separate and weak = strong.
    Without calibration, a frame whose hot class is not ``min_separation`` cool-class
    deviations above the cool mean holds no fire.
    """
    hist = thermal.histogram(proxy)
    c = cfg.otsu_crop_bins
    t_level, _ = thermal.otsu_threshold(hist, crop_bins=c)
    per_level = (hi - lo) / 255.0
    strong = lo + (t_level + 0.5) * per_level
    weak = strong
    gap = thermal.ambient_gap(hist, c, t_level, empty_frac=cfg.gap_empty_frac)
    if gap is not None:
        weak = lo + (gap + 0.5) * per_level
    calibrated = counts_to_kelvin is not None and counts_to_kelvin[0] > 0
    # the clipped hot tail belongs to the hot class here: judge separation on the whole histogram,
    # split at t* or at the gap above unburned ground (a burned area filling much of the frame
    # leaves Otsu's cool class wide, while the ground's own mode stays narrow)
    if not calibrated:
        sep = thermal.separation(hist, t_level)
        if gap is not None:
            sep = max(sep, thermal.separation(hist, gap))
        if sep < cfg.min_separation:
            return None
    return strong, weak


def thermal_front(
    thermal_counts: np.ndarray,
    *,
    cfg: PipelineConfig,
    rp: ResolvedParams,
    state: PipelineState,
    counts_to_kelvin: tuple[float, float] | None,
    timings: dict[str, float],
    timer: Callable[[], float],
) -> ThermalFront:
    """Stages A (Sense) and B (Thermal mask) and the sub-pixel thermal boundary.

    The mask is a double threshold on the temperature proxy, the same hysteresis idea as
    Canny's: Otsu's t* marks pixels that are surely fire (the burning front), and a weak
    threshold (the gap above unburned ground in the cool class) extends them over the
    connected, cooling burned ground behind the front, which is part of the perimeter but
    often colder than t*. Warm ground not connected to a surely hot pixel (a sunlit rock) is
    not fire. With calibration the thresholds are floored at ``min_seed_temp_k`` (strong) and
    ``min_fire_temp_k`` (weak).
    """
    t0 = timer()
    lo, hi = sense.counts_range(
        thermal_counts,
        low_pct=cfg.clip_low_pct,
        high_pct=cfg.clip_high_pct,
        subsample=cfg.sense_subsample,
    )
    # the proxy is only needed for the histogram: build it on a 1/16 subsample of the frame
    sub = np.ascontiguousarray(thermal_counts[::4, ::4])
    proxy_sub = sense.scale_counts(sub, lo=lo, hi=hi)
    t1 = timer()
    timings["sense"] = (t1 - t0) * 1e3
    found = _thresholds_counts(proxy_sub, lo, hi, cfg, counts_to_kelvin)
    if found is not None and state.threshold_counts is not None:
        a = cfg.threshold_ema
        found = (
            a * found[0] + (1.0 - a) * state.threshold_counts,
            a * found[1] + (1.0 - a) * state.weak_threshold_counts,
        )
    state.threshold_counts, state.weak_threshold_counts = found if found else (None, None)
    strong_counts = weak_counts = None
    if found is not None:
        strong_counts, weak_counts = found
        if counts_to_kelvin is not None and counts_to_kelvin[0] > 0:
            gain, offset = counts_to_kelvin
            strong_counts = max(strong_counts, (cfg.min_seed_temp_k - offset) / gain)
            weak_counts = max(weak_counts, (cfg.min_fire_temp_k - offset) / gain)
        weak_counts = min(weak_counts, strong_counts)
    mask, contours = _mask_and_contours(
        thermal_counts, sub, weak_counts, strong_counts, (hi - lo) / 255.0, cfg, rp, state
    )
    t2 = timer()
    timings["mask"] = (t2 - t1) * 1e3
    h, w = mask.shape
    boundaries, normals, borders = [], [], []
    for contour in contours:
        pts = band.resample_closed(contour, step_px=cfg.arc_step_px, smooth=1)
        if len(pts) < 3:
            continue
        on_border = band.border_mask(pts, (h, w), margin_px=1.0)
        nrm = band.outward_normals(pts)
        cross, fall = _thermal_edge(thermal_counts, pts, nrm)
        if on_border.any() and (~on_border).any():
            # a halo can carry the mask onto the border above a fire edge that runs just inside
            # it: where a fire-like edge lies well inside, the sample is no border sample
            typical = float(np.median(fall[~on_border]))
            inside = on_border & (cross <= -2.0) & (fall >= 0.5 * typical)
            on_border &= ~inside
        # the contour runs through the centres of the outermost mask pixels; without a
        # crossing (a flat profile) the edge is half a pixel further out
        cross = np.where(np.isfinite(cross), cross, 0.5)
        # normals of a rounded contour cross in a sharp bay and find its two sides by turns: a
        # running median along the boundary keeps one
        cross = _cyclic_median5(cross)
        b = pts + cross[:, None] * nrm
        b[on_border] = _snap_to_border(pts[on_border], (h, w))
        boundaries.append(b)
        normals.append(nrm)
        borders.append(on_border)
    timings["boundary"] = (timer() - t2) * 1e3
    return ThermalFront(state.logits, mask, boundaries, normals, borders, state.threshold_counts)


def _thermal_edge(
    thermal_counts: np.ndarray, pts: np.ndarray, nrm: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Offset of the thermal edge (steepest fall) along each normal from the contour, and the
    steepness there (counts per px).

    A strong halo can carry the mask contour beyond the search window; where the steepest fall
    lies at the window's inner end, the search continues from there (twice at most).
    """
    offsets = _EDGE_OFFSETS
    mx, my = band.strip_maps(pts, nrm, offsets)
    cross, fall = band.steepest_fall(
        band.sample_strip(thermal_counts, mx, my), offsets, outer_frac=_OUTER_FRAC
    )
    inner = float(offsets[0]) + 2.0
    for _ in range(2):
        far = np.flatnonzero(cross < inner)
        if len(far) == 0:
            break
        start = pts[far] + cross[far, None] * nrm[far]
        mx, my = band.strip_maps(start, nrm[far], offsets)
        more, fall_more = band.steepest_fall(
            band.sample_strip(thermal_counts, mx, my), offsets, outer_frac=_OUTER_FRAC
        )
        cross[far] += np.where(np.isfinite(more), more, 0.0)
        fall[far] = fall_more
    return cross, fall


def _cyclic_median5(v: np.ndarray) -> np.ndarray:
    """Median of each sample and its two neighbours either side along a closed boundary."""
    if len(v) < 5:
        return v
    stack = np.stack([band.cyclic_shift(v, k) for k in (-2, -1, 0, 1, 2)])
    return np.median(stack, axis=0)


def _union(a, b):
    if a is None:
        return b
    if b is None:
        return a
    return (min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3]))


def _mask_and_contours(thermal_counts, sub, weak_counts, strong_counts, per_level, cfg, rp, state):
    """Logits + EMA, open–close, seeded outer contours: on the hot window of the frame only.

    The window is the bounding box of the subsample pixels above the weak threshold, grown by
    a margin (subsample stride, the structuring element, the crossing search), united with the
    window where the stored logits were last at or above the boundary. Outside it both the new
    and the stored logits are below the boundary, so the mask is empty there whatever the EMA;
    those logits are left as they are (not updated) rather than computed for nothing.
    """
    h, w = thermal_counts.shape
    step = 4  # the subsample stride of ``sub``
    margin = step + 2 * rp.morph_radius_px + 4
    new_roi = None
    if weak_counts is not None:
        hot = cv2.compare(sub, float(weak_counts), cv2.CMP_GT)
        if cv2.countNonZero(hot):
            bx, by, bw, bh = cv2.boundingRect(hot)
            new_roi = (
                max(0, step * bx - margin),
                max(0, step * by - margin),
                min(w, step * (bx + bw) + margin),
                min(h, step * (by + bh) + margin),
            )
    if state.logits is None or state.logits.shape != (h, w):
        state.logits, state.hot_roi = np.zeros((h, w), np.uint8), None
        first = True
    else:
        first = False
    roi = _union(new_roi, state.hot_roi)
    mask = np.zeros((h, w), np.uint8)
    if roi is None:
        return mask, []
    x0, y0, x1, y1 = roi
    if weak_counts is None:
        new = np.zeros((y1 - y0, x1 - x0), np.uint8)
    else:
        new = thermal.logits_from_counts(
            thermal_counts[y0:y1, x0:x1],
            threshold_counts=weak_counts,
            counts_per_level=per_level,
            ramp_levels=cfg.logit_ramp_levels,
        )
    window = state.logits[y0:y1, x0:x1]
    logits = new if first else thermal.ema_logits(new, window, alpha=cfg.mask_ema)
    window[...] = logits
    raw = thermal.mask_from_logits(logits)
    bx, by, bw, bh = cv2.boundingRect(raw)
    state.hot_roi = (
        None
        if bw == 0
        else (
            max(0, x0 + bx - margin),
            max(0, y0 + by - margin),
            min(w, x0 + bx + bw + margin),
            min(h, y0 + by + bh + margin),
        )
    )
    sub_mask = thermal.open_close(raw, radius_px=rp.morph_radius_px)
    mask[y0:y1, x0:x1] = sub_mask
    contours = thermal.outer_contours(sub_mask, min_area_px=rp.min_region_px)
    if not contours or strong_counts is None:
        return mask, []
    # seeds: a few surely-hot subsample pixels inside a region settle it at once; only a
    # region without one gets the exact full-resolution test
    sy, sx = np.nonzero(cv2.compare(sub, float(strong_counts), cv2.CMP_GT))
    seed_xy = np.stack([sx * step - x0, sy * step - y0], axis=1).astype(np.float32)
    strong = None
    seeded = []
    for c in contours:
        if _has_subsample_seed(c, seed_xy):
            seeded.append(c)
            continue
        if strong is None:
            strong = cv2.compare(thermal_counts[y0:y1, x0:x1], float(strong_counts), cv2.CMP_GT)
        if thermal.region_has_seed(c, strong):
            seeded.append(c)
    origin = np.array([x0, y0], dtype=np.int32)
    return mask, [c + origin for c in seeded]


def _has_subsample_seed(contour: np.ndarray, seed_xy: np.ndarray, tries: int = 16) -> bool:
    """True if one of up to ``tries`` seed points in the contour's bounding box is inside it."""
    if len(seed_xy) == 0:
        return False
    x, y, w, h = cv2.boundingRect(contour.reshape(-1, 1, 2).astype(np.int32))
    inside = seed_xy[
        (seed_xy[:, 0] >= x)
        & (seed_xy[:, 0] < x + w)
        & (seed_xy[:, 1] >= y)
        & (seed_xy[:, 1] < y + h)
    ]
    if len(inside) == 0:
        return False
    poly = contour.reshape(-1, 1, 2).astype(np.float32)
    for i in np.linspace(0, len(inside) - 1, num=min(tries, len(inside))).astype(int):
        if cv2.pointPolygonTest(poly, (float(inside[i, 0]), float(inside[i, 1])), False) >= 0:
            return True
    return False


def _snap_to_border(pts: np.ndarray, shape: tuple[int, int], margin: float = 1.0) -> np.ndarray:
    h, w = shape
    out = pts.copy()
    x, y = out[:, 0], out[:, 1]
    x[x <= margin] = 0.0
    y[y <= margin] = 0.0
    x[x >= w - 1 - margin] = w - 1
    y[y >= h - 1 - margin] = h - 1
    # the sample nearest an image corner the region fills becomes that corner exactly: the
    # boundary samples are 2 px apart and would otherwise cut the corner pixel off
    corner = 2.5
    near_x = (x <= corner) | (x >= w - 1 - corner)
    near_y = (y <= corner) | (y >= h - 1 - corner)
    both = near_x & near_y
    x[both] = np.where(x[both] < w / 2, 0.0, w - 1.0)
    y[both] = np.where(y[both] < h / 2, 0.0, h - 1.0)
    return out
