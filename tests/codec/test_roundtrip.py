"""Round trips of every message type within the stated error bounds (hypothesis)."""

from __future__ import annotations

import math

from hypothesis import assume, given, settings

import codec
from tests.codec.strategies import (
    FLOAT_SLACK,
    FOOTPRINT_TOL_M,
    MM_TOL_M,
    POSE_TOL_M,
    ROBUST,
    SIGMA_TOL_M,
    SPEED_TOL_MPS,
    UNIT_TOL,
    YAW_TOL_RAD,
    guidances,
    messages,
    states,
)


def _close(a: float, b: float, tol: float) -> bool:
    return abs(a - b) <= tol + FLOAT_SLACK * max(1.0, abs(a))


def _angle_error(a: float, b: float) -> float:
    return abs((a - b + math.pi) % (2 * math.pi) - math.pi)


def _check_pose(sent: codec.Pose, got: codec.Pose) -> None:
    assert _close(sent.x_m, got.x_m, POSE_TOL_M)
    assert _close(sent.y_m, got.y_m, POSE_TOL_M)
    assert _close(sent.z_m, got.z_m, POSE_TOL_M)
    assert _angle_error(sent.yaw_rad, got.yaw_rad) <= YAW_TOL_RAD + FLOAT_SLACK
    assert -math.pi <= got.yaw_rad < math.pi


def _fits(msg) -> bool:
    return codec.encoded_size(msg) <= codec.MAX_FRAME_BYTES


@settings(max_examples=300, **ROBUST)
@given(guidances())
def test_guidance_round_trip_within_bounds(msg: codec.Guidance) -> None:
    assume(_fits(msg))
    got = codec.decode(codec.encode(msg))
    assert isinstance(got, codec.Guidance)
    assert (got.sender, got.seq, got.ts_ms, got.term) == (msg.sender, msg.seq, msg.ts_ms, msg.term)
    assert _close(msg.gsd_m, got.gsd_m, MM_TOL_M)
    assert _close(msg.eps_m, got.eps_m, MM_TOL_M)
    assert _close(msg.v_mps, got.v_mps, SPEED_TOL_MPS)
    _check_pose(msg.pose, got.pose)
    assert len(got.polylines) == len(msg.polylines)
    half_cell = got.gsd_m / 2
    assert (got.confidence is None) == (msg.confidence is None)
    if msg.confidence is not None:
        assert _close(msg.confidence, got.confidence, UNIT_TOL)
    assert len(got.footprint) == len(msg.footprint)
    for (x0, y0), (x1, y1) in zip(msg.footprint, got.footprint, strict=True):
        assert _close(x0, x1, FOOTPRINT_TOL_M) and _close(y0, y1, FOOTPRINT_TOL_M)
    for sent, back in zip(msg.polylines, got.polylines, strict=True):
        assert back.closed == sent.closed
        assert back.border == sent.border
        assert len(back.points) == len(sent.points)
        for (x0, y0), (x1, y1) in zip(sent.points, back.points, strict=True):
            # Each vertex lies within half a (decoded) GSD cell on each axis.
            assert _close(x0, x1, half_cell)
            assert _close(y0, y1, half_cell)


@settings(max_examples=300, **ROBUST)
@given(states)
def test_state_round_trip_within_bounds(msg: codec.State) -> None:
    got = codec.decode(codec.encode(msg))
    assert isinstance(got, codec.State)
    assert (got.sender, got.seq, got.ts_ms, got.term, got.leader) == (
        msg.sender,
        msg.seq,
        msg.ts_ms,
        msg.term,
        msg.leader,
    )
    assert (got.role, got.mode, got.gnss) == (msg.role, msg.mode, msg.gnss)
    assert isinstance(got.role, codec.Role)
    assert isinstance(got.mode, codec.Mode)
    assert isinstance(got.gnss, codec.GnssStatus)
    _check_pose(msg.pose, got.pose)
    for name in ("vx_mps", "vy_mps", "vz_mps"):
        assert _close(getattr(msg, name), getattr(got, name), SPEED_TOL_MPS)
    assert _close(msg.health, got.health, UNIT_TOL)
    assert _close(msg.battery_frac, got.battery_frac, UNIT_TOL)
    assert _close(msg.pos_sigma_m, got.pos_sigma_m, SIGMA_TOL_M)


@settings(max_examples=150, **ROBUST)
@given(messages)
def test_encoded_size_equals_length_of_encoding(msg) -> None:
    size = codec.encoded_size(msg)
    assume(size <= codec.MAX_FRAME_BYTES)
    assert len(codec.encode(msg)) == size
    key = codec.AuthKey(1, b"k")
    assert len(codec.encode(msg, key=key)) == codec.encoded_size(msg, key=key) == size + 7


@settings(max_examples=200, **ROBUST)
@given(messages)
def test_decoded_message_re_encodes_to_the_same_bytes(msg) -> None:
    assume(codec.encoded_size(msg) <= codec.MAX_FRAME_BYTES)
    data = codec.encode(msg)
    assert codec.encode(codec.decode(data)) == data


def test_numpy_like_points_are_accepted() -> None:
    class Rows:  # what an (N, 2) array offers, without importing numpy here
        def tolist(self):
            return [[1.0, 2.0], [3.0, 4.5]]

    msg = codec.Guidance(
        0, 0, 0, 0, 0.5, 1.0, codec.Pose(0, 0, 0, 0), 0.0, (codec.Polyline(Rows(), False),)
    )
    got = codec.decode(codec.encode(msg))
    assert got.polylines[0].points == ((1.0, 2.0), (3.0, 4.5))
