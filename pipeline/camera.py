"""Pinhole camera over a flat ground plane: GSD, footprint and pixel <-> world mapping.

Conventions (shared by ``sim``, ``pipeline`` and ``agents``):

- World frame: local ENU metres, ground plane ``z = 0``; yaw counter-clockwise from east.
- Camera pose: ``(x_m, y_m)`` of the optical centre, ``alt_m`` above ground, ``yaw_rad`` the
  heading of the image "up" direction, ``pitch_rad`` the optical axis elevation
  (``-pi/2`` = nadir, ``0`` = horizontal towards ``yaw``).
- Pixels: x to the right, y down, pixel centres at integer coordinates, so the image spans
  ``[-0.5, width - 0.5] x [-0.5, height - 0.5]`` and the principal point is the image centre
  ``((width - 1) / 2, (height - 1) / 2)``. Pixels are square.

With a nadir camera at yaw ``psi`` the image top points along ``(cos psi, sin psi)`` and the
image right along ``(sin psi, -cos psi)``: yaw ``pi/2`` gives a north-up, east-right view.

The ground-to-image map is the plane homography ``H = K R^T [e1 e2 -C]``: ``K`` the intrinsic
matrix, ``R`` the camera-to-world rotation (columns: image right, image down, optical axis in
world coordinates) and ``C`` the optical centre.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "BOSON_640",
    "RGB_1280",
    "CameraError",
    "CameraIntrinsics",
    "CameraPose",
    "camera_rotation",
    "footprint_m",
    "gsd_m",
    "homography_world_to_pixel",
    "intrinsic_matrix",
    "pixel_to_world",
    "world_to_pixel",
]


class CameraError(ValueError):
    """A camera model was given impossible parameters, or a query has no ground answer."""


@dataclass(frozen=True)
class CameraIntrinsics:
    """Ideal pinhole intrinsics with square pixels and a centred principal point.

    Parameters
    ----------
    width_px, height_px : int
        Image size in pixels (both > 0).
    hfov_rad : float
        Horizontal field of view in radians, in (0, pi).
    """

    width_px: int
    height_px: int
    hfov_rad: float
    focal_px: float = field(init=False, repr=False)
    vfov_rad: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if int(self.width_px) != self.width_px or self.width_px <= 0:
            raise CameraError(
                f"CameraIntrinsics.width_px must be a positive int, got {self.width_px!r}"
            )
        if int(self.height_px) != self.height_px or self.height_px <= 0:
            raise CameraError(
                f"CameraIntrinsics.height_px must be a positive int, got {self.height_px!r}"
            )
        if not (0.0 < float(self.hfov_rad) < math.pi):
            raise CameraError(
                f"CameraIntrinsics.hfov_rad must be in (0, pi), got {self.hfov_rad!r}"
            )
        focal = 0.5 * self.width_px / math.tan(0.5 * self.hfov_rad)
        object.__setattr__(self, "focal_px", focal)
        object.__setattr__(self, "vfov_rad", 2.0 * math.atan(0.5 * self.height_px / focal))

    @property
    def shape(self) -> tuple[int, int]:
        """``(height_px, width_px)``, the numpy shape of one image plane."""
        return (self.height_px, self.width_px)

    @property
    def cx_px(self) -> float:
        """Principal point x (image centre, pixel-centre convention)."""
        return 0.5 * (self.width_px - 1)

    @property
    def cy_px(self) -> float:
        """Principal point y (image centre, pixel-centre convention)."""
        return 0.5 * (self.height_px - 1)


#: FLIR Boson 640 with the 50 degree lens.
BOSON_640 = CameraIntrinsics(width_px=640, height_px=512, hfov_rad=math.radians(50.0))

#: Default RGB camera, boresighted with the thermal one. 70 degrees HFOV makes its
#: vertical field (about 43 degrees) exceed the Boson's (about 41 degrees), so the RGB
#: footprint covers the thermal footprint.
RGB_1280 = CameraIntrinsics(width_px=1280, height_px=720, hfov_rad=math.radians(70.0))


@dataclass(frozen=True)
class CameraPose:
    """Camera pose in the world ENU frame.

    Parameters
    ----------
    x_m, y_m : float
        Optical centre, east and north metres.
    alt_m : float
        Height above the ground plane in metres (> 0).
    yaw_rad : float
        Heading of the image top, counter-clockwise from east.
    pitch_rad : float
        Optical-axis elevation; ``-pi/2`` (default) is nadir.
    """

    x_m: float
    y_m: float
    alt_m: float
    yaw_rad: float = 0.0
    pitch_rad: float = -math.pi / 2


def gsd_m(intrinsics: CameraIntrinsics, alt_m: float) -> float:
    """Nadir ground sample distance ``2 h tan(HFOV/2) / width`` in metres per pixel."""
    return 2.0 * float(alt_m) * math.tan(0.5 * intrinsics.hfov_rad) / intrinsics.width_px


def intrinsic_matrix(intrinsics: CameraIntrinsics) -> np.ndarray:
    """The 3x3 float64 intrinsic matrix ``K``."""
    f = intrinsics.focal_px
    return np.array(
        [[f, 0.0, intrinsics.cx_px], [0.0, f, intrinsics.cy_px], [0.0, 0.0, 1.0]], dtype=np.float64
    )


def camera_rotation(pose: CameraPose) -> np.ndarray:
    """Camera-to-world rotation, 3x3 float64; columns are image right, image down, optical axis."""
    cy, sy = math.cos(pose.yaw_rad), math.sin(pose.yaw_rad)
    cp, sp = math.cos(pose.pitch_rad), math.sin(pose.pitch_rad)
    axis = np.array([cp * cy, cp * sy, sp])
    right = np.array([sy, -cy, 0.0])
    down = np.cross(axis, right)
    return np.column_stack([right, down, axis])


def _check_pose(pose: CameraPose) -> None:
    if not (float(pose.alt_m) > 0.0):
        raise CameraError(f"CameraPose.alt_m must be > 0 m above ground, got {pose.alt_m!r}")


def homography_world_to_pixel(intrinsics: CameraIntrinsics, pose: CameraPose) -> np.ndarray:
    """3x3 float64 homography mapping ground ``(x_m, y_m, 1)`` to pixel ``(u, v, 1)`` (up to scale).

    Scaled so that the third homogeneous coordinate is the point's depth along the optical axis
    divided by the depth of the ground point below the camera: positive exactly for points in
    front of the camera. Use with ``cv2.warpPerspective``.
    """
    _check_pose(pose)
    r_cw = camera_rotation(pose).T
    centre = np.array([pose.x_m, pose.y_m, pose.alt_m], dtype=np.float64)
    h = intrinsic_matrix(intrinsics) @ np.column_stack([r_cw[:, 0], r_cw[:, 1], -r_cw @ centre])
    below = h @ np.array([pose.x_m, pose.y_m, 1.0])
    if abs(below[2]) > 1e-12:
        h = h / abs(below[2])
    return h


def _as_points(a: np.ndarray, name: str) -> np.ndarray:
    pts = np.asarray(a, dtype=np.float64)
    if pts.ndim == 1 and pts.shape[0] == 2:
        pts = pts[None, :]
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise CameraError(f"{name} must be an (N, 2) array, got shape {pts.shape}")
    return pts


def world_to_pixel(intrinsics: CameraIntrinsics, pose: CameraPose, xy_m: np.ndarray) -> np.ndarray:
    """Project ground points to pixels.

    Parameters
    ----------
    xy_m : ndarray, (N, 2) float64
        Ground points in world metres.

    Returns
    -------
    ndarray, (N, 2) float64
        Pixel coordinates ``(u, v)``; NaN for points behind the camera.
    """
    pts = _as_points(xy_m, "xy_m")
    h = homography_world_to_pixel(intrinsics, pose)
    hom = np.column_stack([pts, np.ones(len(pts))]) @ h.T
    w = hom[:, 2:3]
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = hom[:, :2] / w
    uv[w[:, 0] <= 0.0] = np.nan  # behind the camera (w is a positive multiple of depth)
    return uv


def pixel_to_world(intrinsics: CameraIntrinsics, pose: CameraPose, uv_px: np.ndarray) -> np.ndarray:
    """Intersect pixel rays with the ground plane.

    Parameters
    ----------
    uv_px : ndarray, (N, 2) float64
        Pixel coordinates (x right, y down, centres at integers).

    Returns
    -------
    ndarray, (N, 2) float64
        Ground points in world metres; NaN where the ray does not reach the ground.
    """
    _check_pose(pose)
    pts = _as_points(uv_px, "uv_px")
    f = intrinsics.focal_px
    rays_c = np.column_stack(
        [(pts[:, 0] - intrinsics.cx_px) / f, (pts[:, 1] - intrinsics.cy_px) / f, np.ones(len(pts))]
    )
    rays_w = rays_c @ camera_rotation(pose).T
    dz = rays_w[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        s = -pose.alt_m / dz
    out = np.column_stack([pose.x_m + s * rays_w[:, 0], pose.y_m + s * rays_w[:, 1]])
    out[~(dz < 0.0)] = np.nan
    return out


def footprint_m(intrinsics: CameraIntrinsics, pose: CameraPose) -> np.ndarray:
    """Ground polygon of the image's outer corners, (4, 2) float64 metres.

    Order: top-left, top-right, bottom-right, bottom-left of the image. Raises
    :class:`CameraError` when a corner ray misses the ground (camera sees the horizon).
    """
    w, h = intrinsics.width_px, intrinsics.height_px
    corners = np.array([[-0.5, -0.5], [w - 0.5, -0.5], [w - 0.5, h - 0.5], [-0.5, h - 0.5]])
    poly = pixel_to_world(intrinsics, pose, corners)
    if np.isnan(poly).any():
        raise CameraError(
            f"footprint_m: the image corners at pitch {pose.pitch_rad:.3f} rad reach above the "
            "horizon; the footprint is unbounded"
        )
    return poly
