"""Every out-of-range or mistyped input raises EncodeError naming the field and its range."""

from __future__ import annotations

import dataclasses
import math

import pytest

import codec

POSE = codec.Pose(10.0, 20.0, 50.0, 0.5)
FRONT = codec.Polyline(((12.0, 25.0), (40.0, 31.5), (55.2, 10.1)), True)
GUIDANCE = codec.Guidance(0, 1, 1000, 1, 0.15, 0.45, POSE, 12.0, (FRONT,))
STATE = codec.State(
    1, 2, 3, 4, 0, codec.Role.FOLLOWER, codec.Mode.NOMINAL, POSE, 1.0, 2.0, 0.0, 0.9,
    codec.GnssStatus.NOMINAL, 0.7, 1.5,
)  # fmt: skip

NAN = math.nan
INF = math.inf

# (field, bad value, a fragment the message must contain)
COMMON = [
    ("sender", -1, "[0, 254]"),
    ("sender", 255, "[0, 254]"),
    ("sender", 1.5, "integer"),
    ("sender", "0", "integer"),
    ("seq", -1, "[0, 65535]"),
    ("seq", 65536, "[0, 65535]"),
    ("ts_ms", -1, "[0, 4294967295]"),
    ("ts_ms", 1 << 32, "[0, 4294967295]"),
    ("term", 70000, "[0, 65535]"),
    ("term", None, "integer"),
]
GUIDANCE_CASES = [
    *COMMON,
    ("gsd_m", 0.0, "[0.001, 65.535] m"),
    ("gsd_m", -0.1, "[0.001, 65.535] m"),
    ("gsd_m", 70.0, "[0.001, 65.535] m"),
    ("gsd_m", NAN, "finite"),
    ("eps_m", -0.01, "[0, 65.535] m"),
    ("eps_m", INF, "finite"),
    ("v_mps", 400.0, "[-327.68, 327.67] m/s"),
    ("v_mps", NAN, "finite"),
    ("v_mps", "fast", "finite"),
]
STATE_CASES = [
    *COMMON,
    ("leader", 256, "[0, 255]"),
    ("leader", -1, "[0, 255]"),
    ("role", 3, "0=FOLLOWER"),
    ("mode", 5, "4=SAFE_HOLD"),
    ("gnss", 3, "2=LOST"),
    ("gnss", "LOST", "0=NOMINAL"),
    ("vx_mps", 328.0, "[-327.68, 327.67] m/s"),
    ("vy_mps", -328.0, "[-327.68, 327.67] m/s"),
    ("vz_mps", NAN, "finite"),
    ("health", 1.01, "[0, 1]"),
    ("health", -0.01, "[0, 1]"),
    ("battery_frac", 1.5, "[0, 1]"),
    ("battery_frac", NAN, "finite"),
    ("pos_sigma_m", -0.01, "[0, 655.35] m"),
    ("pos_sigma_m", 700.0, "[0, 655.35] m"),
    ("pos_sigma_m", INF, "finite"),
]
POSE_CASES = [
    ("x_m", 83886.08, "[-83886.08, 83886.07] m"),  # the exact int24 range, not rounded
    ("x_m", -90000.0, "m"),
    ("y_m", NAN, "finite"),
    ("z_m", 1e9, "finite"),
    ("yaw_rad", NAN, "finite angle"),
    ("yaw_rad", INF, "finite angle"),
]


def _check(msg, field: str, fragment: str) -> None:
    with pytest.raises(codec.EncodeError) as info:
        codec.encode(msg)
    assert info.value.field == field
    assert str(info.value).startswith(f"{field}: ")
    assert fragment in str(info.value)


@pytest.mark.parametrize(("field", "value", "fragment"), GUIDANCE_CASES)
def test_guidance_field_out_of_range_is_named(field: str, value, fragment: str) -> None:
    _check(dataclasses.replace(GUIDANCE, **{field: value}), field, fragment)


@pytest.mark.parametrize(("field", "value", "fragment"), STATE_CASES)
def test_state_field_out_of_range_is_named(field: str, value, fragment: str) -> None:
    _check(dataclasses.replace(STATE, **{field: value}), field, fragment)


@pytest.mark.parametrize(("field", "value", "fragment"), POSE_CASES)
@pytest.mark.parametrize("base", [GUIDANCE, STATE], ids=["guidance", "state"])
def test_pose_field_out_of_range_is_named(base, field: str, value, fragment: str) -> None:
    pose = dataclasses.replace(POSE, **{field: value})
    _check(dataclasses.replace(base, pose=pose), f"pose.{field}", fragment)


@pytest.mark.parametrize(
    ("polylines", "field", "fragment"),
    [
        (None, "polylines", "tuple"),
        ((FRONT,) * 256, "polylines", "0..255"),
        ((FRONT, "front"), "polylines[1]", "codec.Polyline"),
        ((codec.Polyline((), True),), "polylines[0].points", "1..1024"),
        ((codec.Polyline(((0.0, 0.0),) * 1025, False),), "polylines[0].points", "1..1024"),
        ((codec.Polyline(((0.0, 0.0), (NAN, 1.0)), False),), "polylines[0].points[1]", "finite"),
        ((codec.Polyline(((0.0, INF),), False),), "polylines[0].points[0]", "finite"),
        ((codec.Polyline(((0.0, 0.0), (9e4, 0.0)), False),), "polylines[0].points[1]", "83886.07"),
        ((FRONT, codec.Polyline(((1.0, 2.0, 3.0),), False)), "polylines[1].points[0]", "pair"),
        ((codec.Polyline(((1.0, "2"),), False),), "polylines[0].points[0]", "pair"),
        ((codec.Polyline(5, False),), "polylines[0].points", "pairs"),
    ],
)
def test_bad_polylines_are_named(polylines, field: str, fragment: str) -> None:
    msg = dataclasses.replace(GUIDANCE, polylines=polylines)
    _check(msg, field, fragment)
    with pytest.raises(codec.EncodeError) as info:
        codec.encoded_size(msg)
    assert info.value.field == field


def test_wrong_pose_type_is_named() -> None:
    _check(dataclasses.replace(GUIDANCE, pose=(1.0, 2.0, 3.0, 0.0)), "pose", "codec.Pose")


def test_non_message_is_rejected() -> None:
    for junk in (None, "guidance", POSE, FRONT):
        with pytest.raises(codec.EncodeError) as info:
            codec.encode(junk)  # type: ignore[arg-type]
        assert info.value.field == "message"


def test_frame_over_the_size_cap_is_rejected_and_encoded_size_still_reports_it() -> None:
    # Vertices far apart on a fine grid: about 7 bytes each, well over the 1400-byte cap.
    points = tuple((float(i % 2) * 80000.0, float(i) * 70.0) for i in range(400))
    msg = dataclasses.replace(GUIDANCE, gsd_m=0.001, polylines=(codec.Polyline(points, False),))
    assert codec.encoded_size(msg) > codec.MAX_FRAME_BYTES
    with pytest.raises(codec.EncodeError) as info:
        codec.encode(msg)
    assert info.value.field == "message"
    assert "1400-byte cap" in str(info.value)


def test_encode_errors_are_codec_errors() -> None:
    assert issubclass(codec.EncodeError, codec.CodecError)
    assert issubclass(codec.DecodeError, codec.CodecError)
    assert not issubclass(codec.EncodeError, codec.DecodeError)
