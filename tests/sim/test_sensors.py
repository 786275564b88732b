"""Thermal and RGB rendering: contract shapes, radiometry, smoke, saturation, FFC, registration."""

from __future__ import annotations

import itertools
import math

import cv2
import numpy as np
import pytest

import sim
from pipeline.camera import BOSON_640, RGB_1280, CameraPose, pixel_to_world
from sim.sensors import RGB_ARRIVAL_REDUCTION, THERMAL_ARRIVAL_REDUCTION


@pytest.fixture(scope="module")
def calm():
    world = sim.World(sim.scenario("calm"), seed=0)
    return world, sim.SensorRig(world, seed=0)


def _edge_pose(scn, alt_m=None):
    x, y = scn.team_start_xy_m
    return CameraPose(x, y, alt_m or scn.leader_alt_m, yaw_rad=scn.wind_dir_rad)


def test_frame_pair_follows_the_contract(calm):
    world, rig = calm
    pose = _edge_pose(world.scenario)
    fp = rig.render(pose, 3.0)
    assert fp.thermal_counts.shape == (512, 640) and fp.thermal_counts.dtype == np.uint16
    assert fp.rgb.shape == (720, 1280, 3) and fp.rgb.dtype == np.uint8
    assert fp.truth_thermal.shape == (512, 640) and fp.truth_thermal.dtype == bool
    assert fp.truth_rgb.shape == (720, 1280) and fp.truth_rgb.dtype == bool
    assert fp.thermal_to_rgb.shape == (3, 3) and fp.thermal_to_rgb.dtype == np.float64
    assert fp.gsd_m == pytest.approx(2 * pose.alt_m * math.tan(BOSON_640.hfov_rad / 2) / 640)
    assert fp.pose == pose and fp.t_s == 3.0
    assert fp.thermal_intrinsics == BOSON_640 and fp.rgb_intrinsics == RGB_1280
    # The team start is on the fire edge: both burned and unburned ground are in view.
    assert 0.1 < fp.truth_thermal.mean() < 0.9


def test_truth_mask_matches_world_queries(calm):
    world, rig = calm
    pose = _edge_pose(world.scenario)
    fp = rig.render(pose, 0.0)
    th, rgb = THERMAL_ARRIVAL_REDUCTION, RGB_ARRIVAL_REDUCTION
    assert np.array_equal(fp.truth_thermal, world.truth_mask(BOSON_640, pose, 0.0, reduction=th))
    assert np.array_equal(fp.truth_rgb, world.truth_mask(RGB_1280, pose, 0.0, reduction=rgb))


@pytest.mark.parametrize("pitch_rad", [-math.pi / 2, -1.2])
def test_coarse_arrival_truth_masks_are_the_exact_ones_but_for_a_few_edge_pixels(calm, pitch_rad):
    world, rig = calm
    x_m, y_m = world.scenario.team_start_xy_m
    pose = CameraPose(x_m, y_m, 120.0, yaw_rad=0.3, pitch_rad=pitch_rad)
    fp = rig.render(pose, 4.0)
    for got, intr in ((fp.truth_thermal, BOSON_640), (fp.truth_rgb, RGB_1280)):
        exact = world.truth_mask(intr, pose, 4.0)
        edge = cv2.morphologyEx(exact.astype(np.uint8), cv2.MORPH_GRADIENT, np.ones((5, 5)))
        differ = got != exact
        assert 0.1 < exact.mean() < 0.9
        assert np.count_nonzero(differ) <= 2e-3 * np.count_nonzero(edge)  # of the edge pixels
        assert not np.any(differ & (edge == 0))  # within 2 px of the exact edge


def test_thermal_to_rgb_maps_to_the_same_ground_point(calm):
    _world, rig = calm
    pose = CameraPose(10.0, 20.0, 130.0, yaw_rad=0.4, pitch_rad=-1.3)
    fp = rig.render(pose, 0.0)
    uv_th = np.array([[0.0, 0.0], [639.0, 511.0], [320.0, 100.0]])
    hom = np.column_stack([uv_th, np.ones(3)]) @ fp.thermal_to_rgb.T
    uv_rgb = hom[:, :2] / hom[:, 2:]
    np.testing.assert_allclose(
        pixel_to_world(RGB_1280, pose, uv_rgb), pixel_to_world(BOSON_640, pose, uv_th), atol=1e-6
    )


