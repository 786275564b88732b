"""Stage C, Edge extract: separable Sobel, magnitude/direction, NMS, double-threshold hysteresis.

The stage runs on whatever image it is given; the pipeline gives it only the band around the
thermal boundary (see :mod:`pipeline.band`), never the full RGB frame. Two things are precomputed
once, as the paper suggests: the separable Sobel kernels and a direction-quantization table that
maps a quantized gradient (gx, gy) to one of four NMS directions without an ``arctan2`` per pixel
(``use_table=False`` takes the ``arctan2`` path; the benchmark measures both).
"""

from __future__ import annotations

import functools

import cv2
import numpy as np

__all__ = [
    "direction_bins",
    "edge_map",
    "hysteresis",
    "non_max_suppression",
    "sobel",
]

_DERIV = np.array([-1.0, 0.0, 1.0], dtype=np.float32)
_SMOOTH = np.array([1.0, 2.0, 1.0], dtype=np.float32)
#: Gradient components are quantized to this many steps per side for the direction table.
_TABLE_HALF = 64


def sobel(gray: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Separable 3×3 Sobel derivatives (replicated border).

    Parameters
    ----------
    gray : ndarray of uint8 or float32, shape (H, W)

    Returns
    -------
    gx, gy : ndarray of float32, shape (H, W)
        d/dx (x right) and d/dy (y down), in grey levels per pixel ×8 (Sobel's gain).
    """
    src = gray if gray.dtype == np.float32 else gray.astype(np.float32)
    gx = cv2.sepFilter2D(src, cv2.CV_32F, _DERIV, _SMOOTH, borderType=cv2.BORDER_REPLICATE)
    gy = cv2.sepFilter2D(src, cv2.CV_32F, _SMOOTH, _DERIV, borderType=cv2.BORDER_REPLICATE)
    return gx, gy


@functools.lru_cache(maxsize=1)
def _direction_table() -> np.ndarray:
    q = np.arange(-_TABLE_HALF, _TABLE_HALF + 1, dtype=np.float64)
    gy, gx = np.meshgrid(q, q, indexing="ij")
    return _bins_from_angle(np.arctan2(gy, gx)).astype(np.uint8)


def _bins_from_angle(theta: np.ndarray) -> np.ndarray:
    # fold to [0, π) and round to the nearest multiple of 45°
    folded = np.mod(theta, np.pi)
    return (np.floor(folded / (np.pi / 4.0) + 0.5).astype(np.int64)) % 4


def direction_bins(gx: np.ndarray, gy: np.ndarray, *, use_table: bool = True) -> np.ndarray:
    """Gradient direction quantized to 4 bins: 0 → 0°, 1 → 45°, 2 → 90°, 3 → 135°.

    Angles are those of (gx, gy) in image axes (x right, y down), modulo 180°.

    Returns
    -------
    ndarray of uint8, shape of ``gx``
    """
    if not use_table:
        return _bins_from_angle(np.arctan2(gy, gx)).astype(np.uint8)
    # scale each pixel's gradient so its larger component lands on the table edge: the bin
    # depends only on the direction, so this keeps full angular resolution at any magnitude
    scale = _TABLE_HALF / np.maximum(np.maximum(np.abs(gx), np.abs(gy)), 1e-6)
    ix = (gx * scale).astype(np.int16) + _TABLE_HALF
    iy = (gy * scale).astype(np.int16) + _TABLE_HALF
    return _direction_table()[iy, ix]


#: (dy, dx) of the neighbour along the gradient for each direction bin.
_STEPS = ((0, 1), (1, 1), (1, 0), (1, -1))


def non_max_suppression(magnitude: np.ndarray, bins: np.ndarray) -> np.ndarray:
    """Keep pixels whose magnitude is a maximum along their gradient direction.

    Parameters
    ----------
    magnitude : ndarray of float32, shape (H, W)
    bins : ndarray of uint8, shape (H, W)
        From :func:`direction_bins`.

    Returns
    -------
    ndarray of float32, shape (H, W)
        ``magnitude`` where it is a directional maximum (``>=`` the forward neighbour, ``>`` the
        backward one, so a two-pixel plateau keeps exactly one), else 0.
    """
    h, w = magnitude.shape
    pad = np.pad(magnitude, 1, mode="constant").ravel()
    centre = _padded_centres(h, w)
    step = np.array([dy * (w + 2) + dx for dy, dx in _STEPS], dtype=np.intp)[bins]
    fwd = pad[centre + step]
    bwd = pad[centre - step]
    keep = (magnitude >= fwd) & (magnitude > bwd)
    return np.where(keep, magnitude, np.float32(0.0)).astype(np.float32, copy=False)


@functools.lru_cache(maxsize=32)
def _padded_centres(h: int, w: int) -> np.ndarray:
    # flat index, in the 1-padded array, of each pixel of an (h, w) image (a band kernel cached
    # per strip shape)
    rows = (np.arange(h, dtype=np.intp)[:, None] + 1) * (w + 2)
    return rows + np.arange(1, w + 1, dtype=np.intp)[None, :]


def hysteresis(nms: np.ndarray, *, low: float, high: float) -> np.ndarray:
    """Canny double-threshold hysteresis.

    A pixel is an edge if its value is ``>= low`` and it is 8-connected, through pixels
    ``>= low``, to a pixel ``>= high``.

    Returns
    -------
    ndarray of bool, shape of ``nms``
    """
    weak = (nms >= low).astype(np.uint8)
    n_labels, labels = cv2.connectedComponents(weak, connectivity=8)
    if n_labels <= 1:
        return np.zeros(nms.shape, dtype=bool)
    strong_labels = np.zeros(n_labels, dtype=bool)
    strong_labels[labels[nms >= high]] = True
    strong_labels[0] = False
    return strong_labels[labels]


def edge_map(
    gray: np.ndarray, *, low: float, high: float, use_table: bool = True
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Full Canny-style edge extraction of one (cropped) image.

    Returns
    -------
    edges : ndarray of bool, shape (H, W)
    magnitude : ndarray of float32, shape (H, W)
    gx, gy : ndarray of float32, shape (H, W)
    """
    gx, gy = sobel(gray)
    magnitude = cv2.magnitude(gx, gy)
    bins = direction_bins(gx, gy, use_table=use_table)
    edges = hysteresis(non_max_suppression(magnitude, bins), low=low, high=high)
    return edges, magnitude, gx, gy
