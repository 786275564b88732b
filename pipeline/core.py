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
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from . import band, fuse, register, sense, simplify
from .config import MODES, ConfigError, PipelineConfig, ResolvedParams
from .front import thermal_front
from .perimeter import Perimeter, check_frame
from .state import PipelineState, blend_vertices

__all__ = ["Pipeline", "band_evidence", "boundary_sigma_px", "expected_iou", "fuse_band"]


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
        minority_weight=cfg.minority_polarity_weight,
    )


def _rgb_pixel_in_thermal_px(thermal_to_rgb: np.ndarray, boundary: np.ndarray) -> float:
    """Size of one RGB pixel in thermal pixels near the boundary (local homography scale)."""
    c = boundary.mean(axis=0)
    probe = c + np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    q = band.apply_homography(thermal_to_rgb, probe)
    jac = np.stack([q[1] - q[0], q[2] - q[0]], axis=1)
    scale = float(np.sqrt(abs(np.linalg.det(jac))))  # RGB px per thermal px
    return float(np.clip(1.0 / max(scale, 1e-6), 0.25, 1.0))


@dataclass
class _Band:
    """One boundary's rectified RGB band and its edge evidence (stage C)."""

    boundary: np.ndarray
    normals: np.ndarray
    on_border: np.ndarray
    offsets: np.ndarray
    evidence: fuse.EdgeEvidence


def band_evidence(
    rgb: np.ndarray,
    thermal_to_rgb: np.ndarray,
    boundary: np.ndarray,
    normals: np.ndarray,
    on_border: np.ndarray,
    *,
    half_width_px: float,
    cfg: PipelineConfig,
    fp: fuse.FuseParams,
) -> _Band:
    """Stage C for one boundary: the RGB band through ``thermal_to_rgb``, Canny, evidence."""
    step_px = cfg.band_step_px or _rgb_pixel_in_thermal_px(thermal_to_rgb, boundary)
    offsets = band.band_offsets(half_width_px=half_width_px, step_px=step_px)
    mx, my = band.strip_maps(boundary, normals, offsets, homography=thermal_to_rgb)
    strip = band.sample_strip(rgb, mx, my)
    lum = sense.luminance(strip) if cfg.use_luminance else strip[..., 1]
    ev = fuse.edge_evidence(lum.astype(np.float32), offsets, fp)
    return _Band(boundary, normals, on_border, offsets, ev)


def _select(
    b: _Band, fp: fuse.FuseParams, expected, gate_px: float
) -> tuple[np.ndarray, np.ndarray]:
    off, conf, pol = fuse.select_edges(
        b.evidence, b.offsets, fp, expected_px=expected, gate_px=gate_px
    )
    off[b.on_border] = np.nan
    off = fuse.prune_fragments(
        off, min_samples=fp.min_fragment_samples, max_step_px=fp.max_offset_step_px, polarity=pol
    )
    return off, np.where(np.isfinite(off), conf, 0.0)