def test_radiometry_ambient_fire_and_burned_ranges(calm):
    world, rig = calm
    fp = rig.render(_edge_pose(world.scenario), 2.0)
    gain, offset = fp.counts_to_kelvin
    kelvin = gain * fp.thermal_counts.astype(np.float64) + offset
    outside = kelvin[~cv2.dilate(fp.truth_thermal.astype(np.uint8), np.ones((41, 41))).astype(bool)]
    assert np.percentile(outside, 1) >= 285.0 and np.percentile(outside, 99) <= 320.0
    assert 700.0 <= kelvin.max() <= 1150.0
    inside = kelvin[cv2.erode(fp.truth_thermal.astype(np.uint8), np.ones((61, 61))).astype(bool)]
    assert np.median(inside) > np.median(outside) + 10.0  # burned ground stays warm


def test_netd_noise_is_about_50_mK():
    scn = sim.scenario("calm", fpn_K=0.0, ffc_interval_s=0.0)
    world = sim.World(scn, seed=0)
    rig = sim.SensorRig(world, seed=0)
    pose = CameraPose(600.0, -600.0, 120.0)  # far from the fire: static ground
    a = rig.render(pose, 1.0).thermal_counts.astype(np.float64)
    b = rig.render(pose, 2.0).thermal_counts.astype(np.float64)
    netd = np.std(a - b) / math.sqrt(2) * sim.COUNTS_GAIN_K
    assert 0.02 < netd < 0.08


def test_thermal_edge_is_blurrier_than_rgb_edge(calm):
    """Fire signal spills outside the truth edge in thermal (PSF, halo) but not in RGB."""
    world, rig = calm
    fp = rig.render(_edge_pose(world.scenario), 0.0)

    def spill(img, truth, gsd):
        d_out = cv2.distanceTransform((~truth).astype(np.uint8), cv2.DIST_L2, 5) * gsd
        d_in = cv2.distanceTransform(truth.astype(np.uint8), cv2.DIST_L2, 5) * gsd
        far = img[(d_out > 1.0) & (d_out < 2.0)].mean()
        near = img[(d_out > 0.25) & (d_out < 0.6)].mean()
        edge_in = img[(d_in > 0) & (d_in < 0.4)].mean()
        return abs(near - far) / abs(edge_in - far)

    th = fp.thermal_counts.astype(np.float64)
    lum = cv2.cvtColor(fp.rgb, cv2.COLOR_BGR2GRAY).astype(np.float64)
    s_th = spill(th, fp.truth_thermal, fp.gsd_m)
    s_rgb = spill(lum, fp.truth_rgb, fp.rgb_gsd_m)
    assert s_th > 0.05 and s_rgb < 0.5 * s_th, (s_th, s_rgb)


def _edge_contrast(fp):
    lum = cv2.cvtColor(fp.rgb, cv2.COLOR_BGR2GRAY).astype(np.float32)
    lum = cv2.GaussianBlur(lum, (0, 0), 1.0)
    gx = cv2.Sobel(lum, cv2.CV_32F, 1, 0)
    gy = cv2.Sobel(lum, cv2.CV_32F, 0, 1)
    mask = fp.truth_rgb.astype(np.uint8)
    edge = cv2.morphologyEx(mask, cv2.MORPH_GRADIENT, np.ones((5, 5), np.uint8)).astype(bool)
    return float(np.mean(np.hypot(gx, gy)[edge]))


def test_smoke_lowers_rgb_edge_contrast_monotonically_with_density():
    base = sim.scenario("smoke")
    world = sim.World(base, seed=0)
    hx, hy = base.head_xy_m
    th = base.wind_dir_rad
    pose = CameraPose(hx - 30 * math.cos(th), hy - 30 * math.sin(th), 120.0, yaw_rad=th)
    contrasts = []
    for density in (0.0, 0.25, 0.5, 0.75, 1.0):
        w = sim.World(sim.scenario("smoke", smoke_density=density), seed=0)
        assert w.key == world.key  # sensor knobs share the cached world
        fp = sim.SensorRig(w, seed=0).render(pose, 10.0)
        assert 0.05 < fp.truth_rgb.mean() < 0.95
        contrasts.append(_edge_contrast(fp))
    assert all(b < a for a, b in itertools.pairwise(contrasts)), contrasts
    assert contrasts[-1] < 0.6 * contrasts[0]


def test_saturation_clips_at_the_range_limit():
    scn = sim.scenario("saturation")
    world = sim.World(scn, seed=0)
    rig = sim.SensorRig(world, seed=0)
    fp = rig.render(_edge_pose(scn), 0.0)
    gain, offset = fp.counts_to_kelvin
    limit = int((scn.thermal_max_K - offset) / gain)
    assert int(fp.thermal_counts.max()) == limit
    assert np.count_nonzero(fp.thermal_counts == limit) > 500  # a flat-topped front
    assert gain * limit + offset == pytest.approx(scn.thermal_max_K, abs=gain)
    calm_world = sim.World(sim.scenario("calm"), seed=0)
    calm_fp = sim.SensorRig(calm_world, seed=0).render(_edge_pose(calm_world.scenario), 0.0)
    calm_limit = int((calm_world.scenario.thermal_max_K - offset) / gain)
    assert np.count_nonzero(calm_fp.thermal_counts >= calm_limit) == 0


