"""The look knobs vary the rendering the way real sensors and fires do (and default to nominal)."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

import sim
from pipeline.camera import BOSON_640, RGB_1280, CameraPose, gsd_m, pixel_to_world
from sim.appearance import blend_towards_grey, boresight_error_homography, tone_lut
from sim.sensors import RGB_ARRIVAL_REDUCTION


def _rig(**knobs):
    """A rig over the calm world (seed 0; look knobs share one cached world) without smoke."""
    world = sim.World(sim.scenario("calm", smoke_density=0.0, **knobs), seed=0)
    return sim.SensorRig(world, seed=0)


@pytest.fixture(scope="module")
def nominal():
    return _rig()


def _edge_pose(scn):
    x, y = scn.team_start_xy_m
    return CameraPose(x, y, scn.leader_alt_m, yaw_rad=scn.wind_dir_rad)


def _whole_fire_pose(scn):
    """High above the t=0 fire, so that its head and its back are both in view."""
    cx, cy = scn.ellipse_m(scn.preburn_s)[:2]
    return CameraPose(cx, cy, 300.0, yaw_rad=scn.wind_dir_rad)


def _shift_errors(a, b, max_dx=5, max_dy=5):
    """Mean absolute difference of ``b[y, x]`` and ``a[y-dy, x-dx]`` for each integer shift."""
    a = a.astype(np.float32)
    b = b.astype(np.float32)
    h, w = a.shape[:2]
    mx, my = max_dx, max_dy
    core = b[my : h - my, mx : w - mx]

    def err(dx, dy):
        return float(np.mean(np.abs(core - a[my - dy : h - my - dy, mx - dx : w - mx - dx])))

    return {(dx, dy): err(dx, dy) for dx in range(-mx, mx + 1) for dy in range(-my, my + 1)}


def _best_shift_px(a, b, max_dx=5, max_dy=5):
    """Integer ``(dx, dy)`` that best maps image ``a`` onto ``b`` (``b[y, x] ~ a[y-dy, x-dx]``)."""
    errors = _shift_errors(a, b, max_dx, max_dy)
    return min(errors, key=errors.get)


def _mask_shift_is(a, b, shift, tol_px):
    """Mask ``b`` is mask ``a`` moved by ``shift``, up to ``tol_px`` pixels against the best
    integer shift (a tie: a mask drawn at another resolution sits between two shifts)."""
    errors = _shift_errors(a, b)
    return (errors[shift] - min(errors.values())) * b.size <= tol_px


def _outward_cos(truth, direction_px):
    """Distance (px) outside ``truth`` and cos(outward direction, ``direction_px``) per pixel."""
    d = cv2.distanceTransform((~truth).astype(np.uint8), cv2.DIST_L2, 5)
    gy, gx = np.gradient(cv2.GaussianBlur(d, (0, 0), 2.0))
    cos = (gx * direction_px[0] + gy * direction_px[1]) / np.maximum(np.hypot(gx, gy), 1e-6)
    return d, cos


def test_default_knobs_keep_the_nominal_geometry_and_radiometry(nominal):
    fp = nominal.render(_edge_pose(nominal.world.scenario), 1.0)
    assert fp.counts_to_kelvin == (sim.COUNTS_GAIN_K, sim.COUNTS_OFFSET_K) == (0.02, 200.0)
    assert np.array_equal(fp.thermal_to_rgb_true, fp.thermal_to_rgb)
    assert fp.rgb_intrinsics is RGB_1280 and fp.rgb.shape == (720, 1280, 3)


# --- registration and resolution ---------------------------------------------------------------


def test_a_registration_shift_moves_the_rgb_image_and_its_truth_not_the_calibration(nominal):
    pose = _edge_pose(nominal.world.scenario)
    a = nominal.render(pose, 2.0)
    b = _rig(reg_shift_rgb_px=(3, 0)).render(pose, 2.0)
    # The calibration file says the same; the camera really looks 3 px elsewhere.
    assert np.array_equal(b.thermal_to_rgb, a.thermal_to_rgb)
    shift = np.array([[1.0, 0.0, 3.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(b.thermal_to_rgb_true, shift @ a.thermal_to_rgb, atol=1e-9)
    # The nominal homography's prediction of the char edge: the thermal truth in RGB pixels.
    thermal_truth = a.truth_thermal.astype(np.uint8) * 255
    predicted = cv2.warpPerspective(thermal_truth, a.thermal_to_rgb, (1280, 720)) > 127
    sl = np.s_[100:620, 250:1030]  # inside the thermal footprint
    lum_a = cv2.cvtColor(a.rgb, cv2.COLOR_BGR2GRAY)[sl]
    lum_b = cv2.cvtColor(b.rgb, cv2.COLOR_BGR2GRAY)[sl]
    # The aligned rig: the prediction is the RGB truth; both describe its image. (The thermal
    # truth has half the RGB resolution: its edge can sit half a pixel off, a tie of shifts.)
    assert _mask_shift_is(predicted[sl], a.truth_rgb[sl], (0, 0), tol_px=8)
    # The misaligned rig: its image (char edge, fields and all) and its truth lie 3 px right
    # of the prediction.
    assert _mask_shift_is(predicted[sl], b.truth_rgb[sl], (3, 0), tol_px=8)
    assert _best_shift_px(lum_a, lum_b) == (3, 0)
    burned_px = np.count_nonzero(b.truth_rgb[sl], axis=1) - np.count_nonzero(predicted[sl], axis=1)
    assert np.median(burned_px) == pytest.approx(-3.0, abs=0.5)  # the burned side is the right
    # truth_rgb describes the actual image: its burned pixels are dark char there.
    assert np.median(lum_b[b.truth_rgb[sl]]) < 0.5 * np.median(lum_b[~b.truth_rgb[sl]])


def test_boresight_rotation_turns_about_the_rgb_image_centre():
    m = boresight_error_homography(RGB_1280, (0.0, 0.0), 1.0)
    c = np.array([RGB_1280.cx_px, RGB_1280.cy_px, 1.0])
    np.testing.assert_allclose(m @ c, c)
    # Counter-clockwise as displayed: a point right of the centre moves up.
    right = m @ np.array([c[0] + 600.0, c[1], 1.0])
    assert right[1] == pytest.approx(c[1] - 600.0 * math.sin(math.radians(1.0)))
    assert boresight_error_homography(RGB_1280, (0.0, 0.0), 0.0) is None


def test_rgb_scale_half_gives_640x360_and_a_consistent_nominal_homography():
    rig = _rig(rgb_scale=0.5)
    pose = CameraPose(10.0, 20.0, 130.0, yaw_rad=0.4, pitch_rad=-1.3)
    fp = rig.render(pose, 0.0)
    assert fp.rgb.shape == (360, 640, 3) and fp.truth_rgb.shape == (360, 640)
    assert (fp.rgb_intrinsics.width_px, fp.rgb_intrinsics.height_px) == (640, 360)
    assert fp.rgb_intrinsics.hfov_rad == RGB_1280.hfov_rad
    assert fp.rgb_gsd_m == pytest.approx(2.0 * gsd_m(RGB_1280, pose.alt_m))
    uv_th = np.array([[0.0, 0.0], [639.0, 511.0], [320.0, 100.0]])
    hom = np.column_stack([uv_th, np.ones(3)]) @ fp.thermal_to_rgb.T
    np.testing.assert_allclose(
        pixel_to_world(fp.rgb_intrinsics, pose, hom[:, :2] / hom[:, 2:]),
        pixel_to_world(BOSON_640, pose, uv_th),
        atol=1e-6,
    )
    want = rig.world.truth_mask(fp.rgb_intrinsics, pose, 0.0, reduction=RGB_ARRIVAL_REDUCTION)
    assert np.array_equal(fp.truth_rgb, want)


# --- thermal ------------------------------------------------------------------------------------


def test_uncalibrated_counts_have_no_kelvin_map_and_gain_offset_are_reported(nominal):
    pose = _edge_pose(nominal.world.scenario)
    ref = nominal.render(pose, 1.0)
    raw = _rig(radiometric=False).render(pose, 1.0)
    assert raw.counts_to_kelvin is None
    assert np.array_equal(raw.thermal_counts, ref.thermal_counts)  # same camera, no calibration
    hot = _rig(counts_gain_K=0.01, counts_offset_K=250.0).render(pose, 1.0)
    assert hot.counts_to_kelvin == (0.01, 250.0)
    k_ref = 0.02 * ref.thermal_counts.astype(float) + 200.0
    k_hot = 0.01 * hot.thermal_counts.astype(float) + 250.0
    cool = ~cv2.dilate(ref.truth_thermal.astype(np.uint8), np.ones((41, 41))).astype(bool)
    assert np.median(k_hot[cool]) == pytest.approx(np.median(k_ref[cool]), abs=0.05)
    # 16 bits at 0.01 K per count end at 250 + 655.35 K: the hottest flames saturate there.
    flames = k_ref > 906.0
    assert flames.any() and np.all(hot.thermal_counts[flames] == 65535)


def test_ground_heat_warms_unburned_ground_more_downwind_than_upwind(nominal):
    scn = nominal.world.scenario
    pose = _whole_fire_pose(scn)
    base = nominal.render(pose, 0.0)
    heated = _rig(ground_heat_K=20.0, ground_heat_m=3.0).render(pose, 0.0)
    diff_K = 0.02 * (heated.thermal_counts.astype(float) - base.thermal_counts.astype(float))
    d_px, cos = _outward_cos(base.truth_thermal, (0.0, -1.0))  # the wind blows to image top
    ring = (d_px * base.gsd_m > 0.5) & (d_px * base.gsd_m < 2.0)
    downwind, upwind = diff_K[ring & (cos > 0.7)].mean(), diff_K[ring & (cos < -0.7)].mean()
    assert downwind > 12.0 and downwind > 2.5 * upwind and upwind > 1.0, (downwind, upwind)
    far = d_px * base.gsd_m > 30.0
    assert np.abs(diff_K[far]).max() < 0.05  # it decays over metres
    deep = cv2.erode(base.truth_thermal.astype(np.uint8), np.ones((31, 31))).astype(bool)
    assert np.abs(diff_K[deep]).max() < 0.05  # and burned ground is not heated


def test_the_halo_leans_towards_halo_dir_deg(nominal):
    scn = nominal.world.scenario
    pose = _whole_fire_pose(scn)
    base = _rig(halo_frac=0.0).render(pose, 0.0)
    d_px, cos = _outward_cos(base.truth_thermal, (0.0, -1.0))
    ring = (d_px * base.gsd_m > 1.0) & (d_px * base.gsd_m < 6.0)

    def down_minus_up(**knobs):
        fp = _rig(halo_frac=0.3, **knobs).render(pose, 0.0)
        diff = fp.thermal_counts.astype(float) - base.thermal_counts.astype(float)
        return diff[ring & (cos > 0.7)].mean() - diff[ring & (cos < -0.7)].mean()

    assert down_minus_up() > 0.0
    assert down_minus_up(halo_dir_deg=scn.wind_to_deg + 180.0) < 0.0
    assert down_minus_up(halo_lean=1.6) > down_minus_up()


# --- RGB ----------------------------------------------------------------------------------------


def test_ash_makes_burned_ground_brighter_than_vegetation_in_places(nominal):
    scn = nominal.world.scenario
    pose = _edge_pose(scn)
    arr = nominal.world.arrival_in_camera(RGB_1280, pose)
    burned_out = arr <= -scn.residence_s - 5.0
    veg = ~cv2.dilate((arr <= 2.0).astype(np.uint8), np.ones((25, 25))).astype(bool)
    assert burned_out.mean() > 0.1 and veg.mean() > 0.1

    def bright_fraction(fp):
        lum = cv2.cvtColor(fp.rgb, cv2.COLOR_BGR2GRAY)
        return float(np.mean(lum[burned_out] > np.median(lum[veg])))

    ash_rig = _rig(ash_frac=0.3)
    a = ash_rig.render(pose, 2.0)
    assert bright_fraction(nominal.render(pose, 2.0)) < 0.01
    assert 0.15 < bright_fraction(a) < 0.45
    # The ash lies on the ground: moving the camera 12 RGB px to its right moves the pattern.
    right = (math.sin(pose.yaw_rad), -math.cos(pose.yaw_rad))
    step = 12 * a.rgb_gsd_m
    moved = CameraPose(pose.x_m + step * right[0], pose.y_m + step * right[1], pose.alt_m,
                       pose.yaw_rad)  # fmt: skip
    b = ash_rig.render(moved, 2.0)
    sl = np.s_[100:620, 880:1260]  # burned-out ground only, in both views
    assert burned_out[sl].all()
    ash_a = cv2.cvtColor(a.rgb, cv2.COLOR_BGR2GRAY)[sl] > 120
    ash_b = cv2.cvtColor(b.rgb, cv2.COLOR_BGR2GRAY)[sl] > 120
    assert _best_shift_px(ash_a, ash_b, max_dx=14, max_dy=2) == (-12, 0)


def test_char_level_sets_the_grey_of_burned_ground(nominal):
    scn = nominal.world.scenario
    pose = _edge_pose(scn)
    burned_out = nominal.world.arrival_in_camera(RGB_1280, pose) <= -scn.residence_s - 5.0

    def char_grey(rig):
        return float(
            np.mean(cv2.cvtColor(rig.render(pose, 2.0).rgb, cv2.COLOR_BGR2GRAY)[burned_out])
        )

    nominal_grey = char_grey(nominal)
    assert 30.0 < nominal_grey < 55.0  # today's char: about 40 plus the sensor's noise floor
    assert char_grey(_rig(char_level=15.0)) < nominal_grey - 15.0
    assert char_grey(_rig(char_level=80.0)) > nominal_grey + 25.0


def test_exposure_and_gamma_reshape_the_histogram(nominal):
    pose = _edge_pose(nominal.world.scenario)
    ref = nominal.render(pose, 1.0).rgb
    over = _rig(rgb_exposure=1.6).render(pose, 1.0).rgb
    under = _rig(rgb_exposure=0.6).render(pose, 1.0).rgb
    dark = _rig(rgb_gamma=1.25).render(pose, 1.0).rgb
    # One lookup table on the final image.
    assert np.array_equal(over, cv2.LUT(ref, tone_lut(1.6, 1.0)))
    assert np.mean(over == 255) > 10 * max(np.mean(ref == 255), 1e-4)  # saturates
    assert int(under.max()) <= round(0.6 * 255)
    assert len(np.unique(under[..., 1])) < 0.7 * len(np.unique(ref[..., 1]))  # crushed
    assert np.median(dark) < np.median(ref) - 10  # gamma > 1 darkens the mid-tones
    assert tone_lut(1.0, 1.0) is None


def test_a_low_sun_casts_tree_shadows_on_the_anti_sun_side():
    flat = sim.World(sim.scenario("calm"), seed=0).landscape
    sunny = sim.World(sim.scenario("calm", sun_elev_deg=20.0, sun_az_deg=140.0), seed=0).landscape
    window = np.s_[1024:3072, 1024:3072]  # the middle kilometre: a dozen tree rows
    a, b = np.asarray(flat.bgr[window]), np.asarray(sunny.bgr[window])
    # A shadow leaves sky light only (about half); deeper terrain shading alone stays above 0.7.
    darker = b.astype(np.int16).sum(axis=2) < 0.65 * a.astype(np.int16).sum(axis=2)
    g, blue, red = (a[..., i].astype(np.int16) for i in (1, 0, 2))
    crowns = (
        (g >= 70) & (g < 100) & (np.abs(blue - g // 2) <= 1) & (np.abs(red - g * 55 // 100) <= 1)
    )
    crowns &= ~darker  # tree crowns are lit from above
    assert crowns.mean() > 1e-3
    # 8 m trees, sun 20 deg up: 22 m (44 px) shadows pointing away from the sun (azimuth 140).
    az = math.radians(140.0)
    away = np.array([-math.cos(az), math.sin(az)])  # raster (col, row), rows grow south

    def shadowed_fraction(offset_px):
        dc, dr = np.rint(offset_px * away).astype(int)
        shifted = np.roll(crowns, (dr, dc), axis=(0, 1))
        return float(darker[shifted].mean())

    assert shadowed_fraction(18.0) > 0.6
    assert shadowed_fraction(-18.0) < 0.25  # (only where a neighbour's shadow falls)
    # Thermal: shaded ground is at most slightly (1 K) cooler.
    delta = flat.ambient_code[window].astype(int) - sunny.ambient_code[window].astype(int)
    assert delta[darker].max() <= 4 and np.median(delta[darker]) == 4


def test_vegetation_tint_scales_the_field_colours():
    flat = sim.World(sim.scenario("calm"), seed=0).landscape
    tinted = sim.World(sim.scenario("calm", veg_tint=(1.2, 1.0, 0.8)), seed=0).landscape
    window = np.s_[1024:3072:4, 1024:3072:4]
    a = np.asarray(flat.bgr[window]).reshape(-1, 3).astype(float)
    b = np.asarray(tinted.bgr[window]).reshape(-1, 3).astype(float)
    ratio = b.mean(axis=0) / a.mean(axis=0)
    np.testing.assert_allclose(ratio, (1.2, 1.0, 0.8), atol=0.03)
    assert np.array_equal(flat.ambient_code, tinted.ambient_code)  # thermal is colour-blind


def test_texture_scale_sizes_the_grain_and_keeps_its_amplitude():
    from sim.landscape import fine_grain, terrain_shading_gain

    noise = np.random.default_rng(0).normal(0.0, 1.0, (512, 512)).astype(np.float32)

    def lag1_corr(g):
        return float(np.corrcoef(g[:, :-1].ravel(), g[:, 1:].ravel())[0, 1])

    nominal, coarse, fine = (fine_grain(noise, s) for s in (1.0, 2.0, 0.5))
    assert np.array_equal(nominal, cv2.GaussianBlur(noise, (0, 0), 0.7) * 2.2)  # today's grain
    assert lag1_corr(fine) < lag1_corr(nominal) - 0.1 < lag1_corr(coarse) - 0.2
    np.testing.assert_allclose([coarse.std(), fine.std()], nominal.std(), rtol=1e-3)
    # Terrain shading deepens as the sun gets lower (nominal at 45 deg or without a sun).
    assert terrain_shading_gain(None) == 0.06 and terrain_shading_gain(45.0) == pytest.approx(0.06)
    assert terrain_shading_gain(70.0) < 0.06 < terrain_shading_gain(20.0) <= 0.18


@pytest.fixture(scope="module")
def randomised_world():
    """Seed 0 of the randomised preset: 0.75 RGB scale, uncalibrated counts, ash and shadows."""
    return sim.World(sim.scenario("randomised", seed=0), seed=0)


def test_a_randomised_world_renders_deterministically_with_its_drawn_cameras(randomised_world):
    scn = randomised_world.scenario
    assert scn.rgb_scale == 0.75 and not scn.radiometric and scn.reg_shift_rgb_px != (0.0, 0.0)
    pose = _edge_pose(scn)
    a = sim.SensorRig(randomised_world, seed=0).render(pose, 1.0)
    b = sim.SensorRig(randomised_world, seed=0).render(pose, 1.0)
    assert a.rgb.shape == (540, 960, 3) and a.counts_to_kelvin is None
    assert np.array_equal(a.rgb, b.rgb) and np.array_equal(a.thermal_counts, b.thermal_counts)
    assert not np.allclose(a.thermal_to_rgb_true, a.thermal_to_rgb)
    assert 0.05 < a.truth_thermal.mean() < 0.95  # the team start still sees the fire edge
    from sim.world import _world_key

    other = sim.scenario("randomised", seed=1)
    assert other.wind_to_deg != scn.wind_to_deg
    assert _world_key(other, 1) != randomised_world.key


def test_a_periodic_tile_warps_the_same_as_border_wrap_only_faster():
    from sim.appearance import periodic_noise, periodic_tile_view
    from sim.sensors import warp_to_camera

    tile = np.clip(periodic_noise(np.random.default_rng(1), 64, 4.0) * 60 + 128, 0, 255)
    tile = tile.astype(np.uint8)
    tile2 = np.tile(tile, (2, 2))
    for scale, theta, (tx, ty) in ((6.0, 0.3, (-1000.0, 517.0)), (0.2, -1.1, (40.0, -9.0))):
        c, s = scale * math.cos(theta), scale * math.sin(theta)
        m = np.array([[c, -s, tx], [s, c, ty], [0.0, 0.0, 1.0]])
        src, m2, wrap = periodic_tile_view(tile2, m, (300, 200))
        assert wrap == (scale < 1.0)  # a destination wider than one period falls back to wrap
        want = warp_to_camera(tile, m, (300, 200), wrap=True)
        got = warp_to_camera(src, m2, (300, 200), wrap=wrap)
        assert np.abs(got.astype(int) - want.astype(int)).max() <= 1


@pytest.mark.parametrize("grey", [198.0, 175.0, 40.0])
def test_blend_towards_grey_matches_the_three_channel_formula(grey):
    """Bit-identical to the blend taken on three channels, in any view (odd widths too)."""
    rng = np.random.default_rng(5)
    img = rng.integers(0, 256, (37, 101, 3), dtype=np.uint8)
    alpha = rng.integers(0, 256, (37, 101), dtype=np.uint8)
    for ys, xs in ((slice(None), slice(None)), (slice(3, 30), slice(7, 88))):
        roi, a8 = img[ys, xs].copy(), alpha[ys, xs]
        a3 = cv2.merge([np.ascontiguousarray(a8)] * 3)
        keep = cv2.multiply(roi, cv2.bitwise_not(a3), scale=1 / 255)
        want = cv2.add(keep, cv2.convertScaleAbs(a3, alpha=grey / 255.0))
        out = img.copy()
        blend_towards_grey(out[ys, xs], a8, grey)
        assert np.array_equal(out[ys, xs], want)
        untouched = np.ones(img.shape[:2], bool)
        untouched[ys, xs] = False
        assert np.array_equal(out[untouched], img[untouched])
