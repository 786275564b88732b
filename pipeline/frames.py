"""Recorded frame directories: reading ``frames.json`` and its images, writing the results.

Format (shared with ``emberline sim frames``)::

    DIR/frames.json = {
      "gsd_m": <thermal GSD, m/px>,
      "thermal_to_rgb": [[...], [...], [...]],      # 3×3, thermal px → RGB px
      "counts_to_kelvin": [gain, offset],            # optional, K = gain·counts + offset
      "thermal_intrinsics": {"width_px", "height_px", "hfov_rad"},   # optional
      "origin": {"lat_deg", "lon_deg", "alt_m"},     # optional, WGS84 origin of the ENU frame
      "frames": [{"t_s": <s>, "thermal": <file>, "rgb": <file>,
                  "pose": {"x_m", "y_m", "alt_m", "yaw_rad", "pitch_rad"}}, ...]   # pose optional
    }

Poses are in a local ENU frame (x east, y north, metres; altitude above the ground plane);
``origin`` places that frame's origin on the WGS84 ellipsoid (``alt_m`` = ellipsoidal height of
the ground plane) so that world perimeters can be written as GeoJSON longitude/latitude.

Image paths are relative to DIR and must stay inside it. Thermal images are 16- or 8-bit
single-channel PNG/TIFF; RGB images PNG/JPEG. Every problem is reported as a
:class:`FrameDirError` whose message starts with the file at fault relative to DIR
(``frames.json: frame 3 (t_s=0.33): thermal file 'x.png' not found``).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from .calibration import CalibrationError, number, parse_calibration
from .image_decode import ImageDecodeError, check_sizes, thermal_plane

__all__ = [
    "FrameDir",
    "FrameDirError",
    "FrameEntry",
    "dir_calibration",
    "iter_frames",
    "load_frame_dir",
    "read_frame",
]


class FrameDirError(ValueError):
    """A frame directory is malformed; the message names the file or frame at fault."""


@dataclass(frozen=True)
class FrameEntry:
    """One frame of a recorded sequence (``*_path`` absolute, ``*_file`` as in frames.json)."""

    index: int
    t_s: float
    thermal_path: str
    rgb_path: str
    pose: dict[str, float] | None
    thermal_file: str = ""
    rgb_file: str = ""

    @property
    def name(self) -> str:
        """How error messages refer to this frame."""
        return f"frames.json: frame {self.index} (t_s={self.t_s:g})"


@dataclass(frozen=True)
class FrameDir:
    """The parsed ``frames.json`` of a recorded sequence."""

    root: str
    gsd_m: float
    thermal_to_rgb: np.ndarray
    counts_to_kelvin: tuple[float, float] | None
    thermal_intrinsics: dict[str, float] | None
    frames: tuple[FrameEntry, ...]
    #: WGS84 origin of the local ENU frame ``{"lat_deg", "lon_deg", "alt_m"}``, or None
    origin: dict[str, float] | None = None


def _number(value: Any, what: str) -> float:
    try:
        return number(value, what)
    except CalibrationError as exc:
        raise FrameDirError(str(exc)) from None


def load_frame_dir(root: str) -> FrameDir:
    """Parse ``root/frames.json`` (checks structure and numbers; images are read later)."""
    path = os.path.join(root, "frames.json")
    if not os.path.isdir(root):
        raise FrameDirError(f"{root}: not a directory")
    if not os.path.isfile(path):
        raise FrameDirError(f"frames.json: not found in {root} (a frame directory needs it)")
    try:
        with open(path, encoding="utf-8") as fh:
            meta = json.load(fh)
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise FrameDirError(f"frames.json: not valid JSON ({exc})") from exc
    if not isinstance(meta, dict):
        raise FrameDirError("frames.json: the top level must be an object")
    if "frames" not in meta:
        raise FrameDirError("frames.json: missing key 'frames'")
    try:
        cal = parse_calibration(meta, "frames.json")
    except CalibrationError as exc:
        raise FrameDirError(str(exc)) from exc
    frames = meta["frames"]
    if not isinstance(frames, list):
        raise FrameDirError("frames.json: 'frames' must be a list")
    entries = []
    for i, fr in enumerate(frames):
        if not isinstance(fr, dict):
            raise FrameDirError(f"frames.json: frame {i}: must be an object")
        for key in ("t_s", "thermal", "rgb"):
            if key not in fr:
                raise FrameDirError(f"frames.json: frame {i}: missing key {key!r}")
        t_s = _number(fr["t_s"], f"frames.json: frame {i}: t_s")
        name = f"frames.json: frame {i} (t_s={t_s:g})"
        paths = {key: _inside(root, fr[key], f"{name}: {key}") for key in ("thermal", "rgb")}
        pose = fr.get("pose")
        if pose is not None:
            pose = _pose(pose, name)
        entries.append(
            FrameEntry(i, t_s, paths["thermal"], paths["rgb"], pose, fr["thermal"], fr["rgb"])
        )
    return FrameDir(
        root,
        cal.gsd_m,
        cal.thermal_to_rgb,
        cal.counts_to_kelvin,
        cal.thermal_intrinsics,
        tuple(entries),
        cal.origin,
    )


def _inside(root: str, rel: Any, what: str) -> str:
    """Absolute path of ``rel`` under ``root``; a path leaving the directory is an error."""
    if not isinstance(rel, str) or not rel:
        raise FrameDirError(f"{what} must be a file name, got {rel!r}")
    base = os.path.realpath(root)
    path = os.path.realpath(os.path.join(base, rel))
    if os.path.isabs(rel) or os.path.commonpath([base, path]) != base:
        raise FrameDirError(f"{what} file {rel!r} is outside the frame directory")
    return path


def _pose(pose: Any, name: str) -> dict[str, float]:
    if not isinstance(pose, dict):
        raise FrameDirError(f"{name}: pose must be an object")
    out = {}
    alt_key = "alt_m" if "alt_m" in pose else "z_m"
    for key, default in (
        ("x_m", None),
        ("y_m", None),
        (alt_key, None),
        ("yaw_rad", 0.0),
        ("pitch_rad", -math.pi / 2),
    ):
        if key not in pose and default is None:
            raise FrameDirError(f"{name}: pose is missing {key!r}")
        out["alt_m" if key == alt_key else key] = _number(pose.get(key, default), f"{name}: {key}")
    if out["alt_m"] <= 0:
        raise FrameDirError(f"{name}: pose alt_m must be > 0")
    return out


def _read_image(path: str, what: str, name: str, *, thermal: bool, rel: str = "") -> np.ndarray:
    import cv2

    shown = rel or os.path.basename(path)

    if not os.path.isfile(path):
        raise FrameDirError(f"{name}: {what} file {shown!r} not found")
    if os.path.getsize(path) == 0:
        raise FrameDirError(f"{name}: {what} file {shown!r} is empty")
    flags = cv2.IMREAD_UNCHANGED if thermal else cv2.IMREAD_COLOR
    img = cv2.imread(path, flags)
    if img is None or img.size == 0:
        raise FrameDirError(f"{name}: {what} file {shown!r} is empty or not a readable image")
    if thermal:
        try:
            img = thermal_plane(img, f"thermal file {shown!r}")
        except ImageDecodeError as exc:
            raise FrameDirError(f"{name}: {exc}") from None
    return np.ascontiguousarray(img)


def read_frame(
    entry: FrameEntry, *, expect_thermal: tuple[int, int] | None, expect_rgb: tuple[int, int] | None
) -> tuple[np.ndarray, np.ndarray]:
    """Read one frame's images; sizes must match the first frame's (when given)."""
    t = _read_image(entry.thermal_path, "thermal", entry.name, thermal=True, rel=entry.thermal_file)
    rgb = _read_image(entry.rgb_path, "RGB", entry.name, thermal=False, rel=entry.rgb_file)
    try:
        check_sizes(t, rgb, expect_thermal, expect_rgb)
    except ImageDecodeError as exc:
        raise FrameDirError(f"{entry.name}: {exc}") from None
    return t, rgb


def dir_calibration(fd: FrameDir):
    """The directory's calibration as a :class:`pipeline.calibration.Calibration`."""
    from .calibration import Calibration

    return Calibration(
        fd.gsd_m, fd.thermal_to_rgb, fd.counts_to_kelvin, fd.thermal_intrinsics, fd.origin
    )


def iter_frames(fd: FrameDir):
    """The directory's frames, read in turn, as :class:`pipeline.perceive.SourceFrame`."""
    from .perceive import SourceFrame

    shapes: tuple = (None, None)
    for entry in fd.frames:
        thermal, rgb = read_frame(entry, expect_thermal=shapes[0], expect_rgb=shapes[1])
        shapes = (thermal.shape[:2], rgb.shape[:2])
        yield SourceFrame(entry.t_s, entry.name, thermal, rgb, entry.pose)
