"""The boundary band: resampled thermal contours, their normals, and images sampled across them.

The RGB band around the thermal boundary is not cut out as a rectangle: it is *resampled* into a
rectified strip whose columns run along the boundary (arc length, ``arc_step_px`` apart) and
whose rows run across it (signed offset along the outward normal, ``step_px`` apart, one RGB
pixel by default). Every pixel of the strip is inside the dilated band and nothing outside it is
ever read, so the RGB cost is O(N_b·width), the paper's O(N_b) boundary complexity, independent
of the frame size. The same strips, sampled from the raw thermal counts, give the sub-pixel
thermal boundary (:func:`steepest_fall`).
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = [
    "apply_homography",
    "band_offsets",
    "border_mask",
    "cyclic_shift",
    "outward_normals",
    "resample_closed",
    "sample_strip",
    "steepest_fall",
    "strip_maps",
]


def cyclic_shift(a: np.ndarray, k: int) -> np.ndarray:
    """``np.roll(a, k, axis=0)`` without its per-call overhead (hot-path helper)."""
    n = len(a)
    if n == 0:
        return a.copy()
    k %= n
    if k == 0:
        return a.copy()
    return np.concatenate((a[-k:], a[:-k]))


def resample_closed(points: np.ndarray, *, step_px: float, smooth: int = 0) -> np.ndarray:
    """Uniform arc-length resampling of a closed polyline, optionally box-smoothed first.

    Parameters
    ----------
    points : ndarray, shape (N, 2)
        Vertices (x, y) of a closed polyline (the last vertex joins the first).
    step_px : float
        Spacing of the output samples along the curve.
    smooth : int
        Half-width (in input vertices) of a circular moving average applied before resampling;
        0 keeps the input (use 1–2 to remove the staircase of pixel contours).

    Returns
    -------
    ndarray of float64, shape (M, 2), M >= 3 for a non-degenerate input (else the input)
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(pts) < 3:
        return pts.copy()
    if smooth > 0 and len(pts) > 2 * smooth + 1:
        k = 2 * smooth + 1
        ext = np.concatenate([pts[-smooth:], pts, pts[:smooth]])
        kernel = np.full(k, 1.0 / k)
        pts = np.stack(
            [np.convolve(ext[:, 0], kernel, "valid"), np.convolve(ext[:, 1], kernel, "valid")], 1
        )
    closed = np.concatenate([pts, pts[:1]])
    seg = np.hypot(np.diff(closed[:, 0]), np.diff(closed[:, 1]))
    s = np.concatenate([[0.0], np.cumsum(seg)])
    length = s[-1]
    if length <= 0:
        return pts[:1].copy()
    n = max(3, round(length / step_px))
    t = np.arange(n) * (length / n)
    return np.stack([np.interp(t, s, closed[:, 0]), np.interp(t, s, closed[:, 1])], axis=1)


def outward_normals(points: np.ndarray) -> np.ndarray:
    """Unit outward normals of a closed polyline (central differences; orientation-agnostic).

    Returns
    -------
    ndarray of float64, shape (N, 2)
    """
    pts = np.asarray(points, dtype=np.float64)
    tangent = cyclic_shift(pts, -1) - cyclic_shift(pts, 1)
    norm = np.maximum(np.hypot(tangent[:, 0], tangent[:, 1]), 1e-12)
    tangent /= norm[:, None]
    x, y = pts[:, 0], pts[:, 1]
    signed_area = 0.5 * float(np.sum(x * cyclic_shift(y, -1) - cyclic_shift(x, -1) * y))
    # for a polygon positively oriented in the (x, y) number plane, (ty, -tx) points outwards
    sign = 1.0 if signed_area >= 0 else -1.0
    return sign * np.stack([tangent[:, 1], -tangent[:, 0]], axis=1)


def border_mask(
    points: np.ndarray, shape: tuple[int, int], *, margin_px: float = 0.5
) -> np.ndarray:
    """True for samples on the image border (within ``margin_px`` of the outer pixel centres)."""
    h, w = shape[:2]
    x, y = points[:, 0], points[:, 1]
    return (x <= margin_px) | (y <= margin_px) | (x >= w - 1 - margin_px) | (y >= h - 1 - margin_px)


def band_offsets(*, half_width_px: float, step_px: float) -> np.ndarray:
    """Signed offsets across the band, ``-half_width..+half_width`` by ``step_px`` (float32)."""
    n = int(np.floor(half_width_px / step_px + 1e-9))
    return (np.arange(-n, n + 1, dtype=np.float32) * np.float32(step_px)).astype(np.float32)


