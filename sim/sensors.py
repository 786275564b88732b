"""The camera rig: a radiometric thermal camera and an RGB camera looking at the world.

Each sensor's real strengths and weaknesses are modelled, because fusion only matters if they
are present:

- Thermal (FLIR Boson 640 by default): 16-bit counts linear in scene temperature
  (``K = gain * counts + offset``); ambient ground 285-320 K with terrain/sun variation, warm
  rocks and asphalt as hot-but-not-fire distractors, flames 700-1100 K, burned ground cooling
  exponentially to a warm residual; a hot-gas halo beyond the front; Gaussian optics PSF;
  NETD temporal noise and fixed-pattern noise; saturation at the radiometric range limit;
  flat-field-correction (FFC) freezes during which the frame repeats.
- RGB: sharp char/vegetation edges but texture edges everywhere (fields, crop rows, tree rows,
  rocks, road), smoke plumes advected downwind that lower contrast, sun glare, sensor noise.

Scenario knobs vary the look the way real sensors and fires do (``sim.appearance``): the halo's
lean and direction, heated ground beyond the front, radiometric gain/offset or uncalibrated
counts, char and ash levels (ash is brighter than vegetation), exposure and gamma, the RGB
resolution, and a misaligned RGB boresight: the RGB image is rendered through the actual
(perturbed) geometry while ``FramePair.thermal_to_rgb`` stays the calibrated, nominal one.

Rendering warps precomputed world rasters into each camera (``sim.warp``: an affine warp for a
nadir camera; the arrival time, and the colour and ambient code where the camera magnifies
them enough, warped at a fraction of the resolution and enlarged) and composes them with
whole-image OpenCV operations; no per-pixel Python.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from pipeline.camera import (
    BOSON_640,
    RGB_1280,
    CameraIntrinsics,
    CameraPose,
    footprint_m,
    gsd_m,
    homography_world_to_pixel,
    intrinsic_matrix,
)

from .appearance import (
    ASH_CELL_M,
    ash_cover_tile,
    blend_towards_grey,
    boresight_error_homography,
    ground_heat_counts,
    lean_direction_px,
    periodic_tile_view,
    scaled_intrinsics,
    tone_lut,
)
from .fire import NEVER_S
from .landscape import AMBIENT_CODE_K, AMBIENT_CODE_ZERO
from .scenarios import CHAR_LEVEL_NOMINAL, Scenario
from .smoke import composite_smoke, turbulence_tile
from .warp import coarse_warp, enlarge, min_magnification, warp_enlarged, warp_to_camera
from .world import World

__all__ = [
    "AMBIENT_COARSE_MAGNIFICATION",
    "COLOUR_COARSE_MAGNIFICATION",
    "COUNTS_GAIN_K",
    "COUNTS_OFFSET_K",
    "RGB_ARRIVAL_REDUCTION",
    "THERMAL_ARRIVAL_REDUCTION",
    "FramePair",
    "SensorRig",
    "warp_to_camera",
]

#: Default radiometric scaling of the simulated thermal counts, ``K = GAIN * counts + OFFSET``
#: (the defaults of the scenario knobs ``counts_gain_K`` and ``counts_offset_K``).
COUNTS_GAIN_K: float = Scenario.counts_gain_K
COUNTS_OFFSET_K: float = Scenario.counts_offset_K

_LUT_DT_S = 0.05
#: Burned ground first cools fast (flames out, embers) then slowly (``cool_tau_s``).
_FAST_COOL_TAU_S = 8.0
_FAST_COOL_FRAC = 0.65
_NOISE_PAD = 48
_NOISE_BANK = 4
#: Each camera's arrival time (its truth mask; the thermal counts; the RGB char and flames) is
#: warped at a fraction of its resolution and enlarged bilinearly (``sim.warp.warp_enlarged``):
#: the fire's 1 m cells span 3-9 thermal and 4-11 RGB pixels at 80-220 m. Against a full warp
#: the truth masks differ in a few edge pixels a frame and the thermal counts by about a tenth
#: of the NETD (mean), for about half (thermal) and a fifth (RGB) of the cost.
THERMAL_ARRIVAL_REDUCTION = 2
RGB_ARRIVAL_REDUCTION = 4
#: The RGB ground colour is warped at half resolution and enlarged bilinearly where the camera
#: spreads each 0.5 m colour cell over at least this many pixels everywhere in the image (nadir
#: below about 150 m): a bilinear image of a bilinear image, within a grey level or two of the
#: full warp (mean 0.3), for about 0.7 ms less a frame.
COLOUR_COARSE_MAGNIFICATION = 3.0
#: The thermal camera's ambient (ground temperature) code likewise, from this magnification
#: (nadir below about 135 m): the counts move by about a tenth of the NETD (mean), a few
#: counts at sharp warm features (a road edge), after the PSF blur.
AMBIENT_COARSE_MAGNIFICATION = 2.5
#: The hot-gas halo is blurred at an eighth of the thermal resolution (else a quarter) when its
#: Gaussian is still this many pixels wide there (the default 4 m halo below about 170 m).
_HALO_MIN_SIGMA_PX = 2.0


@dataclass(frozen=True, eq=False)
class FramePair:
    """One synchronized thermal + RGB frame and its ground truth.

    Attributes
    ----------
    thermal_counts : ndarray (512, 640) uint16
        Radiometric counts; ``K = counts_to_kelvin[0] * counts + counts_to_kelvin[1]``.
    rgb : ndarray (H, W, 3) uint8
        OpenCV BGR order; ``rgb_intrinsics`` gives the size (720 x 1280 at ``rgb_scale`` 1).
    truth_thermal, truth_rgb : ndarray bool
        Burning-or-burned ground in thermal / RGB pixels at ``t_s``; ``truth_rgb`` describes
        the actual RGB image (through ``thermal_to_rgb_true``). From the arrival time the
        image is drawn with (:data:`THERMAL_ARRIVAL_REDUCTION`, :data:`RGB_ARRIVAL_REDUCTION`):
        ``World.truth_mask(camera, pose, t_s, reduction=...)`` of an aligned rig, and the
        full-resolution mask but for a few pixels on the edge.
    gsd_m : float
        Thermal ground sample distance at the pose's altitude (nadir formula).
    thermal_to_rgb : ndarray (3, 3) float64
        Homography, thermal pixels -> RGB pixels, of the calibrated (nominally boresighted)
        rig: what a real rig's calibration file says.
    counts_to_kelvin : (gain, offset) or None
        None for an uncalibrated camera (scenario ``radiometric=False``): counts only.
    thermal_frozen : bool
        True while a flat-field correction freezes the thermal image (it repeats the first
        frame rendered in that correction); the truth masks still describe ``pose`` and ``t_s``.
    rgb_gsd_m : float
        RGB ground sample distance at the pose's altitude.
    thermal_to_rgb_true : ndarray (3, 3) float64 or None
        The homography actually in effect (with the scenario's boresight error), for
        evaluation only; equal to ``thermal_to_rgb`` for an aligned rig.
    """

    thermal_counts: np.ndarray
    rgb: np.ndarray
    truth_thermal: np.ndarray
    truth_rgb: np.ndarray
    gsd_m: float
    thermal_to_rgb: np.ndarray
    counts_to_kelvin: tuple[float, float] | None
    pose: CameraPose
    t_s: float
    thermal_intrinsics: CameraIntrinsics
    rgb_intrinsics: CameraIntrinsics
    thermal_frozen: bool = False
    rgb_gsd_m: float = 0.0
    thermal_to_rgb_true: np.ndarray | None = None


def _mix(*values: int) -> int:
    """Stable 64-bit hash of integers (splitmix64 rounds), for per-frame noise choices."""
    h = 0x9E3779B97F4A7C15
    for v in values:
        h = (h ^ (v & 0xFFFFFFFFFFFFFFFF)) * 0xBF58476D1CE4E5B9 & 0xFFFFFFFFFFFFFFFF
        h ^= h >> 31
    return h


class SensorRig:
    """A boresighted thermal + RGB pair.

    Parameters
    ----------
    world : World
    seed : int
        Seeds the sensor noise (independent of the world's seed).
    thermal, rgb : CameraIntrinsics
        Camera models; defaults are the Boson 640 and the 1280x720 RGB camera. The scenario's
        ``rgb_scale`` scales the RGB resolution (same field of view): see :attr:`rgb`.
    """

    def __init__(
        self,
        world: World,
        seed: int = 0,
        thermal: CameraIntrinsics = BOSON_640,
        rgb: CameraIntrinsics = RGB_1280,
    ) -> None:
        self.world = world
        self.seed = int(seed)
        scn = world.scenario
        self.thermal = thermal
        #: The RGB camera actually flown: ``rgb`` at the scenario's ``rgb_scale``.
        self.rgb = rgb = scaled_intrinsics(rgb, scn.rgb_scale)
        rng = np.random.default_rng([self.seed & 0xFFFFFFFF, 0x7E41])
        #: Calibrated (nominal) thermal -> RGB homography, and the one actually in effect.
        self.thermal_to_rgb = intrinsic_matrix(rgb) @ np.linalg.inv(intrinsic_matrix(thermal))
        self._rgb_error = boresight_error_homography(rgb, scn.reg_shift_rgb_px, scn.reg_rot_deg)
        self.thermal_to_rgb_true = (
            self.thermal_to_rgb
            if self._rgb_error is None
            else self._rgb_error @ self.thermal_to_rgb
        )
        gain, offset = scn.counts_gain_K, scn.counts_offset_K
        self._gain_K = gain
        self.counts_to_kelvin = (gain, offset) if scn.radiometric else None
        self._sat_counts = float(min(65535, math.floor((scn.thermal_max_K - offset) / gain)))
        # The thermal chain works in (float) counts: K / gain, offsets folded into constants.
        self._lut_t0_s = -max(1.0, 8.0 * scn.preheat_tau_s)
        self._excess_lut = self._build_excess_lut() * np.float32(1.0 / gain)
        th_h, th_w = thermal.shape
        self._netd_bank = [
            rng.standard_normal((th_h + _NOISE_PAD, th_w + _NOISE_PAD)).astype(np.float32)
            * np.float32(scn.netd_K / gain)
            for _ in range(_NOISE_BANK)
        ]
        # Fixed pattern: column and row offsets plus per-pixel offsets (uncorrected NUC residue).
        fpn = (
            0.6 * rng.standard_normal((1, th_w))
            + 0.3 * rng.standard_normal((th_h, 1))
            + 0.5 * rng.standard_normal((th_h, th_w))
        )
        base_counts = (scn.ambient_K - AMBIENT_CODE_ZERO * AMBIENT_CODE_K - offset) / gain
        self._fpn_plus_base = (fpn * (scn.fpn_K / gain) + base_counts).astype(np.float32)
        rgb_h, rgb_w = rgb.shape
        # Non-negative (mean 3 DN) so that one saturating add applies it.
        self._rgb_noise_bank = [
            np.clip(rng.normal(3.0, 1.8, (rgb_h + _NOISE_PAD, rgb_w + _NOISE_PAD, 3)), 0, 8).astype(
                np.uint8
            )
            for _ in range(2)
        ]
        self._turb = np.tile(turbulence_tile(rng), (2, 2))  # see periodic_tile_view
        self._glare = self._build_glare() if scn.glare > 0 else None
        self._ffc_starts = self._build_ffc_schedule(rng)
        self._frozen: tuple[int, np.ndarray] | None = None
        land = world.landscape
        self._app_to_world = land.appearance_grid.pixel_to_world_affine()
        self._fire_to_world = world.grid.pixel_to_world_affine()
        # Char: today's 0.16 * vegetation + 18 scaled to the scenario's mean char grey.
        char = scn.char_level / CHAR_LEVEL_NOMINAL
        self._char_alpha, self._char_beta = 0.16 * char, 18.0 * char
        # Ash lies on the ground: its pattern follows the world's seed, not the camera's.
        ash = ash_cover_tile(np.random.default_rng([world.seed & 0xFFFFFFFF, 0xA54]), scn.ash_frac)
        self._ash = None if ash is None else np.tile(ash, (2, 2))  # see periodic_tile_view
        c = ASH_CELL_M
        self._ash_to_world = np.array([[c, 0.0, 0.0], [0.0, -c, 0.0], [0.0, 0.0, 1.0]])
        self._tone_lut = tone_lut(scn.rgb_exposure, scn.rgb_gamma)

    # --- precomputation ------------------------------------------------------------------
    def _build_excess_lut(self) -> np.ndarray:
        """Temperature above ambient versus time since the front arrived, 1 x N float32."""
        s = self.world.scenario
        t0 = self._lut_t0_s
        age = t0 + _LUT_DT_S * np.arange(
            int((20 * s.cool_tau_s + s.residence_s - t0) / _LUT_DT_S) + 2
        )
        excess = np.zeros_like(age)
        # Radiant preheating: fuel about to ignite is already hot, so the thermal edge runs
        # ahead of the true (flaming) edge by about ROS * preheat_tau_s.
        ahead = age < 0
        if s.preheat_tau_s > 0:
            excess[ahead] = s.preheat_K * np.exp(age[ahead] / s.preheat_tau_s)
        flaming = (age >= 0) & (age < s.residence_s)
        frac = age[flaming] / s.residence_s
        excess[flaming] = s.flame_hot_K + (s.flame_cool_K - s.flame_hot_K) * frac - s.ambient_K
        cool = age >= s.residence_s
        start = s.flame_cool_K - s.ambient_K - s.char_residual_K
        a = age[cool] - s.residence_s
        decay = _FAST_COOL_FRAC * np.exp(-a / _FAST_COOL_TAU_S) + (1 - _FAST_COOL_FRAC) * np.exp(
            -a / s.cool_tau_s
        )
        excess[cool] = s.char_residual_K + start * decay
        return excess.astype(np.float32)

    def _build_glare(self) -> np.ndarray:
        h, w = self.rgb.shape
        yy, xx = np.mgrid[-h:h, -w:w].astype(np.float32)
        r2 = (xx * xx + yy * yy) / (0.22 * w) ** 2
        blob = 255.0 * self.world.scenario.glare * (0.85 * np.exp(-r2) + 0.15 * np.exp(-r2 / 6.0))
        g = np.clip(blob, 0, 255).astype(np.uint8)
        return np.ascontiguousarray(np.dstack([g, g, (g * 0.92).astype(np.uint8)]))

    def _build_ffc_schedule(self, rng: np.random.Generator) -> np.ndarray:
        s = self.world.scenario
        if s.ffc_interval_s <= 0:
            return np.zeros(0)
        t = -s.preburn_s + rng.uniform(0.2, 1.0) * s.ffc_interval_s
        starts = []
        while t < s.horizon_s:
            starts.append(t)
            t += s.ffc_interval_s * rng.uniform(0.6, 1.4)
        return np.array(starts)

    def ffc_index(self, t_s: float) -> int | None:
        """Index of the flat-field correction freezing the thermal frame at ``t_s``, if any: one
        of the camera's own (every ~``ffc_interval_s``) or of the scenario's ``ffc_schedule``."""
        starts = self._ffc_starts
        for i, (start_s, end_s) in enumerate(self.world.scenario.ffc_schedule):
            if float(start_s) <= t_s < float(end_s):
                return len(starts) + i
        k = int(np.searchsorted(starts, t_s, side="right")) - 1
        if k >= 0 and t_s < starts[k] + self.world.scenario.ffc_duration_s:
            return k
        return None

    # --- rendering -----------------------------------------------------------------------
    def render(self, pose: CameraPose, t_s: float) -> FramePair:
        """Render the thermal + RGB pair seen from ``pose`` at mission time ``t_s``.

        Raises
        ------
        pipeline.camera.CameraError
            For a pose below the ground or pitched so that the image reaches the horizon.
        """
        t_s = float(t_s)
        footprint_m(self.rgb, pose)  # validates the pose; the RGB field is the larger one
        h_th = homography_world_to_pixel(self.thermal, pose)
        h_rgb = homography_world_to_pixel(self.rgb, pose)
        if self._rgb_error is not None:  # the RGB camera actually looks slightly elsewhere
            h_rgb = self._rgb_error @ h_rgb
        frame_no = round(t_s * 1000.0)
        arr_th = self._warp_arrival(h_th, self.thermal, THERMAL_ARRIVAL_REDUCTION)
        truth_th = arr_th <= np.float32(t_s)
        k = self.ffc_index(t_s)
        frozen = False
        if k is not None and self._frozen is not None and self._frozen[0] == k:
            counts = self._frozen[1]
            frozen = True
        else:
            counts = self._render_thermal(h_th, arr_th, pose, t_s, frame_no)
            if k is not None:
                self._frozen = (k, counts)
                frozen = True
        rgb, truth_rgb = self._render_rgb(h_rgb, pose, t_s, frame_no)
        return FramePair(
            thermal_counts=counts,
            rgb=rgb,
            truth_thermal=truth_th,
            truth_rgb=truth_rgb,
            gsd_m=gsd_m(self.thermal, pose.alt_m),
            thermal_to_rgb=self.thermal_to_rgb.copy(),
            counts_to_kelvin=self.counts_to_kelvin,
            pose=pose,
            t_s=t_s,
            thermal_intrinsics=self.thermal,
            rgb_intrinsics=self.rgb,
            thermal_frozen=frozen,
            rgb_gsd_m=gsd_m(self.rgb, pose.alt_m),
            thermal_to_rgb_true=self.thermal_to_rgb_true.copy(),
        )

    def _warp_arrival(
        self, h_cam: np.ndarray, intr: CameraIntrinsics, reduction: int
    ) -> np.ndarray:
        m = h_cam @ self._fire_to_world
        return warp_enlarged(
            self.world.arrival_s,
            m,
            (intr.width_px, intr.height_px),
            reduction,
            border_value=NEVER_S,
        )

    def _render_thermal(
        self, h_th: np.ndarray, arr: np.ndarray, pose: CameraPose, t_s: float, frame_no: int
    ) -> np.ndarray:
        s = self.world.scenario
        w, h = self.thermal.width_px, self.thermal.height_px
        # The ground's temperature code: at half resolution and enlarged where the camera
        # magnifies the 0.5 m raster enough (the optics' blur below smooths what that changes).
        amb, m_amb = self.world.landscape.ambient_code, h_th @ self._app_to_world
        if min_magnification(m_amb, (w, h)) >= AMBIENT_COARSE_MAGNIFICATION:
            code = enlarge(
                coarse_warp(amb, m_amb, (w, h), 2, border_value=AMBIENT_CODE_ZERO), (w, h), 2
            )
        else:
            code = warp_to_camera(amb, m_amb, (w, h), border_value=AMBIENT_CODE_ZERO)
        # Excess temperature (in counts) from the age of the burn, by a 1-D table lookup. Ground
        # the front is still far from (arrival >= t - t0: index <= 0) takes the first entry, so
        # only the bounding box of the rest is looked up (about half of a frame on the edge).
        age0 = np.float32(t_s - self._lut_t0_s)
        x, y, bw, bh = cv2.boundingRect(cv2.compare(arr, float(age0), cv2.CMP_LT))
        excess = np.full((h, w), self._excess_lut[0], np.float32)
        if bw and bh:
            lut_i = (age0 - arr[y : y + bh, x : x + bw]) * np.float32(1.0 / _LUT_DT_S)
            excess[y : y + bh, x : x + bw] = self._excess_lut.take(
                lut_i.astype(np.int32), mode="clip"
            )
        # Hot-gas halo: a broad glow around the flames, leaning downwind (halo_dir_deg).
        lean_rad = s.wind_dir_rad if s.halo_dir_deg is None else math.radians(s.halo_dir_deg)
        if s.halo_frac > 0:
            g = gsd_m(self.thermal, pose.alt_m)
            # At an eighth of the resolution when the glow is wide enough (a blur 4x cheaper).
            f = 8 if s.halo_sigma_m / (8 * g) >= _HALO_MIN_SIGMA_PX else 4
            small = cv2.resize(excess, (w // f, h // f), interpolation=cv2.INTER_AREA)
            sig = max(0.5, s.halo_sigma_m / (f * g))
            small = cv2.GaussianBlur(small, (0, 0), sig)
            rel = lean_rad - pose.yaw_rad
            shift = s.halo_lean * sig
            m = np.float32([[1, 0, -shift * math.sin(rel)], [0, 1, -shift * math.cos(rel)]])
            small = cv2.warpAffine(small, m, (w // f, h // f), borderMode=cv2.BORDER_REPLICATE)
            excess = cv2.scaleAdd(
                cv2.resize(small, (w, h), interpolation=cv2.INTER_LINEAR), s.halo_frac, excess
            )
        if s.ground_heat_K > 0:
            heat = ground_heat_counts(
                cv2.compare(arr, t_s, cv2.CMP_LE),
                gsd_m(self.thermal, pose.alt_m),
                s.ground_heat_K / self._gain_K,
                s.ground_heat_m,
                s.halo_lean,
                lean_direction_px(lean_rad, pose.yaw_rad),
            )
            if heat is not None:
                excess = cv2.add(excess, heat)
        counts = cv2.scaleAdd(code.astype(np.float32), AMBIENT_CODE_K / self._gain_K, excess)
        if s.psf_sigma_px > 0:
            counts = cv2.GaussianBlur(counts, (0, 0), s.psf_sigma_px)
        hsh = _mix(self.seed, frame_no)
        bank = self._netd_bank[hsh % _NOISE_BANK]
        oy, ox = (hsh >> 8) % _NOISE_PAD, (hsh >> 16) % _NOISE_PAD
        cv2.add(counts, bank[oy : oy + h, ox : ox + w], dst=counts)
        cv2.add(counts, self._fpn_plus_base, dst=counts)
        # Saturation at the radiometric range limit.
        np.clip(counts, 0.0, self._sat_counts, out=counts)
        return counts.astype(np.uint16)

    def _render_rgb(
        self, h_rgb: np.ndarray, pose: CameraPose, t_s: float, frame_no: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """The RGB image and its truth mask (bool, burning or burned ground at ``t_s``)."""
        s = self.world.scenario
        w, h = self.rgb.width_px, self.rgb.height_px
        # The ground colour: one four-channel warp (colour and ambient code) is faster than a
        # three-channel one; at half resolution and enlarged where the 0.5 m raster is
        # magnified enough (see COLOUR_COARSE_MAGNIFICATION).
        bgra, m_colour = self.world.landscape.bgra, h_rgb @ self._app_to_world
        if min_magnification(m_colour, (w, h)) >= COLOUR_COARSE_MAGNIFICATION:
            bgra = enlarge(coarse_warp(bgra, m_colour, (w, h), 2, replicate=True), (w, h), 2)
        else:
            bgra = warp_to_camera(bgra, m_colour, (w, h), replicate=True)
        img = cv2.cvtColor(bgra, cv2.COLOR_BGRA2BGR)
        arr = self._warp_arrival(h_rgb, self.rgb, RGB_ARRIVAL_REDUCTION)
        truth = arr <= np.float32(t_s)
        burned = truth.view(np.uint8)  # 1 on burning or burned ground: a mask for OpenCV
        x, y, bw, bh = cv2.boundingRect(burned)
        if bw and bh:  # work only inside the burned part of the image
            roi = img[y : y + bh, x : x + bw]
            b_roi = burned[y : y + bh, x : x + bw]
            # Char keeps a faint trace of the field pattern it burned.
            char = cv2.convertScaleAbs(roi, alpha=self._char_alpha, beta=self._char_beta)
            cv2.copyTo(char, b_roi, roi)
            young = cv2.compare(arr[y : y + bh, x : x + bw], t_s - s.residence_s, cv2.CMP_GT)
            if self._ash is not None:
                out = cv2.bitwise_not(young, mask=b_roi)  # 255 on burned-out ground
                self._add_ash(roi, out, h_rgb, (x, y))
            flames = cv2.bitwise_and(b_roi, young)
            fx, fy, fw, fh = cv2.boundingRect(flames)
            if fw and fh:
                # Flames seen from above through their own smoke: dull orange, darker than
                # vegetation, brighter than char, so the RGB edge sits on the leading edge.
                f_roi = roi[fy : fy + fh, fx : fx + fw]
                cv2.add(f_roi, (10, 45, 140, 0), dst=f_roi, mask=flames[fy : fy + fh, fx : fx + fw])
        if s.smoke_density > 0:
            depth, depth_to_world = self.world.smoke_field(t_s)
            composite_smoke(img, h_rgb, depth, depth_to_world, self._turb, s, t_s)
        if self._glare is not None:
            self._add_glare(img, pose)
        hsh = _mix(self.seed, frame_no, 0x5AB)
        noise = self._rgb_noise_bank[hsh % 2]
        oy, ox = (hsh >> 8) % _NOISE_PAD, (hsh >> 16) % _NOISE_PAD
        cv2.add(img, noise[oy : oy + h, ox : ox + w], dst=img)
        if self._tone_lut is not None:
            cv2.LUT(img, self._tone_lut, dst=img)
        return img, truth

    def _add_ash(
        self, roi: np.ndarray, out_mask: np.ndarray, h_rgb: np.ndarray, xy0: tuple[int, int]
    ) -> None:
        """Blend light ash (the ground-anchored cover tile) over burned-out ground in ``roi``.

        ``out_mask`` (255 on burned-out ground) is ``roi``'s size; ``xy0`` is ``roi``'s image
        origin.
        """
        x, y, cw, ch = cv2.boundingRect(out_mask)
        if cw == 0 or ch == 0:
            return
        shift = np.array([[1.0, 0.0, -xy0[0] - x], [0.0, 1.0, -xy0[1] - y], [0.0, 0.0, 1.0]])
        src, m, wrap = periodic_tile_view(self._ash, shift @ h_rgb @ self._ash_to_world, (cw, ch))
        cover = warp_to_camera(src, m, (cw, ch), wrap=wrap)
        a8 = cv2.bitwise_and(cover, out_mask[y : y + ch, x : x + cw])
        blend_towards_grey(roi[y : y + ch, x : x + cw], a8, self.world.scenario.ash_level)

    def _add_glare(self, img: np.ndarray, pose: CameraPose) -> None:
        assert self._glare is not None
        h, w = self.rgb.shape
        rel = math.radians(self.world.scenario.sun_az_deg) - pose.yaw_rad
        r0 = 0.32 * math.hypot(w, h)
        gx = int(np.clip(w / 2 - r0 * math.sin(rel), 0, w))
        gy = int(np.clip(h / 2 - r0 * math.cos(rel), 0, h))
        # The glare image is centred at (h, w): slice so its centre lands on (gy, gx).
        y0, x0 = h - gy, w - gx
        cv2.add(img, self._glare[y0 : y0 + h, x0 : x0 + w], dst=img)
