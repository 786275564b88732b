"""Camera calibration of a thermal + RGB pair: what perception needs beside the images.

One parser for the keys ``frames.json`` carries at its top level and for a calibration file
(YAML or JSON) that goes with a ROS 2 bag (``emberline perceive BAG --calibration FILE``)::

    gsd_m: 0.175                 # thermal ground sample distance, m/px (or intrinsics + poses)
    thermal_intrinsics:          # optional; needed for world perimeters without gsd_m
      width_px: 640
      height_px: 512
      hfov_rad: 0.8727           # horizontal field of view, rad (or fx_px: focal length, px)
    thermal_to_rgb: [[1.333, 0, 213.3], [0, 1.333, 19.2], [0, 0, 1]]   # thermal px -> RGB px
    counts_to_kelvin: [0.02, 200.0]        # optional: K = gain * counts + offset
    origin: {lat_deg: 38.70, lon_deg: 27.91, alt_m: 240.0}   # optional, WGS84 of ENU (0, 0, 0)
    pose:                        # optional, how a bag's pose topic is read (see pipeline.ros_pose)
      convention: camera_optical # or body_flu (a vehicle pose, camera on a stabilised mount)
      mount_pitch_rad: -1.5708   # body_flu / NavSatFix: optical-axis elevation (-pi/2 nadir)
      mount_yaw_rad: 0.0         # body_flu: image top relative to the nose, rad CCW;
                                 # NavSatFix: the image top's heading, rad CCW from east

Every problem is a :class:`CalibrationError` whose message starts with the file (``where``)
and names the field: ``calib.yaml: thermal_to_rgb is singular (determinant 0)``.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "POSE_CONVENTIONS",
    "Calibration",
    "CalibrationError",
    "PoseMount",
    "load_calibration",
    "parse_calibration",
]

#: how a PoseStamped is read: the camera's optical frame (REP 103: x right, y down, z along
#: the optical axis) or a vehicle body frame (x forward, y left, z up) with the camera on a mount
POSE_CONVENTIONS = ("camera_optical", "body_flu")


class CalibrationError(ValueError):
    """A calibration is malformed; the message names the file and the field at fault."""


@dataclass(frozen=True)
class PoseMount:
    """How poses from a bag become camera poses (see :mod:`pipeline.ros_pose`)."""

    convention: str = "camera_optical"
    mount_pitch_rad: float = -math.pi / 2
    mount_yaw_rad: float = 0.0


@dataclass(frozen=True)
class Calibration:
    """What perception needs beside the images, parsed and checked."""

    #: thermal GSD, m/px; None when it comes from intrinsics and each frame's altitude
    gsd_m: float | None
    thermal_to_rgb: np.ndarray
    counts_to_kelvin: tuple[float, float] | None
    #: ``{"width_px", "height_px", "hfov_rad"}`` or None
    thermal_intrinsics: dict[str, float] | None
    #: WGS84 origin of the local ENU frame ``{"lat_deg", "lon_deg", "alt_m"}`` or None
    origin: dict[str, float] | None
    mount: PoseMount = PoseMount()


def number(value: Any, what: str) -> float:
    """``value`` as a finite float; else a :class:`CalibrationError` naming ``what``."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise CalibrationError(f"{what} must be a finite number, got {value!r}")
    return float(value)


def _homography(value: Any, what: str) -> np.ndarray:
    try:
        h = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise CalibrationError(f"{what} is not a 3x3 matrix of numbers") from exc
    if h.shape != (3, 3) or not np.isfinite(h).all():
        raise CalibrationError(f"{what} must be a finite 3x3 matrix, got shape {h.shape}")
    if abs(np.linalg.det(h)) < 1e-12:
        raise CalibrationError(f"{what} is singular (determinant 0): a bad homography")
    return h


def _intrinsics(value: Any, where: str) -> dict[str, float]:
    what = f"{where}: thermal_intrinsics"
    if not isinstance(value, dict) or not {"width_px", "height_px"} <= set(value):
        raise CalibrationError(f"{what} needs width_px, height_px and hfov_rad (or fx_px)")
    out = {k: number(value[k], f"{what}.{k}") for k in ("width_px", "height_px")}
    for k in ("width_px", "height_px"):
        if out[k] <= 0 or out[k] != int(out[k]):
            raise CalibrationError(f"{what}.{k} must be a positive whole number, got {out[k]:g}")
    if "hfov_rad" in value:
        hfov = number(value["hfov_rad"], f"{what}.hfov_rad")
    elif "fx_px" in value:
        fx = number(value["fx_px"], f"{what}.fx_px")
        if fx <= 0:
            raise CalibrationError(f"{what}.fx_px must be > 0, got {fx:g}")
        hfov = 2.0 * math.atan(out["width_px"] / (2.0 * fx))
    else:
        raise CalibrationError(f"{what} needs width_px, height_px and hfov_rad (or fx_px)")
    if not 0.0 < hfov < math.pi:
        raise CalibrationError(f"{what}.hfov_rad must be in (0, pi), got {hfov:g}")
    out["hfov_rad"] = hfov
    return out


