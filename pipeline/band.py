"""The boundary band: resampled thermal contours, their normals, and images sampled across them.

The RGB band around the thermal boundary is not cut out as a rectangle: it is *resampled* into a
rectified strip whose columns run along the boundary (arc length, ``arc_step_px`` apart) and
whose rows run across it (signed offset along the outward normal, ``step_px`` apart, one RGB
pixel by default). Every pixel of the strip is inside the dilated band and nothing outside it is
ever read, so the RGB cost is O(N_b·width), the paper's O(N_b) boundary complexity, independent
of the frame size. The same strips, sampled from the raw thermal counts, give the sub-pixel
thermal boundary (:func:`half_max_crossing`).
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = [
    "apply_homography",
    "band_offsets",
    "border_mask",
    "cyclic_shift",
    "half_max_crossing",
    "outward_normals",
    "resample_closed",
    "sample_strip",
    "strip_maps",
    "threshold_crossing",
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


def threshold_crossing(strip: np.ndarray, offsets: np.ndarray, *, level: float) -> np.ndarray:
    """Sub-sample offset where each column of a strip falls through ``level``, nearest 0.

    Parameters
    ----------
    strip : ndarray, shape (M, N)
        Values along each normal (row j ↔ ``offsets[j]``, inside → outside).
    offsets : ndarray, shape (M,)
    level : float

    Returns
    -------
    ndarray of float64, shape (N,)
        Offset of the inside→outside crossing nearest offset 0 (linear interpolation between
        samples); NaN where the column never crosses.
    """
    v = strip.astype(np.float32)
    above = v >= level
    falls = above[:-1] & ~above[1:]  # (M-1, N): crossing between rows j and j+1
    mid = 0.5 * (offsets[:-1] + offsets[1:])
    cost = np.where(falls, np.abs(mid)[:, None], np.inf)
    j = np.argmin(cost, axis=0)
    cols = np.arange(v.shape[1])
    found = np.isfinite(cost[j, cols])
    v0 = v[j, cols]
    v1 = v[j + 1, cols]
    with np.errstate(divide="ignore", invalid="ignore"):
        frac = np.clip((v0 - level) / (v0 - v1), 0.0, 1.0)
    out = offsets[j] + frac * (offsets[j + 1] - offsets[j])
    return np.where(found, out, np.nan).astype(np.float64)


def half_max_crossing(strip: np.ndarray, offsets: np.ndarray, *, floor: float) -> np.ndarray:
    """Sub-sample offset of each column's half-maximum crossing (a blurred step's true edge).

    For a step blurred by a symmetric PSF the edge is where the profile passes halfway between
    its inside and outside levels, wherever the global threshold happens to sit: a very hot
    front is placed there rather than out in its hot-gas halo. Inside is the highest sample at
    offsets <= 0, outside the lowest at offsets > 0; the level is never below ``floor`` (the
    mask threshold), so a faint edge falls back on the threshold crossing.

    Parameters
    ----------
    strip : ndarray, shape (M, N)
        Profiles along the outward normals (row j ↔ ``offsets[j]``, increasing).
    offsets : ndarray, shape (M,)
    floor : float

    Returns
    -------
    ndarray of float64, shape (N,) (NaN where the profile never falls through the level)
    """
    v = strip.astype(np.float32)
    k = int(np.searchsorted(offsets, 0.0, side="right"))  # rows with offset <= 0 (sorted)
    inside = v[:k].max(axis=0)
    outside = v[k:].min(axis=0)
    level = np.maximum(0.5 * (inside + outside), np.float32(floor))
    above = v >= level
    falls = above[:-1] & ~above[1:]  # (M-1, N): falls between rows j and j+1
    # the outermost fall (last row with a fall): an inner dip, a flame band with cooler burned
    # ground behind it, is not the perimeter
    m = falls.shape[0]
    j = m - 1 - np.argmax(falls[::-1], axis=0)
    cols = np.arange(v.shape[1])
    found = falls[j, cols]
    v0, v1 = v[j, cols], v[j + 1, cols]
    with np.errstate(divide="ignore", invalid="ignore"):
        frac = np.clip((v0 - level) / (v0 - v1), 0.0, 1.0)
    out = offsets[j] + frac * (offsets[j + 1] - offsets[j])
    return np.where(found, out, np.nan).astype(np.float64)
