"""The pipeline: Sense → Thermal mask → Edge extract → Fuse → Simplify, per frame.

:class:`Pipeline` owns the configuration, the mode and the cross-frame :class:`PipelineState`;
every stage it calls is a pure array function from the stage modules. The per-stage timings in
``Perimeter.stage_ms`` are diagnostics measured with an injectable timer; no decision depends
on them, and time itself (``t_s``) is an argument.

Per frame (fusion):

1. Sense — percentiles of a 1/16 subsample give the radiometric scaling; the proxy histogram
   is built on that subsample.
2. Thermal mask — Otsu t* (seeds) and the gap above unburned ground (weak threshold) on the
   cropped histogram, both EMA-smoothed in counts; full-resolution mask logits straight from
   counts, EMA-smoothed; open–close with radius r; outer contours (hole filling) of seeded
   regions larger than the minimum area.
3. Sub-pixel thermal boundary — half-maximum crossing along each contour normal.
4. Edge extract — the RGB band around that boundary, resampled through the homography into a
   rectified strip; Sobel, direction table, NMS, hysteresis on the strip only.
5. Fuse — per boundary sample, the best gated edge (d_g, τ_e, polarity, contrast), pruned
   fragments, bridged gaps, temporal carry-over, thermal fallback shifted by the typical
   RGB–thermal offset.
6. Simplify — corner veto, RDP (ε), L_min, angle bounds, cap K, vertex EMA.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np

from . import band, fuse, sense, simplify, thermal
from .config import MODES, ConfigError, PipelineConfig, ResolvedParams
from .perimeter import Perimeter, check_frame
from .state import PipelineState, blend_vertices

__all__ = ["Pipeline", "ThermalFront", "thermal_front"]

#: Offsets searched for the thermal threshold crossing around the mask contour (thermal px).
#: Offsets (thermal px, + outwards) searched for the half-maximum crossing around the contour.
_CROSSING_OFFSETS = np.arange(-4.0, 2.01, 0.5, dtype=np.float32)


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
    # the clipped hot tail belongs to the hot class here: judge separation on the whole histogram
    if not calibrated and thermal.separation(hist, t_level) < cfg.min_separation:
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
        mx, my = band.strip_maps(pts, nrm, _CROSSING_OFFSETS)
        strip = band.sample_strip(thermal_counts, mx, my)
        cross = band.half_max_crossing(strip, _CROSSING_OFFSETS, floor=weak_counts)
        # the contour runs through the centres of the outermost mask pixels; without a
        # crossing (a flat profile) the edge is half a pixel further out
        cross = np.where(np.isfinite(cross), cross, 0.5)
        b = pts + cross[:, None] * nrm
        b[on_border] = _snap_to_border(pts[on_border], (h, w))
        boundaries.append(b)
        normals.append(nrm)
        borders.append(on_border)
    timings["boundary"] = (timer() - t2) * 1e3
    return ThermalFront(state.logits, mask, boundaries, normals, borders, state.threshold_counts)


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
    strong = cv2.compare(thermal_counts[y0:y1, x0:x1], float(strong_counts), cv2.CMP_GT)
    origin = np.array([x0, y0], dtype=np.int32)
    return mask, [c + origin for c in contours if thermal.region_has_seed(c, strong)]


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


def _fuse_params(cfg: PipelineConfig, rp: ResolvedParams) -> fuse.FuseParams:
    return fuse.FuseParams(
        gate_px=rp.gate_px,
        tau_e=cfg.tau_e,
        canny_low=cfg.canny_low,
        canny_high=cfg.canny_high,
        confidence_full_magnitude=cfg.confidence_full_magnitude,
        min_contrast_levels=cfg.min_contrast_levels,
        min_fragment_samples=max(2, round(cfg.min_fragment_px / cfg.arc_step_px)),
        max_offset_step_px=cfg.max_offset_step_px,
        bridge_gap_samples=max(0, round(cfg.bridge_gap_px / cfg.arc_step_px)),
        use_direction_table=cfg.use_direction_table,
    )


def _rgb_pixel_in_thermal_px(thermal_to_rgb: np.ndarray, boundary: np.ndarray) -> float:
    """Size of one RGB pixel in thermal pixels near the boundary (local homography scale)."""
    c = boundary.mean(axis=0)
    probe = c + np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    q = band.apply_homography(thermal_to_rgb, probe)
    jac = np.stack([q[1] - q[0], q[2] - q[0]], axis=1)
    scale = float(np.sqrt(abs(np.linalg.det(jac))))  # RGB px per thermal px
    return float(np.clip(1.0 / max(scale, 1e-6), 0.25, 1.0))


def fuse_boundary(
    rgb: np.ndarray,
    thermal_to_rgb: np.ndarray,
    boundary: np.ndarray,
    normals: np.ndarray,
    on_border: np.ndarray,
    *,
    cfg: PipelineConfig,
    rp: ResolvedParams,
    carry: fuse.CarryMemory,
    fallback_offset_px: float,
    timings: dict[str, float],
    timer: Callable[[], float],
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Stages C–D for one boundary: RGB band edges → fused raw polyline.

    Returns
    -------
    points : ndarray (N, 2) — fused boundary samples (thermal px)
    source : ndarray of int8 (N,) — ``fuse.SOURCE_*`` per sample
    confidence : ndarray (N,) — per-sample confidence
    rgb_offset_median : float — median RGB offset of supported samples (NaN if none)
    """
    t0 = timer()
    step_px = cfg.band_step_px or _rgb_pixel_in_thermal_px(thermal_to_rgb, boundary)
    offsets = band.band_offsets(half_width_px=rp.band_half_width_px, step_px=step_px)
    mx, my = band.strip_maps(boundary, normals, offsets, homography=thermal_to_rgb)
    strip = band.sample_strip(rgb, mx, my)
    lum = sense.luminance(strip) if cfg.use_luminance else strip[..., 1]
    lum = lum.astype(np.float32)
    fp = _fuse_params(cfg, rp)
    off, conf, _polarity = fuse.edge_candidates(lum, offsets, fp, centre_px=fallback_offset_px)
    t1 = timer()
    timings["edges"] = timings.get("edges", 0.0) + (t1 - t0) * 1e3
    off[on_border] = np.nan
    off = fuse.prune_fragments(
        off, min_samples=fp.min_fragment_samples, max_step_px=fp.max_offset_step_px
    )
    supported = np.isfinite(off)
    conf = np.where(supported, conf, 0.0)
    n_sup = int(supported.sum())
    median = float(np.sort(off[supported])[n_sup // 2]) if n_sup >= 8 else float("nan")
    off = fuse.bridge_gaps(off, max_gap=fp.bridge_gap_samples)
    source = np.full(len(off), fuse.SOURCE_THERMAL, dtype=np.int8)
    source[supported] = fuse.SOURCE_RGB
    bridged = np.isfinite(off) & ~supported
    source[bridged] = fuse.SOURCE_BRIDGED
    mean_conf = float(conf[supported].mean()) if supported.any() else 0.0
    conf[bridged] = 0.8 * mean_conf
    missing = ~np.isfinite(off) & ~on_border
    if missing.any():
        remembered = carry.lookup(boundary[missing], max_age=cfg.carry_frames)
        got = np.isfinite(remembered)
        idx = np.flatnonzero(missing)
        off[idx[got]] = remembered[got]
        source[idx[got]] = fuse.SOURCE_CARRIED
        conf[idx[got]] = cfg.carry_confidence_factor * max(mean_conf, 0.5)
        rest = idx[~got]
        off[rest] = fallback_offset_px
        conf[rest] = cfg.thermal_fallback_confidence
    carry.update(boundary[supported], off[supported])
    off[on_border] = 0.0
    source[on_border] = fuse.SOURCE_BORDER
    points = boundary + off[:, None] * normals
    timings["fuse"] = timings.get("fuse", 0.0) + (timer() - t1) * 1e3
    return points, source, conf, median


class Pipeline:
    """One perception pipeline with its cross-frame state.

    Parameters
    ----------
    config : PipelineConfig or None
        Defaults to ``PipelineConfig()``.
    mode : str
        One of :data:`pipeline.MODES`.
    timer : callable returning seconds, optional
        Used only for the ``stage_ms`` diagnostics (default ``time.perf_counter``).
    """

    def __init__(
        self,
        config: PipelineConfig | None = None,
        mode: str = "fusion",
        *,
        timer: Callable[[], float] = time.perf_counter,
    ) -> None:
        if mode not in MODES:
            raise ConfigError(f"unknown pipeline mode {mode!r}; choose one of {', '.join(MODES)}")
        self.config = config if config is not None else PipelineConfig()
        self.mode = mode
        self.state = PipelineState()
        self._timer = timer

    def reset(self) -> None:
        """Forget the cross-frame state."""
        self.state.reset()

    def process(
        self,
        thermal_counts: np.ndarray,
        rgb: np.ndarray | None,
        *,
        gsd_m: float,
        thermal_to_rgb: np.ndarray | None,
        t_s: float,
        counts_to_kelvin: tuple[float, float] | None = None,
        thermal_intrinsics=None,
        pose=None,
    ) -> Perimeter:
        """Turn one synchronized thermal + RGB frame pair into a :class:`Perimeter`.

        Parameters
        ----------
        thermal_counts : ndarray of uint16 or uint8, shape (H, W)
            Raw radiometric counts.
        rgb : ndarray of uint8, shape (H', W', 3), BGR; may be None in ``thermal-only`` mode.
        gsd_m : float
            Thermal ground sample distance, metres per pixel.
        thermal_to_rgb : ndarray (3, 3)
            Homography from thermal pixels to RGB pixels.
        t_s : float
            Frame time, seconds (stamped on the result).
        counts_to_kelvin : (gain, offset), optional
            Radiometric calibration ``K = gain·counts + offset``.
        thermal_intrinsics : pipeline.camera.CameraIntrinsics, optional
        pose : pipeline.camera.CameraPose, optional
            With ``thermal_intrinsics``: world-metre output and motion-compensated state.

        Raises
        ------
        PipelineInputError
            For an unusable frame (the message says what is wrong).
        """
        timer = self._timer
        t_start = timer()
        needs_rgb = self.mode != "thermal-only"
        check_frame(thermal_counts, rgb if needs_rgb else None, thermal_to_rgb)
        cfg = self.config
        rp = cfg.resolve(gsd_m)
        timings: dict[str, float] = {}
        shape = thermal_counts.shape
        w2p = None
        if thermal_intrinsics is not None and pose is not None:
            from . import camera

            w2p = camera.homography_world_to_pixel(thermal_intrinsics, pose)
        self.state.move_to(w2p, shape)
        h_rgb = None if thermal_to_rgb is None else np.asarray(thermal_to_rgb, dtype=np.float64)
        if self.mode in ("fusion", "thermal-only", "fusion-no-rdp"):
            polylines, confidence = self._fusion_family(
                thermal_counts, rgb, h_rgb, cfg, rp, counts_to_kelvin, timings
            )
        else:
            from . import baselines

            polylines, confidence = baselines.run(
                self.mode,
                thermal_counts,
                rgb,
                h_rgb,
                cfg=cfg,
                rp=rp,
                state=self.state,
                counts_to_kelvin=counts_to_kelvin,
                timings=timings,
                timer=timer,
            )
        self.state.frames += 1
        polylines_m = None
        if w2p is not None:
            from . import camera

            polylines_m = tuple(
                camera.pixel_to_world(thermal_intrinsics, pose, p) for p in polylines
            )
        timings["total"] = (timer() - t_start) * 1e3
        return Perimeter(
            polylines_px=tuple(polylines),
            closed=tuple(True for _ in polylines),
            polylines_m=polylines_m,
            confidence=float(confidence),
            gsd_m=float(gsd_m),
            t_s=float(t_s),
            stage_ms=timings,
        )

    def _fusion_family(self, thermal_counts, rgb, h_rgb, cfg, rp, counts_to_kelvin, timings):
        timer = self._timer
        state = self.state
        front = thermal_front(
            thermal_counts,
            cfg=cfg,
            rp=rp,
            state=state,
            counts_to_kelvin=counts_to_kelvin,
            timings=timings,
            timer=timer,
        )
        raw, confs = [], []
        if self.mode == "thermal-only":
            raw = list(front.boundaries)
        else:
            if state.carry is None or state.carry.shape != thermal_counts.shape:
                state.carry = fuse.CarryMemory(thermal_counts.shape, cfg.carry_cell_px)
            medians = []
            for b, nrm, border in zip(
                front.boundaries, front.normals, front.on_border, strict=True
            ):
                pts, source, conf, median = fuse_boundary(
                    rgb,
                    h_rgb,
                    b,
                    nrm,
                    border,
                    cfg=cfg,
                    rp=rp,
                    carry=state.carry,
                    fallback_offset_px=state.fallback_offset_px,
                    timings=timings,
                    timer=timer,
                )
                raw.append(pts)
                confs.append(np.where(source == fuse.SOURCE_BORDER, np.nan, conf))
                if np.isfinite(median):
                    medians.append(median)
            if medians:
                # where RGB is silent the thermal boundary is shifted by the offset RGB shows
                # elsewhere (e.g. the hot-gas halo that widens the thermal mask)
                a = cfg.threshold_ema
                state.fallback_offset_px = (
                    a * float(np.median(medians)) + (1 - a) * state.fallback_offset_px
                )
        t0 = timer()
        h, w = thermal_counts.shape
        if self.mode == "fusion-no-rdp":
            out = [_clip(p, w, h) for p in raw]
        else:
            sp = simplify.SimplifyParams(
                eps_px=rp.rdp_eps_px,
                min_segment_px=rp.min_segment_px,
                min_turn_deg=cfg.min_turn_deg,
                min_interior_deg=cfg.min_interior_deg,
                corner_turn_deg=cfg.corner_turn_deg,
                corner_window_px=cfg.corner_window_px,
                max_vertices=cfg.max_vertices,
            )
            out = []
            for p in raw:
                edge = (p[:, 0] <= 0) | (p[:, 0] >= w - 1) | (p[:, 1] <= 0) | (p[:, 1] >= h - 1)
                v = simplify.simplify_closed(p, sp, on_border=edge)
                # vertices on the image border stay exactly there (the filled perimeter must
                # reach the border pixels); the others are smoothed across frames
                fixed = (v[:, 0] <= 0) | (v[:, 0] >= w - 1) | (v[:, 1] <= 0) | (v[:, 1] >= h - 1)
                blended = blend_vertices(
                    v, state.polylines_px, alpha=cfg.vertex_ema, gate_px=rp.vertex_gate_px
                )
                blended[fixed] = v[fixed]
                out.append(_clip(blended, w, h))
            state.polylines_px = out
        timings["simplify"] = (timer() - t0) * 1e3
        all_conf = np.concatenate(confs) if confs else np.zeros(0)
        all_conf = all_conf[np.isfinite(all_conf)]
        if not out:
            confidence = 0.0
        elif self.mode == "thermal-only":
            confidence = cfg.thermal_fallback_confidence  # never any RGB support
        else:
            confidence = float(all_conf.mean()) if all_conf.size else 1.0
        return out, confidence


def _clip(points: np.ndarray, w: int, h: int) -> np.ndarray:
    out = np.asarray(points, dtype=np.float64).copy()
    np.clip(out[:, 0], 0.0, w - 1.0, out=out[:, 0])
    np.clip(out[:, 1], 0.0, h - 1.0, out=out[:, 1])
    return out