def _origin(value: Any, where: str) -> dict[str, float] | None:
    if value is None:
        return None
    keys = ("lat_deg", "lon_deg", "alt_m")
    if not isinstance(value, dict) or not {"lat_deg", "lon_deg"} <= set(value):
        raise CalibrationError(f"{where}: origin needs lat_deg, lon_deg (and optionally alt_m)")
    out = {k: number(value.get(k, 0.0), f"{where}: origin.{k}") for k in keys}
    if not -90.0 <= out["lat_deg"] <= 90.0:
        raise CalibrationError(
            f"{where}: origin.lat_deg must be in [-90, 90], got {out['lat_deg']}"
        )
    if not -180.0 <= out["lon_deg"] <= 180.0:
        raise CalibrationError(
            f"{where}: origin.lon_deg must be in [-180, 180], got {out['lon_deg']}"
        )
    return out


def _mount(value: Any, where: str) -> PoseMount:
    if value is None:
        return PoseMount()
    if not isinstance(value, dict):
        raise CalibrationError(f"{where}: pose must be a mapping (convention, mount_pitch_rad)")
    unknown = set(value) - {"convention", "mount_pitch_rad", "mount_yaw_rad"}
    if unknown:
        raise CalibrationError(f"{where}: pose has unknown field(s) {', '.join(sorted(unknown))}")
    convention = value.get("convention", "camera_optical")
    if convention not in POSE_CONVENTIONS:
        raise CalibrationError(
            f"{where}: pose.convention must be one of {', '.join(POSE_CONVENTIONS)}, "
            f"got {convention!r}"
        )
    pitch = number(value.get("mount_pitch_rad", -math.pi / 2), f"{where}: pose.mount_pitch_rad")
    if not -math.pi / 2 - 1e-3 <= pitch < 0.0:  # -1.5708 (rounded -pi/2) is nadir too
        raise CalibrationError(
            f"{where}: pose.mount_pitch_rad must be in [-pi/2, 0) (looking down), got {pitch:g}"
        )
    pitch = max(pitch, -math.pi / 2)
    yaw = number(value.get("mount_yaw_rad", 0.0), f"{where}: pose.mount_yaw_rad")
    return PoseMount(convention, pitch, yaw)


def parse_calibration(meta: Any, where: str, *, require_gsd: bool = True) -> Calibration:
    """Check and parse a calibration mapping (``frames.json``'s top level or a calibration
    file); ``where`` starts every error message. Without ``require_gsd`` a calibration may give
    ``thermal_intrinsics`` instead of ``gsd_m`` (the GSD then follows each frame's altitude)."""
    if not isinstance(meta, dict):
        raise CalibrationError(f"{where}: the top level must be a mapping of fields")
    needed = ("gsd_m", "thermal_to_rgb") if require_gsd else ("thermal_to_rgb",)
    for key in needed:
        if key not in meta:
            raise CalibrationError(f"{where}: missing key {key!r}")
    gsd = None
    if meta.get("gsd_m") is not None:
        gsd = number(meta["gsd_m"], f"{where}: gsd_m")
        if gsd <= 0:
            raise CalibrationError(f"{where}: gsd_m must be > 0, got {gsd}")
    h = _homography(meta["thermal_to_rgb"], f"{where}: thermal_to_rgb")
    ck = meta.get("counts_to_kelvin")
    if ck is not None:
        if not isinstance(ck, list | tuple) or len(ck) != 2:
            raise CalibrationError(f"{where}: counts_to_kelvin must be [gain, offset]")
        ck = (
            number(ck[0], f"{where}: counts_to_kelvin gain"),
            number(ck[1], f"{where}: counts_to_kelvin offset"),
        )
    intr = meta.get("thermal_intrinsics")
    intr = None if intr is None else _intrinsics(intr, where)
    if gsd is None and intr is None:
        raise CalibrationError(
            f"{where}: needs gsd_m (thermal m/px) or thermal_intrinsics (with a pose topic)"
        )
    return Calibration(
        gsd, h, ck, intr, _origin(meta.get("origin"), where), _mount(meta.get("pose"), where)
    )


def load_calibration(path: str) -> Calibration:
    """Read a calibration file: YAML (``.yaml``/``.yml``) or JSON (anything else)."""
    where = os.path.basename(path) or path
    if not os.path.isfile(path):
        raise CalibrationError(f"{path}: calibration file not found")
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
    except (OSError, UnicodeDecodeError) as exc:
        raise CalibrationError(f"{where}: cannot read the calibration file ({exc})") from exc
    if path.lower().endswith((".yaml", ".yml")):
        import yaml

        try:
            meta = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            at = f" at line {mark.line + 1}" if mark is not None else ""
            raise CalibrationError(f"{where}: not valid YAML{at}") from exc
    else:
        try:
            meta = json.loads(text)
        except json.JSONDecodeError as exc:
            raise CalibrationError(f"{where}: not valid JSON ({exc})") from exc
    return parse_calibration(meta, where, require_gsd=False)
