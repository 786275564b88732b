"""The small cross-frame state of the pipeline (paper: EMA and short ring buffers).

Everything that carries from one frame to the next lives here, and nothing else does: the EMA of
the threshold (in counts, so it survives the per-frame proxy rescaling), the EMA of the mask
logits, the carry-over memory of RGB edge offsets, the typical RGB–thermal offset used where RGB
gives no support, and the previous simplified polylines for the vertex EMA. When a camera pose is
given with each frame, the state is moved into the new frame by the ground-plane homography
between the two poses before it is used.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from .band import apply_homography, cyclic_shift
from .fuse import CarryMemory
from .register import Registration

__all__ = ["PipelineState", "blend_vertices"]


@dataclass
class PipelineState:
    """Mutable cross-frame state owned by one :class:`pipeline.Pipeline`."""

    threshold_counts: float | None = None
    weak_threshold_counts: float | None = None
    logits: np.ndarray | None = None
    hot_roi: tuple[int, int, int, int] | None = None  # (x0, y0, x1, y1) where logits may be hot
    carry: CarryMemory | None = None
    fallback_offset_px: float = 0.0
    registration: Registration | None = None  # residual thermal → RGB misregistration
    registration_search_px: float = 0.0  # how far the RGB edge may still be from its estimate
    registration_fits: int = 0  # frames that measured the registration
    polylines_px: list[np.ndarray] = field(default_factory=list)
    world_to_pixel: np.ndarray | None = None  # homography of the previous frame, when posed
    frames: int = 0
    last_thermal: np.ndarray | None = None  # the previous thermal frame (a repeat is frozen)

    def is_repeat(self, thermal_counts: np.ndarray) -> bool:
        """True when ``thermal_counts`` equals the previous frame bit for bit (an FFC freeze);
        otherwise it becomes the frame the next one is compared with."""
        last = self.last_thermal
        if (
            last is not None
            and last.shape == thermal_counts.shape
            and last.dtype == thermal_counts.dtype
            and np.array_equal(last, thermal_counts)
        ):
            return True
        self.last_thermal = np.array(thermal_counts, copy=True)
        return False

    def reset(self) -> None:
        """Forget everything (a new flight, or a jump the state cannot follow)."""
        self.threshold_counts = None
        self.weak_threshold_counts = None
        self.logits = None
        self.hot_roi = None
        self.carry = None
        self.fallback_offset_px = 0.0
        self.registration = None
        self.registration_search_px = 0.0
        self.registration_fits = 0
        self.polylines_px = []
        self.world_to_pixel = None
        self.frames = 0
        self.last_thermal = None

    def move_to(self, world_to_pixel: np.ndarray | None, shape: tuple[int, int]) -> None:
        """Re-express the state in the pixels of a frame with ground homography ``world_to_pixel``.

        With ``None`` (no pose) the camera is taken as still.
        """
        if self.logits is not None and self.logits.shape != shape:
            self.reset()
        previous = self.world_to_pixel
        self.world_to_pixel = world_to_pixel
        if previous is None or world_to_pixel is None:
            return
        prev_to_cur = world_to_pixel @ np.linalg.inv(previous)
        prev_to_cur = prev_to_cur / prev_to_cur[2, 2]
        if float(np.abs(prev_to_cur - np.eye(3)).max()) <= 1e-9:
            return
        h, w = shape
        if self.logits is not None:
            self.hot_roi = _warped_roi(self.hot_roi, prev_to_cur, w, h)
            # uncovered pixels get the neutral logit: the EMA then leaves the new decision alone
            self.logits = cv2.warpPerspective(
                self.logits,
                prev_to_cur,
                (w, h),
                flags=cv2.INTER_LINEAR,
                borderMode=cv2.BORDER_CONSTANT,
                borderValue=128,
            )
        if self.carry is not None:
            s = float(self.carry.cell_px)
            scale = np.diag([1.0 / s, 1.0 / s, 1.0])
            cell_h = scale @ prev_to_cur @ np.linalg.inv(scale)
            gh, gw = self.carry.offset_px.shape
            self.carry.offset_px = cv2.warpPerspective(
                self.carry.offset_px,
                cell_h,
                (gw, gh),
                flags=cv2.INTER_NEAREST,
                borderMode=cv2.BORDER_CONSTANT,
                borderValue=float("nan"),
            )
            self.carry.age = cv2.warpPerspective(
                self.carry.age,
                cell_h,
                (gw, gh),
                flags=cv2.INTER_NEAREST,
                borderMode=cv2.BORDER_CONSTANT,
                borderValue=255,
            )
        self.polylines_px = [apply_homography(prev_to_cur, p) for p in self.polylines_px]


def _warped_roi(roi, homography: np.ndarray, w: int, h: int):
    """Where logits hot inside ``roi`` (x0, y0, x1, y1) can be after the warp: its corners'
    bounding box, grown by 2 px for the interpolation; None stays None (nothing was hot)."""
    if roi is None:
        return None
    x0, y0, x1, y1 = roi
    corners = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=np.float64)
    q = apply_homography(homography, corners)
    if not np.isfinite(q).all():
        return (0, 0, w, h)
    qx0, qy0 = np.floor(q.min(axis=0)).astype(int) - 2
    qx1, qy1 = np.ceil(q.max(axis=0)).astype(int) + 2
    box = (max(0, qx0), max(0, qy0), min(w, qx1), min(h, qy1))
    return box if box[0] < box[2] and box[1] < box[3] else None


def blend_vertices(
    vertices: np.ndarray, previous: list[np.ndarray], *, alpha: float, gate_px: float
) -> np.ndarray:
    """Vertex EMA: pull each vertex towards the previous frame's boundary.

    Each vertex is matched to its nearest point on the previous closed polylines; within
    ``gate_px`` it moves to ``alpha·v + (1 − alpha)·nearest``, beyond it (the front moved, or a
    new fire) it stays.

    Parameters
    ----------
    vertices : ndarray, shape (K, 2)
    previous : list of ndarray, shape (K_i, 2)
    alpha : float
        Weight of the new position, in [0, 1].
    gate_px : float

    Returns
    -------
    ndarray of float64, shape (K, 2)
    """
    if not previous or alpha >= 1.0 or len(vertices) == 0:
        return vertices
    prev = [p for p in previous if len(p) >= 2]
    if not prev:
        return vertices
    a = np.concatenate(prev)
    b = np.concatenate([cyclic_shift(p, -1) for p in prev])
    dx, dy = b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]  # (S,)
    inv_len2 = 1.0 / np.maximum(dx * dx + dy * dy, 1e-12)
    rx = vertices[:, 0:1] - a[None, :, 0]  # (K, S)
    ry = vertices[:, 1:2] - a[None, :, 1]
    t = np.clip((rx * dx + ry * dy) * inv_len2, 0.0, 1.0)
    ex = rx - t * dx  # vertex minus its nearest point on each segment
    ey = ry - t * dy
    dist2 = ex * ex + ey * ey
    k = np.argmin(dist2, axis=1)
    rows = np.arange(len(vertices))
    near = dist2[rows, k] <= gate_px * gate_px
    out = vertices.copy()
    # nearest = vertex − (ex, ey); blending moves the vertex by (1 − α) of that residual
    out[near, 0] -= (1.0 - alpha) * ex[rows, k][near]
    out[near, 1] -= (1.0 - alpha) * ey[rows, k][near]
    return out