def test_flat_field_correction_freezes_the_thermal_frame(calm):
    world, _ = calm
    rig = sim.SensorRig(world, seed=5)
    starts = [s for s in rig._ffc_starts if 0.0 <= s < world.scenario.horizon_s - 5]
    t0 = starts[0]
    pose = _edge_pose(world.scenario)
    moved = CameraPose(pose.x_m + 3.0, pose.y_m, pose.alt_m, pose.yaw_rad)
    before = rig.render(pose, t0 - 0.3)
    a = rig.render(pose, t0 + 0.05)
    b = rig.render(moved, t0 + 0.6)
    after = rig.render(moved, t0 + world.scenario.ffc_duration_s + 0.1)
    assert not before.thermal_frozen and a.thermal_frozen and b.thermal_frozen
    assert np.array_equal(a.thermal_counts, b.thermal_counts)
    assert not after.thermal_frozen
    assert not np.array_equal(after.thermal_counts, b.thermal_counts)
    assert not np.array_equal(a.rgb, b.rgb)  # the RGB camera keeps running


def test_frames_change_with_time_and_same_inputs_repeat(calm):
    world, _ = calm
    pose = _edge_pose(world.scenario)
    r1 = sim.SensorRig(world, seed=2, thermal=BOSON_640)
    r2 = sim.SensorRig(world, seed=2)
    f1, f2 = r1.render(pose, 4.0), r2.render(pose, 4.0)
    assert np.array_equal(f1.thermal_counts, f2.thermal_counts) and np.array_equal(f1.rgb, f2.rgb)
    f3 = r1.render(pose, 14.0)
    assert f3.truth_thermal.sum() != f1.truth_thermal.sum()  # the front moved


def test_texture_scenario_has_more_rgb_edges_off_the_fire():
    def edge_density(name):
        scn = sim.scenario(name)
        world = sim.World(scn, seed=0)
        fp = sim.SensorRig(world, seed=0).render(CameraPose(500.0, 500.0, 120.0), 0.0)
        edges = cv2.Canny(cv2.cvtColor(fp.rgb, cv2.COLOR_BGR2GRAY), 40, 120)
        return np.count_nonzero(edges) / edges.size

    assert edge_density("texture") > 1.5 * edge_density("calm")


def test_render_rejects_poses_that_see_the_horizon(calm):
    from pipeline.camera import CameraError

    world, rig = calm
    with pytest.raises(CameraError, match="horizon"):
        rig.render(CameraPose(0.0, 0.0, 120.0, pitch_rad=-0.3), 0.0)
    with pytest.raises(CameraError, match="alt_m"):
        world.truth_mask(BOSON_640, CameraPose(0.0, 0.0, -5.0), 0.0)


def test_smoke_drifts_downwind_of_the_fire():
    scn = sim.scenario("smoke")
    world = sim.World(scn, seed=0)
    depth, to_world = world.smoke_field(0.0)
    u = np.array([math.cos(scn.wind_dir_rad), math.sin(scn.wind_dir_rad)])
    head = np.array(scn.head_xy_m)
    back = np.array(scn.ignition_point_m)

    def at(p):
        cr = np.linalg.inv(to_world) @ np.array([p[0], p[1], 1.0])
        c, r = np.rint(cr[:2]).astype(int)
        return float(depth[r, c])

    downwind = at(head + 80.0 * u)
    upwind = at(back - 80.0 * u)
    assert downwind > 0.2 and upwind < 0.1 * downwind, (downwind, upwind)


def test_a_scheduled_flat_field_correction_freezes_when_the_scenario_says():
    scn = sim.scenario("calm", ffc_interval_s=0.0, ffc_schedule=((12.0, 14.5),))
    world = sim.World(scn, seed=0)
    rig = sim.SensorRig(world, seed=1)
    pose = _edge_pose(scn)
    before, a, b, after = (rig.render(pose, t) for t in (11.9, 12.0, 14.4, 14.5))
    assert not before.thermal_frozen and a.thermal_frozen and b.thermal_frozen
    assert np.array_equal(a.thermal_counts, b.thermal_counts)
    assert not after.thermal_frozen and not np.array_equal(after.thermal_counts, b.thermal_counts)
    with pytest.raises(sim.ScenarioError, match=r"ffc_schedule\[0\]"):
        sim.scenario("calm", ffc_schedule=((5.0, 4.0),))
