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

import functools
import time
from collections.abc import Callable

import numpy as np

from . import band, fuse, sense, simplify
from .config import MODES, ConfigError, PipelineConfig, ResolvedParams
from .front import thermal_front
from .perimeter import Perimeter, check_frame
from .state import PipelineState, blend_vertices

__all__ = ["Pipeline", "fuse_boundary"]


@functools.lru_cache(maxsize=32)
def _resolve(cfg: PipelineConfig, gsd_m: float) -> ResolvedParams:
    # frozen config and GSD in, frozen parameters out: resolved once per (config, altitude)
    return cfg.resolve(gsd_m)


@functools.lru_cache(maxsize=32)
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
        rp = _resolve(cfg, float(gsd_m))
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
