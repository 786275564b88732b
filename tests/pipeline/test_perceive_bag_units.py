"""The pure parts of reading a bag: image bytes to planes, stamp pairing, poses, calibration."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from pipeline.bag_sync import FrameSync, Synced, Unpaired
from pipeline.calibration import CalibrationError, PoseMount, parse_calibration
from pipeline.image_decode import ImageDecodeError, from_ros_compressed, from_ros_image
from pipeline.ros_pose import (
    interpolate_pose,
    optical_quaternion,
    pose_from_body_flu,
    pose_from_optical,
)

RNG = np.random.default_rng(7)
THERMAL = RNG.integers(0, 65535, (5, 7), dtype=np.uint16)
BGR = RNG.integers(0, 255, (4, 6, 3), dtype=np.uint8)


def _raw(img, encoding, *, pad=0, big=False):
    arr = img.astype(img.dtype.newbyteorder(">" if big else "<"))
    rows = arr.reshape(arr.shape[0], -1).view(np.uint8)
    rows = np.hstack([rows, np.zeros((rows.shape[0], pad), np.uint8)])
    h, w = img.shape[:2]
    return {
        "encoding": encoding,
        "height": h,
        "width": w,
        "step": rows.shape[1],
        "is_bigendian": int(big),
        "data": rows.tobytes(),
    }


@pytest.mark.parametrize("encoding", ["mono16", "16UC1"])
@pytest.mark.parametrize(("pad", "big"), [(0, False), (6, False), (2, True), (1, False), (3, True)])
def test_16_bit_thermal_with_padding_and_either_byte_order(encoding, pad, big):
    got = from_ros_image("thermal", **_raw(THERMAL, encoding, pad=pad, big=big))
    assert got.dtype == np.uint16 and np.array_equal(got, THERMAL)


def test_colour_encodings_become_bgr_and_mono8_works_for_both_roles():
    rgb = BGR[..., ::-1]
    assert np.array_equal(from_ros_image("rgb", **_raw(BGR, "bgr8")), BGR)
    assert np.array_equal(from_ros_image("rgb", **_raw(rgb, "rgb8", pad=3)), BGR)
    rgba = np.dstack([rgb, np.full(BGR.shape[:2], 9, np.uint8)])
    assert np.array_equal(from_ros_image("rgb", **_raw(rgba, "rgba8")), BGR)
    grey = BGR[..., 0].copy()
    as_rgb = from_ros_image("rgb", **_raw(grey, "mono8"))
    assert as_rgb.shape == (*grey.shape, 3) and all(
        np.array_equal(as_rgb[..., k], grey) for k in range(3)
    )
    as_thermal = from_ros_image("thermal", **_raw(grey, "mono8"))
    assert as_thermal.dtype == np.uint8 and np.array_equal(as_thermal, grey)


def test_bad_raw_images_say_what_is_wrong():
    with pytest.raises(ImageDecodeError, match="unknown encoding 'bgr8' for a thermal image"):
        from_ros_image("thermal", **_raw(BGR, "bgr8"))
    with pytest.raises(ImageDecodeError, match="unknown encoding 'mono16' for an RGB image"):
        from_ros_image("rgb", **_raw(THERMAL, "mono16"))
    short = _raw(THERMAL, "mono16")
    short["data"] = short["data"][:-1]
    with pytest.raises(ImageDecodeError, match="data holds 69 bytes, 70 needed"):
        from_ros_image("thermal", **short)
    narrow = _raw(THERMAL, "mono16")
    narrow["step"] = 13
    with pytest.raises(ImageDecodeError, match="step 13 bytes does not hold a row of 7"):
        from_ros_image("thermal", **narrow)


def test_compressed_images():
    _, png16 = cv2.imencode(".png", THERMAL)
    got = from_ros_compressed("thermal", fmt="mono16; png compressed ", data=png16.tobytes())
    assert np.array_equal(got, THERMAL)
    _, png = cv2.imencode(".png", BGR)
    assert np.array_equal(from_ros_compressed("rgb", fmt="png", data=png.tobytes()), BGR)
    stored_rgb = from_ros_compressed("rgb", fmt="rgb8; png compressed rgb8", data=png.tobytes())
    assert np.array_equal(stored_rgb, BGR[..., ::-1])
    with pytest.raises(ImageDecodeError, match="must be single-channel"):
        from_ros_compressed("thermal", fmt="png", data=png.tobytes())
    with pytest.raises(ImageDecodeError, match="unknown compressed format"):
        from_ros_compressed("thermal", fmt="16UC1; compressedDepth png", data=png16.tobytes())
    with pytest.raises(ImageDecodeError, match="does not decode"):
        from_ros_compressed("rgb", fmt="jpeg", data=b"\xff\xd8 not a jpeg")


MS = 1_000_000


def _drain(sync, events):
    out = []
    for kind, t_ms, item in events:
        out += sync.add(kind, t_ms * MS, item)
    return out + sync.finish()


def test_thermal_frames_pair_with_the_nearest_rgb_frame_within_tolerance():
    # thermal at 9 Hz, RGB at 30 Hz with 3 ms of jitter, merged in stamp order as recorded
    thermal = [(round(k * 1000 / 9), "t", k) for k in range(9)]
    rgb = [(round(k * 1000 / 30) + (3 if k % 2 else -3), "c", k) for k in range(2, 31)]
    events = sorted(
        [("thermal", t, i) for t, _, i in thermal] + [("rgb", t, i) for t, _, i in rgb],
        key=lambda e: e[1],
    )
    got = _drain(FrameSync(20 * MS), events)
    stamps = {i: t for t, _, i in rgb}
    assert [g.stamp_ns for g in got] == [t * MS for t, _, _ in thermal]
    first = got[0]  # t = 0: the first RGB frame is 64 ms later
    assert isinstance(first, Unpaired) and first.missing == "rgb" and first.nearest_ns == 64 * MS
    assert first.outside  # before the RGB camera's first frame
    for g, (t, _, _) in zip(got[1:], thermal[1:], strict=True):
        assert isinstance(g, Synced)
        best = min(stamps.values(), key=lambda s: (abs(s - t), s))
        assert g.rgb_stamp_ns == best * MS and abs(best - t) <= 20


def test_poses_are_interpolated_or_taken_nearest_and_frames_wait_for_them():
    pose = lambda x, yaw: {"x_m": x, "y_m": 0.0, "alt_m": 100.0, "yaw_rad": yaw, "pitch_rad": -1.5}  # noqa: E731
    sync = FrameSync(10 * MS, pose_tolerance_ns=100 * MS)
    assert sync.add("pose", 0, pose(0.0, 3.0)) == []
    assert sync.add("thermal", 50 * MS, "t0") == []
    assert sync.add("rgb", 52 * MS, "c0") + sync.add("rgb", 90 * MS, "c1") == []  # no pose after
    (done,) = sync.add("pose", 100 * MS, pose(10.0, -3.0))
    assert isinstance(done, Synced) and done.rgb == "c0"
    assert done.pose["x_m"] == pytest.approx(5.0)
    # yaw along the shorter arc through pi, not through 0
    assert math.remainder(done.pose["yaw_rad"] - math.pi, 2 * math.pi) == pytest.approx(
        0.0, abs=1e-9
    )
    # a pose gap wider than twice the tolerance: the nearest within tolerance, else unpaired
    sync.add("thermal", 150 * MS, "t1")
    sync.add("rgb", 150 * MS, "c2")
    sync.add("thermal", 380 * MS, "t2")  # 120 ms before the next pose
    sync.add("rgb", 380 * MS, "c3")
    got = sync.add("pose", 500 * MS, pose(50.0, 0.0)) + sync.finish()
    assert isinstance(got[0], Synced) and got[0].pose["x_m"] == 10.0
    assert isinstance(got[1], Unpaired) and got[1].missing == "pose"
    assert got[1].nearest_ns == 500 * MS and not got[1].outside  # a gap inside the pose stream


def test_a_stopped_rgb_stream_does_not_hold_frames_past_the_horizon():
    sync = FrameSync(10 * MS, horizon_ns=1000 * MS)
    sync.add("rgb", 0, "c0")
    decided = []
    for k in range(30):
        decided += sync.add("thermal", k * 100 * MS, k)
        assert sync.pending <= 11  # images are not held past the horizon
    assert len(decided) == 1 and isinstance(decided[0], Synced)
    # the unpaired ones wait, without their images, to learn whether the camera stopped
    rest = sync.finish()
    assert [d.stamp_ns for d in rest] == [k * 100 * MS for k in range(1, 30)]
    assert all(isinstance(d, Unpaired) and d.outside and d.nearest_ns == 0 for d in rest)


def test_a_camera_that_stops_or_starts_long_after_the_horizon_is_outside_its_span():
    def run(rgb_ms):
        sync = FrameSync(10 * MS, horizon_ns=1000 * MS)
        events = [("thermal", k * 100, k) for k in range(60)] + [("rgb", t, t) for t in rgb_ms]
        return _drain(sync, sorted(events, key=lambda e: e[1]))

    stopped = run(range(0, 1000, 100))  # the RGB camera stops at 0.9 s of 6 s
    assert all(isinstance(d, Synced) for d in stopped[:10])
    assert all(isinstance(d, Unpaired) and d.outside for d in stopped[10:])
    late = run(range(5000, 6000, 100))  # it starts at 5 s: 5 horizons late
    assert all(isinstance(d, Unpaired) and d.outside for d in late[:50])
    assert late[0].nearest_ns == 5000 * MS
    assert all(isinstance(d, Synced) for d in late[50:])
    gap = run([*range(0, 1000, 100), *range(4000, 6000, 100)])  # silent 3 s: a gap
    assert [d.stamp_ns // MS for d in gap if isinstance(d, Unpaired)] == list(
        range(1000, 4000, 100)
    )
    assert not any(d.outside for d in gap if isinstance(d, Unpaired))
    assert [d.stamp_ns for d in gap] == sorted(d.stamp_ns for d in gap)


def test_optical_quaternion_round_trips_and_body_poses_use_the_mount():
    for yaw in np.linspace(-math.pi, math.pi, 13)[:-1]:
        for pitch in (-math.pi / 2, -1.2, -0.4):
            got = pose_from_optical((1.0, 2.0, 80.0), optical_quaternion(yaw, pitch))
            assert got["pitch_rad"] == pytest.approx(pitch, abs=1e-12)
            assert math.remainder(got["yaw_rad"] - yaw, 2 * math.pi) == pytest.approx(
                0.0, abs=1e-12
            )
            assert (got["x_m"], got["y_m"], got["alt_m"]) == (1.0, 2.0, 80.0)
    heading = 0.7  # body x (the nose) 0.7 rad from east, rolled a little
    half = heading / 2
    q = (0.02, 0.0, math.sin(half), math.cos(half))
    body = pose_from_body_flu((0.0, 0.0, 50.0), q, PoseMount("body_flu", -1.4, 0.1))
    assert body["yaw_rad"] == pytest.approx(heading + 0.1, abs=1e-3) and body["pitch_rad"] == -1.4
    with pytest.raises(ValueError, match="above the horizon: a vehicle body pose"):
        pose_from_optical((0.0, 0.0, 50.0), (0.0, 0.0, 0.0, 1.0))  # level body: axis up
    with pytest.raises(ValueError, match="above the ground plane"):
        pose_from_optical((0.0, 0.0, -5.0), optical_quaternion(0.0, -1.0))
    mid = interpolate_pose(
        {"x_m": 0, "y_m": 0, "alt_m": 10, "yaw_rad": 0, "pitch_rad": -1}, 0,
        {"x_m": 4, "y_m": 2, "alt_m": 20, "yaw_rad": 1, "pitch_rad": -1}, 4, 1,
    )  # fmt: skip
    assert mid == pytest.approx(
        {"x_m": 1, "y_m": 0.5, "alt_m": 12.5, "yaw_rad": 0.25, "pitch_rad": -1}
    )


def test_calibration_lens_by_focal_length_and_named_errors():
    h = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
    by_fov = parse_calibration(
        {
            "thermal_to_rgb": h,
            "thermal_intrinsics": {"width_px": 640, "height_px": 512, "hfov_rad": 0.9},
        },
        "c.yaml",
        require_gsd=False,
    )
    fx = 320 / math.tan(0.45)
    by_fx = parse_calibration(
        {
            "thermal_to_rgb": h,
            "thermal_intrinsics": {"width_px": 640, "height_px": 512, "fx_px": fx},
        },
        "c.yaml",
        require_gsd=False,
    )
    assert by_fx.gsd_m is None
    assert by_fx.thermal_intrinsics["hfov_rad"] == pytest.approx(
        by_fov.thermal_intrinsics["hfov_rad"]
    )
    with pytest.raises(CalibrationError, match=r"c\.yaml: pose has unknown field\(s\) roll_rad"):
        parse_calibration({"gsd_m": 1, "thermal_to_rgb": h, "pose": {"roll_rad": 0}}, "c.yaml")
    with pytest.raises(CalibrationError, match=r"c\.yaml: pose\.convention must be one of"):
        parse_calibration(
            {"gsd_m": 1, "thermal_to_rgb": h, "pose": {"convention": "ned"}}, "c.yaml"
        )
    with pytest.raises(
        CalibrationError, match=r"c\.yaml: thermal_intrinsics\.width_px must be a positive"
    ):
        parse_calibration(
            {
                "thermal_to_rgb": h,
                "thermal_intrinsics": {"width_px": 0, "height_px": 5, "hfov_rad": 1},
            },
            "c.yaml",
            require_gsd=False,
        )


def test_pose_messages_of_each_type_become_camera_poses():
    from types import SimpleNamespace as NS

    from pipeline.bag_frames import _pose
    from pipeline.calibration import Calibration

    half = 0.35
    inner = NS(
        position=NS(x=3.0, y=4.0, z=60.0),
        orientation=NS(x=0.0, y=0.0, z=math.sin(half), w=math.cos(half)),
    )
    h = np.eye(3)
    body = Calibration(1.0, h, None, None, None, PoseMount("body_flu", -1.5, 0.0))
    for kind, msg in (
        ("nav_msgs/msg/Odometry", NS(pose=NS(pose=inner))),
        ("geometry_msgs/msg/PoseWithCovarianceStamped", NS(pose=NS(pose=inner))),
        ("geometry_msgs/msg/PoseStamped", NS(pose=inner)),
    ):
        got = _pose("/p", kind, msg, 0, body)
        assert got == pytest.approx(
            {"x_m": 3.0, "y_m": 4.0, "alt_m": 60.0, "yaw_rad": 0.7, "pitch_rad": -1.5}
        )
    origin = {"lat_deg": 38.7, "lon_deg": 27.9, "alt_m": 200.0}
    fix_cal = Calibration(1.0, h, None, None, origin, PoseMount(mount_yaw_rad=0.3))
    fix = NS(status=NS(status=0), latitude=38.7, longitude=27.9, altitude=320.0)
    got = _pose("/fix", "sensor_msgs/msg/NavSatFix", fix, 0, fix_cal)
    assert got["alt_m"] == pytest.approx(120.0) and abs(got["x_m"]) < 1e-6
    assert got["yaw_rad"] == 0.3 and got["pitch_rad"] == pytest.approx(-math.pi / 2)
    no_fix = NS(status=NS(status=-1), latitude=0.0, longitude=0.0, altitude=0.0)
    assert _pose("/fix", "sensor_msgs/msg/NavSatFix", no_fix, 0, fix_cal) is None


def test_zero_stamps_are_unset_on_an_unstamped_topic_and_kept_on_a_clock_that_starts_at_zero():
    from pipeline.bag_sync import HeaderStamps

    s = HeaderStamps()
    # simulation time: the first stamp is a real 0, held until the next tells
    assert s.add("/sim", 0, 5_000, "a") == []
    assert s.add("/sim", 100, 5_100, "b") == [(0, "a"), (100, "b")]
    assert s.add("/sim", 0, 5_200, "c") == [(5_200, "c")]  # later, a zero is unset
    # a driver that does not stamp: every zero takes the log time
    assert s.add("/raw", 0, 7_000, "x") == []
    assert s.add("/raw", 0, 7_100, "y") == [(7_000, "x"), (7_100, "y")]
    assert s.add("/raw", 0, 7_200, "z") == [(7_200, "z")]
    # stamped from the start: as it is, never held
    assert s.add("/cam", 42, 9_000, "p") == [(42, "p")]
    # a lone zero-stamped message at the end takes its log time
    assert s.add("/once", 0, 8_000, "q") == []
    assert s.finish() == [("/once", 8_000, "q")] and s.finish() == []


def test_rgb_frames_and_poses_with_no_thermal_frame_to_take_them_are_not_piled_up():
    sync = FrameSync(10 * MS, pose_tolerance_ns=100 * MS, horizon_ns=1000 * MS)
    for k in range(600):  # 20 s of 30 Hz RGB and poses before the thermal camera starts
        sync.add("rgb", k * 33 * MS, k)
        sync.add("pose", k * 33 * MS, {"x_m": k, "y_m": 0, "alt_m": 9, "yaw_rad": 0})
    assert len(sync._rgb) <= 32 and len(sync._poses) <= 32
    sync.add("thermal", 600 * 33 * MS, "t")
    sync.add("rgb", 600 * 33 * MS, 600)
    sync.add("pose", 600 * 33 * MS, {"x_m": 600, "y_m": 0, "alt_m": 9, "yaw_rad": 0})
    (first,) = sync.finish()
    assert isinstance(first, Synced) and first.rgb == 600 and first.pose["x_m"] == 600