def apply_homography(h: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Apply a 3×3 homography to points (N, 2) → (N, 2) float64."""
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    w = h[2, 0] * xy[:, 0] + h[2, 1] * xy[:, 1] + h[2, 2]
    return np.stack(
        [
            (h[0, 0] * xy[:, 0] + h[0, 1] * xy[:, 1] + h[0, 2]) / w,
            (h[1, 0] * xy[:, 0] + h[1, 1] * xy[:, 1] + h[1, 2]) / w,
        ],
        axis=1,
    )


def strip_maps(
    points: np.ndarray,
    normals: np.ndarray,
    offsets: np.ndarray,
    *,
    homography: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Sampling maps of the band: ``map[j, i] = point_i + offset_j·normal_i`` (optionally → RGB).

    Parameters
    ----------
    points, normals : ndarray, shape (N, 2)
    offsets : ndarray, shape (M,)
    homography : ndarray (3, 3) or None
        Maps thermal pixels into the sampled image (thermal → RGB). Each normal line is mapped
        through its two end points and interpolated between them: a homography maps a line to a
        line, and over a few pixels its foreshortening along the line is negligible.

    Returns
    -------
    map_x, map_y : ndarray of float32, shape (M, N)
        For ``cv2.remap``.
    """
    a = points + offsets[0] * normals
    b = points + offsets[-1] * normals
    if homography is not None:
        a = apply_homography(homography, a)
        b = apply_homography(homography, b)
    span = offsets[-1] - offsets[0]
    frac = ((offsets - offsets[0]) / span if span > 0 else np.zeros_like(offsets))[:, None]
    frac = frac.astype(np.float32)
    a32 = a.astype(np.float32)
    d32 = (b - a).astype(np.float32)
    map_x = a32[None, :, 0] + frac * d32[None, :, 0]
    map_y = a32[None, :, 1] + frac * d32[None, :, 1]
    return map_x, map_y


def sample_strip(image: np.ndarray, map_x: np.ndarray, map_y: np.ndarray) -> np.ndarray:
    """Bilinear samples of ``image`` at the strip maps (replicated border); dtype of ``image``."""
    return cv2.remap(image, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


def steepest_fall(
    strip: np.ndarray, offsets: np.ndarray, *, min_fall: float = 0.0, outer_frac: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """Sub-sample offset of each column's steepest inside → outside fall, and its steepness.

    A step blurred by a symmetric PSF falls fastest exactly at the step, whatever lies either
    side of it: a smooth hot-gas halo or heated ground beyond the fire edge adds a long, gentle
    tail outside, which moves a threshold or half-maximum crossing outwards but hardly moves
    the steepest point. The slope is the central difference along the column; the peak is
    refined by a parabola through its neighbours.

    Parameters
    ----------
    strip : ndarray, shape (M, N), M >= 3
        Profiles along the outward normals (row j ↔ ``offsets[j]``, evenly spaced, increasing).
    offsets : ndarray, shape (M,)
    min_fall : float
        Columns whose steepest fall is below this (value units per offset unit) have no edge.
    outer_frac : float
        The outermost local peak of the fall that reaches this fraction of the column's
        steepest is taken (1 = the steepest itself): the perimeter is the fire's *outer* edge,
        and a hotter patch further inside does not move it.

    Returns
    -------
    offset : ndarray of float64, shape (N,) — NaN where no fall reaches ``min_fall``
    fall : ndarray of float64, shape (N,) — the steepest fall per unit offset (>= 0)
    """
    v = np.asarray(strip, dtype=np.float32)
    m = v.shape[0]
    if m < 3:
        raise ValueError(f"steepest_fall: need at least 3 rows, got {m}")
    step = float(offsets[1] - offsets[0])
    fall = (v[:-2] - v[2:]) * np.float32(0.5 / step)  # (M-2, N), row k ↔ offsets[k + 1]
    cols = np.arange(v.shape[1])
    k = np.argmax(fall, axis=0)
    if outer_frac < 1.0:
        peak = np.ones(fall.shape, dtype=bool)
        peak[1:] &= fall[1:] >= fall[:-1]
        peak[:-1] &= fall[:-1] > fall[1:]
        peak &= fall >= np.float32(outer_frac) * fall[k, cols]
        last = fall.shape[0] - 1 - np.argmax(peak[::-1], axis=0)
        k = np.where(peak[last, cols], last, k)
    best = fall[k, cols]
    kk = np.clip(k, 1, m - 4)
    a, b, c = fall[kk - 1, cols], fall[kk, cols], fall[kk + 1, cols]
    denom = a - 2.0 * b + c
    with np.errstate(divide="ignore", invalid="ignore"):
        delta = np.where(denom < -1e-9, 0.5 * (a - c) / denom, 0.0)
    delta = np.where(kk == k, np.clip(delta, -0.5, 0.5), 0.0)
    out = offsets[1:-1][k] + delta * step
    found = best > max(float(min_fall), 0.0)
    return np.where(found, out, np.nan).astype(np.float64), np.maximum(best, 0).astype(np.float64)