def fuse_band(
    b: _Band,
    off: np.ndarray,
    *,
    cfg: PipelineConfig,
    fp: fuse.FuseParams,
    carry: fuse.CarryMemory,
    fallback_offset_px: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Stage D after selection: bridging, carry-over, thermal fallback → fused samples.

    ``off`` are registration-corrected RGB offsets along the normals (NaN where unsupported).

    Returns
    -------
    points : ndarray (N, 2) — fused boundary samples (thermal px)
    source : ndarray of int8 (N,) — ``fuse.SOURCE_*`` per sample
    """
    supported = np.isfinite(off)
    off = fuse.bridge_gaps(off, max_gap=fp.bridge_gap_samples)
    source = np.full(len(off), fuse.SOURCE_THERMAL, dtype=np.int8)
    source[supported] = fuse.SOURCE_RGB
    source[np.isfinite(off) & ~supported] = fuse.SOURCE_BRIDGED
    missing = ~np.isfinite(off) & ~b.on_border
    if missing.any():
        remembered = carry.lookup(b.boundary[missing], max_age=cfg.carry_frames)
        got = np.isfinite(remembered)
        idx = np.flatnonzero(missing)
        off[idx[got]] = remembered[got]
        source[idx[got]] = fuse.SOURCE_CARRIED
        off[idx[~got]] = fallback_offset_px
    carry.update(b.boundary[supported], off[supported])
    # both cameras measured the edge: the RGB position, pulled a little towards the thermal one
    # (shifted by their typical offset), averages out part of either sensor's error
    off = fallback_offset_px + cfg.rgb_weight * (off - fallback_offset_px)
    off[b.on_border] = 0.0
    source[b.on_border] = fuse.SOURCE_BORDER
    return b.boundary + off[:, None] * b.normals, source


def boundary_sigma_px(source: np.ndarray, *, rgb_px: float, thermal_px: float) -> np.ndarray:
    """Typical position error of each fused sample, by where it came from (thermal px).

    An RGB-supported sample is as good as the RGB edges agree with the registration model;
    bridged and carried samples are interpolated or remembered from such samples; a thermal
    sample has the thermal boundary's own error; a sample on the image border has none.
    """
    table = np.zeros(5)
    table[fuse.SOURCE_RGB] = rgb_px
    table[fuse.SOURCE_BRIDGED] = 1.5 * rgb_px
    table[fuse.SOURCE_CARRIED] = 2.0 * rgb_px
    table[fuse.SOURCE_THERMAL] = thermal_px
    return table[source]


def expected_iou(sigma_px: np.ndarray, step_px: float, area_px2: float) -> float:
    """The IoU a perimeter would have if each sample were off by its typical error.

    The region gained or lost along the boundary is about ``Σ σ_i·Δs`` pixels: the confidence
    is ``1 − Σ σ_i·Δs / A`` for a perimeter enclosing ``A`` pixels, clipped to [0, 1] (0 for
    nothing found). A long boundary around a small fire, or one that rests on the thermal
    image alone, gets less.
    """
    if area_px2 <= 0:
        return 0.0
    return float(np.clip(1.0 - float(np.sum(sigma_px)) * step_px / area_px2, 0.0, 1.0))


def _area_px2(polylines: list[np.ndarray]) -> float:
    total = 0.0
    for p in polylines:
        x, y = p[:, 0], p[:, 1]
        total += 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))
    return total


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
        self._last: Perimeter | None = None  # the last observed frame's result

    def reset(self) -> None:
        """Forget the cross-frame state."""
        self.state.reset()
        self._last = None

    def process_frame(self, frame, *, t_s: float | None = None, pose=None) -> Perimeter:
        """:meth:`process` on a rendered frame pair: anything with ``thermal_counts``, ``rgb``,
        ``gsd_m``, ``thermal_to_rgb``, ``t_s``, ``counts_to_kelvin``, ``thermal_intrinsics``
        and ``pose`` (``sim``'s rendered frames). ``t_s`` and ``pose`` replace the frame's own
        (a runtime stamps its own time and hands its estimated pose, not the true one)."""
        return self.process(
            frame.thermal_counts,
            frame.rgb,
            gsd_m=frame.gsd_m,
            thermal_to_rgb=frame.thermal_to_rgb,
            t_s=frame.t_s if t_s is None else t_s,
            counts_to_kelvin=frame.counts_to_kelvin,
            thermal_intrinsics=frame.thermal_intrinsics,
            pose=frame.pose if pose is None else pose,
        )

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
        rgb : ndarray of uint8, shape (H', W', 3), BGR
            May be None in ``thermal-only`` and ``otsu-fill``.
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
        needs_rgb = self.mode not in ("thermal-only", "otsu-fill")
        check_frame(thermal_counts, rgb if needs_rgb else None, thermal_to_rgb)
        if self.state.is_repeat(thermal_counts) and self._last is not None:
            # A frozen thermal image (FFC) is no new observation: the last observed frame's
            # perimeter stands, with its own time; the state stays with that frame, and the
            # next real one is moved there from that frame's pose.
            return replace(self._last, repeated=True, stage_ms={"total": (timer() - t_start) * 1e3})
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
            polylines, confidence, diagnostics = self._fusion_family(
                thermal_counts, rgb, h_rgb, cfg, rp, counts_to_kelvin, timings
            )
        else:
            from . import baselines

            diagnostics = {}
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
        self._last = Perimeter(
            polylines_px=tuple(polylines),
            closed=tuple(True for _ in polylines),
            polylines_m=polylines_m,
            confidence=float(confidence),
            gsd_m=float(gsd_m),
            t_s=float(t_s),
            stage_ms=timings,
            diagnostics=diagnostics,
        )
        return self._last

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
        raw, sigmas = [], []
        diagnostics: dict[str, float] = {}
        if self.mode == "thermal-only":
            raw = list(front.boundaries)
            sigmas = [np.where(e, 0.0, cfg.sigma_thermal_px) for e in front.on_border]
        elif front.boundaries:
            raw, sigmas, diagnostics = self._fuse(front, rgb, h_rgb, cfg, rp, timings)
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
        sigma = np.concatenate(sigmas) if sigmas else np.zeros(0)
        confidence = expected_iou(sigma, cfg.arc_step_px, _area_px2(out)) if out else 0.0
        return out, confidence, diagnostics

    def _fuse(self, front, rgb, h_rgb, cfg, rp, timings):
        """Stages C–D over every boundary of the frame, with the registration estimate."""
        timer = self._timer
        state = self.state
        t0 = timer()
        shape = front.mask.shape
        h, w = shape
        if state.carry is None or state.carry.shape != shape:
            state.carry = fuse.CarryMemory(shape, cfg.carry_cell_px)
        if state.registration is None:
            state.registration = register.Registration(
                centre_x_px=0.5 * (w - 1), centre_y_px=0.5 * (h - 1)
            )
            state.registration_search_px = (
                cfg.registration_search_px if cfg.estimate_registration else 0.0
            )
        fp = _fuse_params(cfg, rp)
        centre = (state.registration.centre_x_px, state.registration.centre_y_px)
        search = state.registration_search_px

        def evidence():
            reg = state.registration
            h_eff = h_rgb @ reg.matrix() if cfg.estimate_registration else h_rgb
            half = max(rp.gate_px + search + abs(state.fallback_offset_px), rp.band_half_width_px)
            return [
                band_evidence(rgb, h_eff, b, n, e, half_width_px=half, cfg=cfg, fp=fp)
                for b, n, e in zip(front.boundaries, front.normals, front.on_border, strict=True)
            ]

        bands = evidence()
        t_reg = 0.0
        fit = rejected = None
        # a settled estimate is measured again every few frames (a rig's error drifts slowly)
        settled = (
            state.registration_fits >= 3
            and search <= 2.0 * cfg.registration_min_search_px + 1e-9
            and state.frames % cfg.registration_every_frames != 0
        )
        n_samples = sum(int((~e).sum()) for e in front.on_border)
        if cfg.estimate_registration and not settled:
            before = state.registration
            for round_no in range(1 + cfg.registration_rounds):
                t_fit = timer()
                fit = self._measure_registration(bands, rp.gate_px + search, centre, cfg)
                t_reg += timer() - t_fit
                if fit is None or self._fit_is_good(fit, cfg, n_samples):
                    break
                # the edges do not agree on one rigid error yet; when the fit still moves the
                # estimate a good deal (an error partly beyond the search window, at start-up)
                # take it whole and look again, else this frame measures nothing
                size = register.Registration(fit.shift_x_px, fit.shift_y_px, fit.rot_rad, *centre)
                if round_no == cfg.registration_rounds or size.max_displacement_px(w, h) < 0.5:
                    break
                state.registration = state.registration.plus(
                    fit.shift_x_px, fit.shift_y_px, fit.rot_rad
                ).clipped(cfg.registration_max_px, math.radians(cfg.registration_max_deg))
                bands = evidence()
            if fit is not None and not self._fit_is_good(fit, cfg, n_samples):
                rejected, fit = fit, None
            if fit is None and state.registration is not before:
                # the second looks found no agreement either: forget them
                state.registration = before
                bands = evidence()
        t1 = timer()
        timings["edges"] = (t1 - t0 - t_reg) * 1e3
        timings["registration"] = t_reg * 1e3
        # RGB positions are used only through a registration that has been measured
        use_rgb = fit is not None or state.registration_fits > 0 or not cfg.estimate_registration
        raw, sigmas = [], []
        n_rgb = n_all = 0
        rgb_sigma = cfg.sigma_rgb_floor_px
        if fit is not None:
            rgb_sigma = max(rgb_sigma, fit.residual_mad_px)
        for b in bands:
            if fit is not None:
                expected = fit.predicted_offset_px(b.boundary, b.normals, centre)
                correction = fit.residual_shift_px(b.boundary, b.normals, centre)
                fallback = fit.bias_px
            else:
                expected, correction = state.fallback_offset_px, 0.0
                fallback = state.fallback_offset_px
            if use_rgb:
                off, _conf = _select(b, fp, expected, rp.gate_px)
            else:
                off = np.full(len(b.boundary), np.nan)
            n_rgb += int(np.isfinite(off).sum())
            n_all += int((~b.on_border).sum())
            pts, source = fuse_band(
                b,
                off - correction,
                cfg=cfg,
                fp=fp,
                carry=state.carry,
                fallback_offset_px=fallback,
            )
            raw.append(pts)
            sigmas.append(
                boundary_sigma_px(source, rgb_px=rgb_sigma, thermal_px=cfg.sigma_thermal_px)
            )
        diagnostics = {"rgb_support": n_rgb / n_all if n_all else 0.0}
        if rejected is not None:
            diagnostics["registration_rejected_residual_px"] = rejected.residual_mad_px
        if fit is not None:
            self._update_registration(
                fit,
                centre,
                search,
                np.concatenate([b.boundary for b in bands]),
                np.concatenate([b.normals for b in bands]),
                cfg,
            )
            diagnostics.update(
                registration_residual_px=fit.residual_mad_px,
                thermal_rgb_offset_px=fit.bias_px,
            )
        r = state.registration
        diagnostics.update(
            registration_x_px=r.shift_x_px,
            registration_y_px=r.shift_y_px,
            registration_rot_deg=math.degrees(r.rot_rad),
        )
        timings["fuse"] = (timer() - t1) * 1e3
        return raw, sigmas, diagnostics

    def _measure_registration(self, bands, window_px, centre, cfg):
        """One frame's fit of the residual misregistration from the bands' candidate edges."""
        state = self.state
        cols, offs, weights = [], [], []
        start = 0
        for b in bands:
            ev = b.evidence
            o = b.offsets[ev.rows].astype(np.float64)
            near = np.abs(o - state.fallback_offset_px) <= window_px
            cols.append(ev.cols[near] + start)
            offs.append(o[near])
            weights.append(
                ev.value[near] * np.where(ev.major[near], 1.0, cfg.minority_polarity_weight)
            )
            start += len(b.boundary)
        return register.fit_residual(
            np.concatenate([b.boundary for b in bands]),
            np.concatenate([b.normals for b in bands]),
            np.concatenate(cols),
            np.concatenate(offs),
            np.concatenate(weights),
            centre_px=centre,
            reach_px=window_px,
            prior_samples=cfg.registration_prior_samples,
            bias_prior_samples=cfg.registration_bias_prior_samples,
            min_samples=cfg.registration_min_samples,
        )

    @staticmethod
    def _fit_is_good(fit, cfg, n_samples: int) -> bool:
        # the RGB edges of most of the boundary agree with one rigid misregistration, and lie
        # where the thermal edge is
        return (
            fit.samples >= cfg.registration_min_coverage * n_samples
            and fit.residual_mad_px <= cfg.registration_max_residual_px
            and abs(fit.bias_px) <= cfg.registration_max_bias_px
        )

    def _update_registration(self, fit, centre, search, points, normals, cfg) -> None:
        state = self.state
        a = cfg.threshold_ema
        # the thermal boundary's typical offset from the RGB edge, used where RGB is silent
        state.fallback_offset_px = a * fit.bias_px + (1 - a) * state.fallback_offset_px
        # the first fits are taken whole, later ones smoothed (a rig's error drifts slowly)
        state.registration_fits += 1
        g = max(cfg.registration_gain, 1.0 / state.registration_fits)
        state.registration = state.registration.plus(
            g * fit.shift_x_px, g * fit.shift_y_px, g * fit.rot_rad
        ).clipped(cfg.registration_max_px, math.radians(cfg.registration_max_deg))
        # how far this frame's edges were from where the estimate put them
        miss = float(np.percentile(np.abs(fit.residual_shift_px(points, normals, centre)), 95))
        state.registration_search_px = float(
            np.clip(
                0.5 * search + 2.0 * miss,
                cfg.registration_min_search_px,
                cfg.registration_search_px,
            )
        )


def _clip(points: np.ndarray, w: int, h: int) -> np.ndarray:
    out = np.asarray(points, dtype=np.float64).copy()
    np.clip(out[:, 0], 0.0, w - 1.0, out=out[:, 0])
    np.clip(out[:, 1], 0.0, h - 1.0, out=out[:, 1])
    return out
