"""Camera poses from ROS 2 pose messages, and back (pure functions, no I/O).

A camera pose here is the dict :mod:`pipeline.frames` uses: ``x_m``, ``y_m`` (local ENU
metres), ``alt_m`` (above the ground plane), ``yaw_rad`` (the image top's heading,
counter-clockwise from east) and ``pitch_rad`` (optical-axis elevation, ``-pi/2`` nadir); see
:mod:`pipeline.camera`. The camera model has no roll: a roll in a message is dropped.

* ``geometry_msgs/PoseStamped``, convention ``camera_optical`` (default): the pose of the
  thermal camera's optical frame (REP 103: x right, y down, z along the optical axis) in the
  local ENU frame, z the height above the ground plane. Yaw comes from the image-right axis,
  pitch from the optical axis, both well conditioned at nadir.
* ``geometry_msgs/PoseStamped``, convention ``body_flu``: the vehicle's body (x forward, y left,
  z up, as MAVROS publishes ``local_position/pose``); the camera is on a stabilised mount at
  ``mount_pitch_rad``, its image top ``mount_yaw_rad`` from the nose.
* ``sensor_msgs/NavSatFix``: WGS84 latitude, longitude and ellipsoidal altitude, put in the
  ENU frame of the calibration's ``origin`` (whose ``alt_m`` is the ground's ellipsoidal
  height); a fix has no attitude, so yaw and pitch are the mount's.
"""

from __future__ import annotations

import math

import numpy as np

from .calibration import PoseMount

__all__ = [
    "interpolate_pose",
    "optical_quaternion",
    "pose_from_body_flu",
    "pose_from_fix",
    "pose_from_optical",
]


def _rotation(q: tuple[float, float, float, float]) -> np.ndarray:
    x, y, z, w = q
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if not n > 1e-9:
        raise ValueError("orientation quaternion is zero")
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _pose(x_m: float, y_m: float, alt_m: float, yaw_rad: float, pitch_rad: float) -> dict:
    if not alt_m > 0.0:
        raise ValueError(f"the camera is {alt_m:.2f} m above the ground plane (must be > 0)")
    return {
        "x_m": float(x_m),
        "y_m": float(y_m),
        "alt_m": float(alt_m),
        "yaw_rad": float(yaw_rad),
        "pitch_rad": float(pitch_rad),
    }


def pose_from_optical(
    position: tuple[float, float, float], orientation: tuple[float, float, float, float]
) -> dict:
    """The camera pose of an optical-frame ``PoseStamped`` (orientation as x, y, z, w)."""
    r = _rotation(orientation)
    right, axis = r[:, 0], r[:, 2]
    yaw = math.atan2(right[0], -right[1])
    pitch = math.atan2(axis[2], math.hypot(axis[0], axis[1]))
    if pitch >= 0.0:
        raise ValueError(
            f"the optical axis points {math.degrees(pitch):+.0f} deg above the horizon: a vehicle "
            "body pose? (set pose.convention: body_flu in the calibration)"
        )
    return _pose(position[0], position[1], position[2], yaw, pitch)


def pose_from_body_flu(
    position: tuple[float, float, float],
    orientation: tuple[float, float, float, float],
    mount: PoseMount,
) -> dict:
    """The camera pose of a vehicle-body ``PoseStamped`` with the camera on ``mount``."""
    r = _rotation(orientation)
    heading = math.atan2(r[1, 0], r[0, 0])
    return _pose(
        position[0], position[1], position[2], heading + mount.mount_yaw_rad, mount.mount_pitch_rad
    )


def pose_from_fix(
    lat_deg: float, lon_deg: float, alt_m: float, origin: dict, mount: PoseMount
) -> dict:
    """The camera pose of a ``NavSatFix`` about ``origin`` ({lat_deg, lon_deg, alt_m})."""
    from .geodesy import GeoOrigin, wgs84_to_enu

    o = GeoOrigin(origin["lat_deg"], origin["lon_deg"], origin["alt_m"])
    e, n, u = wgs84_to_enu(o, np.array([[lon_deg, lat_deg, alt_m]], dtype=np.float64))[0]
    return _pose(e, n, u, mount.mount_yaw_rad, mount.mount_pitch_rad)


def optical_quaternion(yaw_rad: float, pitch_rad: float) -> tuple[float, float, float, float]:
    """The optical frame's orientation (x, y, z, w) for a camera at ``yaw_rad``, ``pitch_rad``:
    the inverse of :func:`pose_from_optical` (for writing bags)."""
    from .camera import CameraPose, camera_rotation

    r = camera_rotation(CameraPose(0.0, 0.0, 1.0, yaw_rad, pitch_rad))
    # Shepperd's method: the largest of w, x, y, z first, for accuracy
    t = np.trace(r)
    if t > 0:
        s = 2.0 * math.sqrt(1.0 + t)
        w, x, y, z = (
            0.25 * s,
            (r[2, 1] - r[1, 2]) / s,
            (r[0, 2] - r[2, 0]) / s,
            (r[1, 0] - r[0, 1]) / s,
        )
    else:
        i = int(np.argmax(np.diag(r)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(1.0 + r[i, i] - r[j, j] - r[k, k])
        q = [0.0, 0.0, 0.0]
        q[i] = 0.25 * s
        q[j] = (r[j, i] + r[i, j]) / s
        q[k] = (r[k, i] + r[i, k]) / s
        w = (r[k, j] - r[j, k]) / s
        x, y, z = q
    return (float(x), float(y), float(z), float(w))


def interpolate_pose(p0: dict, t0_ns: int, p1: dict, t1_ns: int, t_ns: int) -> dict:
    """The pose at ``t_ns`` between two stamped poses: linear in position and pitch, yaw along
    the shorter arc. ``t0_ns == t1_ns`` returns ``p0``."""
    if t1_ns == t0_ns:
        return dict(p0)
    f = (t_ns - t0_ns) / (t1_ns - t0_ns)
    if f == 0.0:
        return dict(p0)
    if f == 1.0:
        return dict(p1)
    out = {k: p0[k] + f * (p1[k] - p0[k]) for k in ("x_m", "y_m", "alt_m", "pitch_rad")}
    dyaw = math.remainder(p1["yaw_rad"] - p0["yaw_rad"], 2.0 * math.pi)
    out["yaw_rad"] = p0["yaw_rad"] + f * dyaw
    return out
