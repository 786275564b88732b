"""Writing frames as a ROS 2 bag in MCAP (``mcap-ros2-support``; no ROS install needed).

What a real flight's rosbag2 holds, built from our own frames so that a bag and a frame
directory with the same frames can be compared (the tests and ``bench.perceive_bag_bench``):
thermal and RGB as ``sensor_msgs/msg/Image`` (``mono16``/``mono8`` and ``bgr8``/``rgb8``/
``mono8``) or ``sensor_msgs/msg/CompressedImage`` (PNG), and optionally the camera pose as
``geometry_msgs/msg/PoseStamped`` (the thermal camera's optical frame in local ENU) or
``sensor_msgs/msg/NavSatFix`` (WGS84, about an origin). Header stamps are the frames' ``t_s``
in nanoseconds; the log time is the stamp (plus ``rgb_offset_ns`` for the RGB frames' stamps,
to exercise pairing). :func:`frame_dir_to_bag` converts a frame directory.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

__all__ = ["MSGDEFS", "BagFrame", "frame_dir_to_bag", "write_bag"]

_SEP = "=" * 80
_HEADER = "std_msgs/Header header\n"
_TIME = f"{_SEP}\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n" + (
    f"{_SEP}\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"
)

#: ROS 2 message definitions, as rosbag2 stores them in a bag's schema records
MSGDEFS = {
    "sensor_msgs/msg/Image": _HEADER
    + "uint32 height\nuint32 width\nstring encoding\nuint8 is_bigendian\nuint32 step\n"
    + "uint8[] data\n"
    + _TIME,
    "sensor_msgs/msg/CompressedImage": _HEADER + "string format\nuint8[] data\n" + _TIME,
    "geometry_msgs/msg/PoseStamped": _HEADER
    + "geometry_msgs/Pose pose\n"
    + f"{_SEP}\nMSG: geometry_msgs/Pose\ngeometry_msgs/Point position\n"
    + "geometry_msgs/Quaternion orientation\n"
    + f"{_SEP}\nMSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n"
    + f"{_SEP}\nMSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\n"
    + "float64 w 1\n"
    + _TIME,
    "sensor_msgs/msg/NavSatFix": _HEADER
    + "NavSatStatus status\nfloat64 latitude\nfloat64 longitude\nfloat64 altitude\n"
    + "float64[9] position_covariance\nuint8 position_covariance_type\n"
    + f"{_SEP}\nMSG: sensor_msgs/NavSatStatus\nint8 status\nuint16 service\n"
    + _TIME,
}


@dataclass(frozen=True)
class BagFrame:
    """One frame pair to write: thermal counts (2-D), RGB as BGR (None: no RGB message, an
    unpaired frame), optional camera pose dict."""

    t_s: float
    thermal: np.ndarray
    rgb_bgr: np.ndarray | None
    pose: dict | None = None


def _header(stamp_ns: int, frame_id: str) -> dict:
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return {"stamp": {"sec": sec, "nanosec": nanosec}, "frame_id": frame_id}


def _raw(img: np.ndarray, encoding: str, stamp_ns: int, frame_id: str) -> dict:
    import cv2

    if encoding == "rgb8":
        img = img[..., ::-1]
    elif encoding == "mono8" and img.ndim == 3:
        img = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    elif encoding == "mono8" and img.dtype != np.uint8:
        raise ValueError("mono8 needs an 8-bit image")
    img = np.ascontiguousarray(img)
    h, w = img.shape[:2]
    little = img.dtype.byteorder in ("<", "=", "|")
    return {
        "header": _header(stamp_ns, frame_id),
        "height": h,
        "width": w,
        "encoding": encoding,
        "is_bigendian": 0 if little else 1,
        "step": img.strides[0],
        "data": img.tobytes(),
    }


def _png(img: np.ndarray, fmt: str, stamp_ns: int, frame_id: str) -> dict:
    import cv2

    ok, buf = cv2.imencode(".png", img)
    if not ok:
        raise ValueError("PNG encoding failed")
    return {"header": _header(stamp_ns, frame_id), "format": fmt, "data": buf.tobytes()}


def write_bag(
    path: str,
    frames: Iterable[BagFrame],
    *,
    thermal_topic: str = "/thermal/image_raw",
    rgb_topic: str = "/rgb/image_raw",
    pose_topic: str | None = None,
    pose_type: str = "pose",
    origin: dict | None = None,
    compressed: bool = False,
    thermal_encoding: str | None = None,
    rgb_encoding: str = "bgr8",
    rgb_offset_ns: int = 0,
    chunk_compression: str = "zstd",
    chunk_size: int = 1024 * 1024,
) -> int:
    """Write ``frames`` to ``path`` as a ROS 2 MCAP bag; returns the number of frame pairs.

    ``pose_type`` "pose" writes PoseStamped (optical frame), "fix" NavSatFix about ``origin``.
    ``thermal_encoding`` defaults to mono16 for 16-bit frames and mono8 for 8-bit ones.
    ``chunk_compression``: "zstd", "lz4" or "none"; ``chunk_size`` in bytes (a chunk closes
    once it holds this much).
    """
    from mcap.writer import CompressionType
    from mcap_ros2.writer import Writer

    kind = "sensor_msgs/msg/CompressedImage" if compressed else "sensor_msgs/msg/Image"
    count = 0
    with open(path, "wb") as fh:
        writer = Writer(
            fh, chunk_size=chunk_size, compression=CompressionType[chunk_compression.upper()]
        )
        image_schema = writer.register_msgdef(kind, MSGDEFS[kind])
        pose_kind = (
            "geometry_msgs/msg/PoseStamped"
            if pose_type == "pose"
            else ("sensor_msgs/msg/NavSatFix")
        )
        pose_schema = writer.register_msgdef(pose_kind, MSGDEFS[pose_kind]) if pose_topic else None
        for fr in frames:
            t_ns = round(fr.t_s * 1e9)
            rgb_ns = t_ns + int(rgb_offset_ns)
            if compressed:
                mono = "mono16" if fr.thermal.dtype == np.uint16 else "mono8"
                t_msg = _png(fr.thermal, f"{mono}; png compressed ", t_ns, "thermal_optical")
                c_msg = (
                    None
                    if fr.rgb_bgr is None
                    else _png(fr.rgb_bgr, "bgr8; png compressed bgr8", rgb_ns, "rgb_optical")
                )
            else:
                enc = thermal_encoding or ("mono16" if fr.thermal.dtype == np.uint16 else "mono8")
                t_msg = _raw(fr.thermal, enc, t_ns, "thermal_optical")
                c_msg = (
                    None
                    if fr.rgb_bgr is None
                    else _raw(fr.rgb_bgr, rgb_encoding, rgb_ns, "rgb_optical")
                )
            writer.write_message(thermal_topic, image_schema, t_msg, log_time=t_ns, sequence=count)
            if pose_topic and fr.pose is not None:
                writer.write_message(
                    pose_topic,
                    pose_schema,
                    _pose_msg(fr.pose, t_ns, pose_type, origin),
                    log_time=t_ns,
                )
            if c_msg is not None:
                writer.write_message(rgb_topic, image_schema, c_msg, log_time=max(t_ns, rgb_ns))
            count += 1
        writer.finish()
    return count


def _pose_msg(pose: dict, stamp_ns: int, pose_type: str, origin: dict | None) -> dict:
    from .ros_pose import optical_quaternion

    header = _header(stamp_ns, "map")
    if pose_type == "pose":
        x, y, z, w = optical_quaternion(pose["yaw_rad"], pose.get("pitch_rad", -np.pi / 2))
        return {
            "header": header,
            "pose": {
                "position": {"x": pose["x_m"], "y": pose["y_m"], "z": pose["alt_m"]},
                "orientation": {"x": x, "y": y, "z": z, "w": w},
            },
        }
    from .geodesy import GeoOrigin, enu_to_wgs84

    if origin is None:
        raise ValueError("a NavSatFix pose topic needs an origin")
    o = GeoOrigin(origin["lat_deg"], origin["lon_deg"], origin["alt_m"])
    lon, lat, alt = enu_to_wgs84(o, np.array([[pose["x_m"], pose["y_m"], pose["alt_m"]]]))[0]
    return {
        "header": header,
        "status": {"status": 0, "service": 1},
        "latitude": float(lat),
        "longitude": float(lon),
        "altitude": float(alt),
        "position_covariance": [0.0] * 9,
        "position_covariance_type": 0,
    }


def frame_dir_to_bag(root: str, path: str, **options) -> int:
    """Write a frame directory's frames (and poses, when ``pose_topic`` is given) as a bag."""
    from .frames import iter_frames, load_frame_dir

    fd = load_frame_dir(root)
    if options.get("pose_type") == "fix" and options.get("origin") is None:
        options["origin"] = fd.origin
    frames = (BagFrame(f.t_s, f.thermal, f.rgb, f.pose) for f in iter_frames(fd))
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    return write_bag(path, frames, **options)
