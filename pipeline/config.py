"""Pipeline parameters: one frozen dataclass, with the paper's GSD ties made explicit.

Lengths that the paper ties to the ground sample distance (the structuring-element radius ``r``,
the fusion gate ``d_g = c_g·GSD``, the RDP tolerance ``ε = k·GSD``, …) are stored as *multiples
of the thermal GSD* (suffix ``_gsd``). One thermal pixel is one GSD, so these multiples are also
thermal-pixel lengths; the few physical quantities that must not scale with altitude (the smallest
fire worth reporting) are given in metres (suffix ``_m``/``_m2``) and converted with the frame's
``gsd_m`` by :meth:`PipelineConfig.resolve`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

__all__ = ["MODES", "ConfigError", "PipelineConfig", "ResolvedParams"]

#: Pipeline variants selectable by name (paper, "Ablations and Comparisons").
MODES: tuple[str, ...] = (
    "fusion",
    "thermal-only",
    "rgb-only",
    "fusion-no-rdp",
    "canny-contours",
    "otsu-fill",
    "snake",
    "grabcut",
)


class ConfigError(ValueError):
    """A pipeline parameter or mode name is invalid; the message names it."""


@dataclass(frozen=True)
class PipelineConfig:
    """Every tunable of the perception pipeline.

    Attributes are grouped by stage (paper, Method A–E). ``*_gsd`` values are multiples of the
    thermal ground sample distance; ``*_px`` values are thermal pixels; ``*_rgb_px`` RGB pixels.
    """

    # --- A. Sense -----------------------------------------------------------------------------
    #: Lower/upper percentile of thermal counts kept by the linear radiometric scaling; outside
    #: this range values are clipped (suppresses dead/hot pixels and sensor spikes).
    clip_low_pct: float = 0.5
    clip_high_pct: float = 99.95
    #: Pixel stride of the subsample used for the percentile histogram (speed; exact enough).
    sense_subsample: int = 4
    #: RGB → luminance before edge extraction (the paper's "optionally reduced to luminance").
    use_luminance: bool = True

    # --- B. Thermal mask ----------------------------------------------------------------------
    #: Proxy levels (of 256) trimmed from each end of the Otsu histogram ("cropped histogram"):
    #: the clipped tails pile up in the extreme bins and would pull the threshold.
    otsu_crop_bins: int = 1
    #: With calibration: seeds (surely fire) are never below min_seed_temp_k, and the mask
    #: never extends below min_fire_temp_k (warm ground and sunlit rocks are not fire).
    min_seed_temp_k: float = 400.0
    min_fire_temp_k: float = 325.0
    #: Levels holding at most this fraction of the unburned-ground peak form the gap between
    #: unburned ground and the cooling burned area (the weak threshold sits in its middle).
    gap_empty_frac: float = 0.02
    #: Without calibration, a hot class fewer than this many cool-class standard deviations
    #: above the cool mean is no separate mode: the frame holds no fire.
    min_separation: float = 6.0
    #: Structuring-element radius r of the open–close, in GSD multiples.
    morph_radius_gsd: float = 1.0
    #: Regions smaller than this ground area are dropped (a spot fire smaller than this is noise).
    min_region_m2: float = 4.0
    #: EMA weight of the *new* threshold / mask logits (paper: "EMA factors are kept small").
    threshold_ema: float = 0.5
    mask_ema: float = 0.6
    #: Width of the soft ramp mapping temperature proxy to mask logits, in proxy levels.
    logit_ramp_levels: float = 24.0

    # --- C. Edge extract ----------------------------------------------------------------------
    #: Spacing of boundary samples along the front, thermal pixels (the accuracy that matters is
    #: across the front, sampled at ``band_step_px``; along it the front is smooth at this scale).
    arc_step_px: float = 2.0
    #: Half-width of the band searched for RGB edges around the thermal boundary, GSD multiples.
    band_half_width_gsd: float = 3.0
    #: Sample spacing across the band, thermal pixels; 0 = one RGB pixel (the RGB's native
    #: resolution, from the homography's scale), clamped to [0.25, 1].
    band_step_px: float = 0.0
    #: Hysteresis thresholds on the Sobel magnitude of 8-bit luminance (low, high).
    canny_low: float = 20.0
    canny_high: float = 50.0
    #: Use the precomputed direction-quantization table in NMS (False: arctan2 per pixel).
    use_direction_table: bool = True

    # --- D. Fuse ------------------------------------------------------------------------------
    #: Gate d_g = c_g·GSD: RGB edges farther than this from the thermal boundary are ignored.
    gate_gsd: float = 2.0
    #: Minimum edge confidence C_e (0..1) for an edge pixel to support the boundary.
    tau_e: float = 0.35
    #: Magnitude at which edge confidence saturates to 1 (Sobel units).
    confidence_full_magnitude: float = 160.0
    #: Supported fragments shorter than this along the front are pruned (continuity), pixels.
    min_fragment_px: float = 10.0
    #: Largest jump of the edge offset between neighbouring samples within one fragment (px).
    max_offset_step_px: float = 1.0
    #: Minimum luminance step across an accepted edge (local contrast check), 8-bit levels.
    min_contrast_levels: float = 12.0
    #: Spatial gaps up to this long between supported fragments are interpolated, pixels.
    bridge_gap_px: float = 16.0
    #: Where an RGB edge supports the boundary, the fused sample lies this fraction of the way
    #: from the thermal boundary (shifted by the typical RGB–thermal offset) to the RGB edge.
    #: Chosen on the tuning seeds with the bias prior below (0.5, 0.75: mean IoU 0.99777,
    #: 0.99768 over randomised, saturation, registration and PSF views; thermal-only 0.99770).
    rgb_weight: float = 0.5
    #: An RGB edge of the band's minority polarity (ash brighter than the vegetation, among
    #: char darker than it) scores this fraction of an equal edge of the dominant polarity, and
    #: is believed only within half the gate.
    minority_polarity_weight: float = 0.6
    #: Temporal carry-over: an offset seen in the last frames bridges this many frames of gap.
    carry_frames: int = 3
    #: Typical position error of a boundary sample (thermal px), for the frame's confidence (an
    #: expected IoU): an RGB-supported sample's is the spread of the RGB edges about the
    #: registration model, never below the floor; a sample on the thermal boundary alone has
    #: the thermal one.
    sigma_rgb_floor_px: float = 0.15
    sigma_thermal_px: float = 0.6
    #: Grid cell of the carry-over memory, in thermal pixels.
    carry_cell_px: int = 4

    # --- D'. Registration (pipeline.register) -------------------------------------------------
    #: Estimate the residual thermal → RGB misregistration from the fire edge, per frame.
    estimate_registration: bool = True
    #: Search window beyond the gate for the first frames, thermal px (the largest
    #: misregistration found at once); it narrows to ``registration_min_search_px`` as the
    #: estimate settles, and widens again when the estimate misses.
    registration_search_px: float = 3.0
    registration_min_search_px: float = 0.5
    #: Bounds on the estimate: shift length (thermal px) and rotation (degrees).
    registration_max_px: float = 6.0
    registration_max_deg: float = 2.0
    #: Share of each frame's measured residual applied to the estimate (temporal smoothing).
    registration_gain: float = 0.5
    #: Ridge prior strength in samples, and the fewest supported samples a fit needs.
    registration_prior_samples: float = 5.0
    #: A common offset between the thermal and the RGB edge (a wide PSF moves the steepest
    #: fall outward all round) is fitted beside the shift, held towards zero by a prior this
    #: strong (in samples); on a partial arc a uniform offset otherwise reads as a shift.
    #: ``None`` leaves it out of the model. Chosen on the tuning seeds: 3 suits the PSF,
    #: registration and halo-width axes (boundary F1 0.996 against 0.994 for 10) but lets
    #: misregistration pass as an offset on randomised views (IoU 0.9972 against 0.9990 on
    #: seed 1); 10 has the best mean over both (see ``rgb_weight``), ``None`` the worst.
    registration_bias_prior_samples: float | None = 10.0
    registration_min_samples: int = 24
    #: A frame's fit counts only when the RGB edges of at least this share of the boundary
    #: samples agree with it this well (robust spread and median of what the rigid model
    #: leaves, thermal px).
    registration_min_coverage: float = 0.4
    registration_max_residual_px: float = 0.35
    #: ... and the common thermal–RGB offset it finds is no larger than this (thermal px): a
    #: wider one is an inner edge of the fire (char behind flames), not the perimeter. Chosen on
    #: the tuning seeds (0.35, 0.6, 1.0: boundary F1 0.990, 0.992, 0.992, bias prior 10).
    registration_max_bias_px: float = 1.0
    #: Extra looks at a frame whose fit still moves the estimate a good deal (start-up, or a
    #: knock on the rig): the band is sampled again through the corrected geometry.
    registration_rounds: int = 2
    #: Once settled (three fits, the search window within twice its narrowest), it is measured
    #: on every n-th frame only; the frames between use it as it stands.
    registration_every_frames: int = 4

    # --- E. Simplify --------------------------------------------------------------------------
    #: RDP tolerance ε = k·GSD.
    rdp_eps_gsd: float = 0.5
    #: Minimum segment length L_min, GSD multiples (shorter segments are merged).
    min_segment_gsd: float = 2.0
    #: Vertices turning less than this are dropped (θ_min, near-collinear).
    min_turn_deg: float = 4.0
    #: Spikes sharper than this interior angle are removed (noise needles).
    min_interior_deg: float = 20.0
    #: Corner veto: a raw vertex whose turning over ±corner_window_px exceeds this is kept.
    corner_turn_deg: float = 50.0
    corner_window_px: float = 4.0
    #: EMA weight of the new vertex position (0 disables), and the match gate in GSD multiples.
    vertex_ema: float = 0.7
    vertex_gate_gsd: float = 1.5
    #: Cap K on vertices per polyline.
    max_vertices: int = 256

    # --- Baselines ----------------------------------------------------------------------------
    snake_iterations: int = 60
    grabcut_iterations: int = 2

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or value is None:
                continue
            if not math.isfinite(value):
                raise ConfigError(f"PipelineConfig.{f.name} must be finite, got {value!r}")
        positive = (
            "sense_subsample",
            "morph_radius_gsd",
            "band_half_width_gsd",
            "arc_step_px",
            "gate_gsd",
            "rdp_eps_gsd",
            "confidence_full_magnitude",
            "logit_ramp_levels",
            "carry_cell_px",
            "max_vertices",
            "registration_every_frames",
        )
        for name in positive:
            if getattr(self, name) <= 0:
                raise ConfigError(f"PipelineConfig.{name} must be > 0, got {getattr(self, name)}")
        for name in (
            "threshold_ema",
            "mask_ema",
            "vertex_ema",
            "tau_e",
            "minority_polarity_weight",
            "rgb_weight",
            "registration_gain",
            "registration_min_coverage",
        ):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ConfigError(f"PipelineConfig.{name} must be in [0, 1]")
        if not 0.0 <= self.clip_low_pct < self.clip_high_pct <= 100.0:
            raise ConfigError(
                "PipelineConfig.clip_low_pct/clip_high_pct must satisfy 0<=lo<hi<=100"
            )
        if self.canny_low > self.canny_high:
            raise ConfigError("PipelineConfig.canny_low must not exceed canny_high")
        if not 0.0 <= self.registration_min_search_px <= self.registration_search_px:
            raise ConfigError(
                "PipelineConfig.registration_min_search_px must be in [0, registration_search_px]"
            )
        if self.band_step_px < 0:
            raise ConfigError("PipelineConfig.band_step_px must be >= 0 (0 = RGB native)")
        if self.max_vertices < 3:
            raise ConfigError("PipelineConfig.max_vertices must be >= 3")

    def resolve(self, gsd_m: float) -> ResolvedParams:
        """Turn the GSD multiples into thermal-pixel figures for a frame of GSD ``gsd_m`` (m/px)."""
        if not (math.isfinite(gsd_m) and gsd_m > 0):
            raise ConfigError(f"gsd_m must be a positive finite number, got {gsd_m!r}")
        return ResolvedParams(
            morph_radius_px=max(1, round(self.morph_radius_gsd)),
            min_region_px=max(1.0, self.min_region_m2 / (gsd_m * gsd_m)),
            band_half_width_px=self.band_half_width_gsd,
            gate_px=self.gate_gsd,
            rdp_eps_px=self.rdp_eps_gsd,
            min_segment_px=self.min_segment_gsd,
            vertex_gate_px=self.vertex_gate_gsd,
        )


@dataclass(frozen=True)
class ResolvedParams:
    """GSD-tied parameters in thermal pixels for one frame (see :meth:`PipelineConfig.resolve`)."""

    morph_radius_px: int
    min_region_px: float
    band_half_width_px: float
    gate_px: float
    rdp_eps_px: float
    min_segment_px: float
    vertex_gate_px: float
