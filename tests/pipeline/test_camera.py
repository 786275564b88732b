"""Camera model: GSD formula, pixel <-> world round trip, footprint geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.camera import (
    BOSON_640,
    RGB_1280,
    CameraError,
    CameraIntrinsics,
    CameraPose,
    footprint_m,
    gsd_m,
    homography_world_to_pixel,
    pixel_to_world,
    world_to_pixel,
)


def test_gsd_matches_formula_for_boson_at_120_m():
    expected = 2 * 120.0 * math.tan(math.radians(25.0)) / 640
    assert gsd_m(BOSON_640, 120.0) == pytest.approx(expected, rel=1e-12)
    assert gsd_m(BOSON_640, 120.0) == pytest.approx(0.1749, abs=1e-3)


def test_gsd_equals_ground_distance_between_adjacent_nadir_pixels():
    pose = CameraPose(10.0, -5.0, 130.0, yaw_rad=0.3)
    c = np.array([[BOSON_640.cx_px, BOSON_640.cy_px], [BOSON_640.cx_px + 1, BOSON_640.cy_px]])
    xy = pixel_to_world(BOSON_640, pose, c)
    assert np.linalg.norm(xy[1] - xy[0]) == pytest.approx(gsd_m(BOSON_640, 130.0), rel=1e-9)


def test_intrinsics_derive_focal_and_vfov():
    assert BOSON_640.focal_px == pytest.approx(320 / math.tan(math.radians(25)))
    assert BOSON_640.vfov_rad == pytest.approx(2 * math.atan(256 / BOSON_640.focal_px))
    assert RGB_1280.vfov_rad > BOSON_640.vfov_rad


def test_nadir_principal_point_hits_ground_below_camera():
    pose = CameraPose(100.0, 200.0, 120.0, yaw_rad=1.0)
    xy = pixel_to_world(BOSON_640, pose, np.array([[BOSON_640.cx_px, BOSON_640.cy_px]]))
    np.testing.assert_allclose(xy, [[100.0, 200.0]], atol=1e-9)


def test_yaw_half_pi_is_north_up_east_right():
    pose = CameraPose(0.0, 0.0, 100.0, yaw_rad=math.pi / 2)
    uv = world_to_pixel(BOSON_640, pose, np.array([[10.0, 0.0], [0.0, 10.0]]))
    assert uv[0, 0] > BOSON_640.cx_px  # east is right
    assert uv[1, 1] < BOSON_640.cy_px  # north is up


@settings(max_examples=60, deadline=None)
@given(
    x=st.floats(-5000, 5000),
    y=st.floats(-5000, 5000),
    alt=st.floats(20, 400),
    yaw=st.floats(-math.pi, math.pi),
    pitch=st.floats(-math.pi / 2, -math.pi / 2 + 0.6),
)
def test_pixel_world_pixel_round_trip_within_half_pixel(x, y, alt, yaw, pitch):
    pose = CameraPose(x, y, alt, yaw_rad=yaw, pitch_rad=pitch)
    for intr in (BOSON_640, RGB_1280):
        u, v = np.meshgrid(
            np.linspace(-0.5, intr.width_px - 0.5, 9), np.linspace(-0.5, intr.height_px - 0.5, 7)
        )
        uv = np.column_stack([u.ravel(), v.ravel()])
        back = world_to_pixel(intr, pose, pixel_to_world(intr, pose, uv))
        assert np.max(np.abs(back - uv)) < 0.5
        assert np.max(np.abs(back - uv)) < 1e-6  # in fact exact up to rounding


def test_homography_agrees_with_world_to_pixel():
    pose = CameraPose(3.0, 4.0, 110.0, yaw_rad=0.7, pitch_rad=-1.2)
    xy = np.array([[3.0, 60.0], [20.0, 80.0], [-15.0, 40.0]])
    h = homography_world_to_pixel(BOSON_640, pose)
    hom = np.column_stack([xy, np.ones(3)]) @ h.T
    np.testing.assert_allclose(
        hom[:, :2] / hom[:, 2:], world_to_pixel(BOSON_640, pose, xy), atol=1e-9
    )


def test_nadir_footprint_is_rectangle_of_gsd_times_size():
    pose = CameraPose(50.0, -20.0, 120.0, yaw_rad=0.4)
    poly = footprint_m(BOSON_640, pose)
    g = gsd_m(BOSON_640, 120.0)
    sides = np.linalg.norm(np.roll(poly, -1, axis=0) - poly, axis=1)
    np.testing.assert_allclose(sides, [640 * g, 512 * g, 640 * g, 512 * g], rtol=1e-9)
    np.testing.assert_allclose(poly.mean(axis=0), [50.0, -20.0], atol=1e-9)
    # Top edge (corners 0 -> 1) runs along image right = (sin yaw, -cos yaw).
    d = (poly[1] - poly[0]) / sides[0]
    np.testing.assert_allclose(d, [math.sin(0.4), -math.cos(0.4)], atol=1e-9)


def test_rgb_footprint_covers_thermal_footprint():
    import cv2

    pose = CameraPose(0.0, 0.0, 120.0, yaw_rad=0.9)
    rgb = footprint_m(RGB_1280, pose).astype(np.float32)
    for p in footprint_m(BOSON_640, pose):
        assert cv2.pointPolygonTest(rgb, (float(p[0]), float(p[1])), False) > 0


def test_oblique_footprint_is_longer_ahead():
    pose = CameraPose(0.0, 0.0, 100.0, yaw_rad=0.0, pitch_rad=-1.2)
    poly = footprint_m(BOSON_640, pose)
    top = np.linalg.norm(poly[1] - poly[0])
    bottom = np.linalg.norm(poly[2] - poly[3])
    assert top > bottom
    assert poly[:2, 0].mean() > poly[2:, 0].mean()  # image top is farther along yaw


def test_bad_parameters_raise_named_errors():
    with pytest.raises(CameraError, match="hfov_rad"):
        CameraIntrinsics(640, 512, 4.0)
    with pytest.raises(CameraError, match="width_px"):
        CameraIntrinsics(0, 512, 1.0)
    with pytest.raises(CameraError, match="alt_m"):
        gsd_m(BOSON_640, 1.0) and footprint_m(BOSON_640, CameraPose(0, 0, -1.0))
    with pytest.raises(CameraError, match="horizon"):
        footprint_m(BOSON_640, CameraPose(0, 0, 100.0, pitch_rad=-0.1))
    with pytest.raises(CameraError, match=r"\(N, 2\)"):
        world_to_pixel(BOSON_640, CameraPose(0, 0, 100.0), np.zeros((3, 3)))


def test_rays_above_horizon_give_nan():
    pose = CameraPose(0, 0, 100.0, pitch_rad=0.0)
    xy = pixel_to_world(BOSON_640, pose, np.array([[320.0, 10.0], [320.0, 500.0]]))
    assert np.isnan(xy[0]).all()
    assert np.isfinite(xy[1]).all()
