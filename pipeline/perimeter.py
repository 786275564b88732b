"""The pipeline's output record and its input checks."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Perimeter", "PipelineInputError", "check_frame"]


class PipelineInputError(ValueError):
    """A frame handed to the pipeline is unusable; the message says what and where."""


@dataclass(frozen=True)
class Perimeter:
    """Fire perimeter of one frame.

    Attributes
    ----------
    polylines_px : tuple of ndarray (N, 2) float64
        Vertices in thermal pixels (x right, y down, pixel centres at integers). A fire region
        cut by the image border is a closed polygon that runs along the border.
    closed : tuple of bool
        One per polyline.
    polylines_m : tuple of ndarray (N, 2) float64, or None
        The same vertices on the ground in world ENU metres, when intrinsics and pose are given.
    confidence : float
        0..1; lower where the boundary falls back on the thermal mask alone.
    gsd_m : float
        Thermal ground sample distance used (metres per pixel).
    t_s : float
        Frame time in seconds.
    stage_ms : dict of str to float
        Time spent per stage (diagnostics).
    diagnostics : dict of str to float
        What fusion measured on this frame: ``rgb_support`` (share of boundary samples an RGB
        edge supports), ``registration_x_px``/``_y_px``/``_rot_deg`` (the estimated residual
        thermal → RGB misregistration, thermal px and degrees), ``registration_residual_px``
        (spread of the RGB edges about that model) and ``thermal_rgb_offset_px`` (how far the
        RGB edge typically lies outside the thermal boundary). Empty for the baselines.
    repeated : bool
        True when the thermal frame is bit for bit the previous one: a flat-field correction
        (FFC) holds the camera's last image for about a second, and sensor noise makes two real
        frames never equal. A repeat is no new observation, and georeferencing it with the
        current pose would move the old perimeter by the flight since the freeze began: a
        repeat returns the last observed frame's perimeter (its polylines, confidence and
        ``t_s``) with this flag set.
    """

    polylines_px: tuple[np.ndarray, ...]
    closed: tuple[bool, ...]
    polylines_m: tuple[np.ndarray, ...] | None
    confidence: float
    gsd_m: float
    t_s: float
    stage_ms: dict[str, float] = field(default_factory=dict)
    diagnostics: dict[str, float] = field(default_factory=dict)
    repeated: bool = False

    @property
    def vertex_count(self) -> int:
        """Total vertices over all polylines."""
        return int(sum(len(p) for p in self.polylines_px))

    @property
    def empty(self) -> bool:
        """True when no fire was found."""
        return not self.polylines_px


def check_frame(
    thermal_counts: np.ndarray, rgb: np.ndarray | None, thermal_to_rgb: np.ndarray | None
) -> None:
    """Raise :class:`PipelineInputError` unless the frame pair is usable.

    Checks: thermal is a non-empty 2-D uint8/uint16 array; RGB (if given) a non-empty (H, W, 3)
    uint8 array; the homography (if given) a finite 3×3 matrix that maps the whole thermal frame
    in front of the RGB camera (no point at infinity) and its centre inside the RGB image.
    """
    t = thermal_counts
    if not isinstance(t, np.ndarray) or t.ndim != 2 or t.size == 0:
        shape = getattr(t, "shape", None)
        raise PipelineInputError(f"thermal frame must be a non-empty 2-D array, got shape {shape}")
    if t.dtype not in (np.uint16, np.uint8):
        raise PipelineInputError(f"thermal frame must be uint16 or uint8, got {t.dtype}")
    if rgb is None:
        return
    if not isinstance(rgb, np.ndarray) or rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.size == 0:
        shape = getattr(rgb, "shape", None)
        raise PipelineInputError(f"RGB frame must be a non-empty (H, W, 3) array, got {shape}")
    if rgb.dtype != np.uint8:
        raise PipelineInputError(f"RGB frame must be uint8, got {rgb.dtype}")
    if thermal_to_rgb is None:
        raise PipelineInputError("thermal_to_rgb homography is required with an RGB frame")
    h = np.asarray(thermal_to_rgb, dtype=np.float64)
    if h.shape != (3, 3) or not np.isfinite(h).all():
        raise PipelineInputError(f"thermal_to_rgb must be a finite 3x3 matrix, got {h.shape}")
    if abs(np.linalg.det(h)) < 1e-12:
        raise PipelineInputError("thermal_to_rgb homography is singular")
    th, tw = t.shape
    corners = np.array([[0, 0, 1], [tw - 1, 0, 1], [tw - 1, th - 1, 1], [0, th - 1, 1]], float)
    w = corners @ h[2]
    if not (np.all(w > 0) or np.all(w < 0)):
        raise PipelineInputError("thermal_to_rgb maps part of the thermal frame to infinity")
    centre = h @ np.array([(tw - 1) / 2, (th - 1) / 2, 1.0])
    cx, cy = centre[:2] / centre[2]
    rh, rw = rgb.shape[:2]
    if not (-0.5 <= cx <= rw - 0.5 and -0.5 <= cy <= rh - 0.5):
        raise PipelineInputError(
            f"thermal_to_rgb maps the thermal centre to ({cx:.1f}, {cy:.1f}), outside the "
            f"{rw}x{rh} RGB frame"
        )
