"""Warping world rasters into camera images: full resolution, or coarse and then enlarged.

A nadir camera's ground homography is exactly affine, and ``cv2.warpAffine`` is cheaper than
``cv2.warpPerspective``, so :func:`warp_to_camera` takes the affine path whenever it can.

A layer that varies slowly across the image (the fire's arrival time, bilinear between 1 m
cells that a camera at 120 m spreads over 5-8 pixels), or a raster the camera magnifies
several times, loses almost nothing when it is warped at a fraction of the camera resolution
and enlarged bilinearly (:func:`coarse_warp`, :func:`enlarge`, :func:`warp_enlarged`). That is
also cheaper than it looks: the rotating warp, which reads the source out of order, runs on a
fraction of the pixels, and the enlargement is an axis-aligned warp that reads it in order.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

__all__ = [
    "coarse_size",
    "coarse_warp",
    "enlarge",
    "min_magnification",
    "warp_enlarged",
    "warp_to_camera",
]


def warp_to_camera(
    src: np.ndarray,
    m: np.ndarray,
    size: tuple[int, int],
    *,
    border_value: float = 0.0,
    replicate: bool = False,
    wrap: bool = False,
) -> np.ndarray:
    """Warp ``src`` by the homography ``m`` (src -> dst); affine warp when ``m`` is affine.

    ``replicate`` extends the border pixels, ``wrap`` tiles ``src``; else ``border_value``.
    """
    border = cv2.BORDER_WRAP if wrap else cv2.BORDER_REPLICATE if replicate else cv2.BORDER_CONSTANT
    scale = abs(m[2, 2])
    if scale > 0 and abs(m[2, 0]) + abs(m[2, 1]) < 1e-12 * scale:
        return cv2.warpAffine(
            src,
            (m / m[2, 2])[:2],
            size,
            flags=cv2.INTER_LINEAR,
            borderMode=border,
            borderValue=border_value,
        )
    return cv2.warpPerspective(
        src, m, size, flags=cv2.INTER_LINEAR, borderMode=border, borderValue=border_value
    )


def min_magnification(m: np.ndarray, size: tuple[int, int]) -> float:
    """The least number of destination pixels per source pixel across a ``size = (w, h)`` image.

    ``m`` maps source to destination pixels. The local scale of a homography is extreme at the
    image corners; an affine ``m`` has one scale everywhere (its smaller singular value).
    """
    n = np.linalg.inv(m).tolist()
    w, h = size
    worst = 0.0  # source pixels per destination pixel, the largest
    for u, v in ((-0.5, -0.5), (w - 0.5, -0.5), (-0.5, h - 0.5), (w - 0.5, h - 0.5)):
        q = n[2][0] * u + n[2][1] * v + n[2][2]
        if q <= 0:
            return 0.0
        x = (n[0][0] * u + n[0][1] * v + n[0][2]) / q
        y = (n[1][0] * u + n[1][1] * v + n[1][2]) / q
        # The Jacobian [[a, b], [c, d]] of destination -> source there; its larger singular value.
        a, b = (n[0][0] - x * n[2][0]) / q, (n[0][1] - x * n[2][1]) / q
        c, d = (n[1][0] - y * n[2][0]) / q, (n[1][1] - y * n[2][1]) / q
        sq = a * a + b * b + c * c + d * d
        det = a * d - b * c
        worst = max(worst, math.sqrt(0.5 * (sq + math.sqrt(max(sq * sq - 4 * det * det, 0.0)))))
    return 1.0 / worst if worst > 0 else math.inf


def coarse_size(size: tuple[int, int], factor: int) -> tuple[int, int]:
    """The ``(w, h)`` of the coarse image :func:`coarse_warp` renders for ``size``."""
    return math.ceil(size[0] / factor), math.ceil(size[1] / factor)


def coarse_warp(
    src: np.ndarray, m: np.ndarray, size: tuple[int, int], factor: int, **border
) -> np.ndarray:
    """:func:`warp_to_camera` into a ``size`` image at ``1 / factor`` of its resolution.

    A coarse pixel ``(u, v)`` is centred on the full-resolution point
    ``(factor * u + (factor - 1) / 2, factor * v + (factor - 1) / 2)``, which is where
    :func:`enlarge` puts it back (the convention of ``cv2.resize``). ``border`` as in
    :func:`warp_to_camera`.
    """
    off = 0.5 / factor - 0.5
    down = np.array([[1.0 / factor, 0.0, off], [0.0, 1.0 / factor, off], [0.0, 0.0, 1.0]])
    return warp_to_camera(src, down @ m, coarse_size(size, factor), **border)


def enlarge(small: np.ndarray, size: tuple[int, int], factor: int) -> np.ndarray:
    """A :func:`coarse_warp` image enlarged bilinearly by ``factor`` into a ``size`` image.

    An axis-aligned ``cv2.warpAffine`` (edges replicated, as ``cv2.resize`` does): for 8-bit
    images two to three times faster than ``cv2.resize``, which takes an exact fixed-point path.
    """
    off = 0.5 * (factor - 1)
    m = np.array([[float(factor), 0.0, off], [0.0, float(factor), off]])
    return cv2.warpAffine(small, m, size, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


def warp_enlarged(
    src: np.ndarray,
    m: np.ndarray,
    size: tuple[int, int],
    factor: int,
    *,
    border_value: float = 0.0,
) -> np.ndarray:
    """:func:`warp_to_camera` at ``1 / factor`` of the resolution, enlarged bilinearly to ``size``
    (:func:`coarse_warp`, then :func:`enlarge`); ``factor`` 1 is :func:`warp_to_camera` itself."""
    if factor == 1:
        return warp_to_camera(src, m, size, border_value=border_value)
    small = coarse_warp(src, m, size, factor, border_value=border_value)
    return enlarge(small, size, factor)
