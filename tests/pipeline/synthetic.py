"""Synthetic frame pairs with exact truth, for pipeline tests that must not depend on ``sim``.

A hot ellipse (the fire) on a cool, slightly textured background. The thermal image is blurred
(PSF) and widened by a warm halo, as a real sensor sees it; the RGB image, at a finer scale and
registered by a known homography, has a sharp dark burned area on brighter vegetation.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

THERMAL_SHAPE = (512, 640)
RGB_SHAPE = (720, 1280)
#: thermal → RGB: scale 4/3 about the image centres (boresighted cameras)
SCALE = 4.0 / 3.0


def thermal_to_rgb() -> np.ndarray:
    th, tw = THERMAL_SHAPE
    rh, rw = RGB_SHAPE
    cx_t, cy_t = (tw - 1) / 2, (th - 1) / 2
    cx_r, cy_r = (rw - 1) / 2, (rh - 1) / 2
    return np.array(
        [[SCALE, 0, cx_r - SCALE * cx_t], [0, SCALE, cy_r - SCALE * cy_t], [0, 0, 1]], float
    )


@dataclass
class Frame:
    thermal_counts: np.ndarray
    rgb: np.ndarray
    truth_thermal: np.ndarray
    truth_rgb: np.ndarray
    thermal_to_rgb: np.ndarray
    gsd_m: float = 0.5
    counts_to_kelvin: tuple[float, float] = (0.01, 0.0)


def _ellipse_mask(shape, centre, axes, angle_deg, scale=1.0, offset=(0.0, 0.0)):
    h, w = shape
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    # map pixel of this image into the thermal frame
    xt = (xx - offset[0]) / scale
    yt = (yy - offset[1]) / scale
    a = np.radians(angle_deg)
    dx, dy = xt - centre[0], yt - centre[1]
    u = dx * np.cos(a) + dy * np.sin(a)
    v = -dx * np.sin(a) + dy * np.cos(a)
    return (u / axes[0]) ** 2 + (v / axes[1]) ** 2 <= 1.0


def make_frame(
    *,
    centre=(320.0, 256.0),
    axes=(150.0, 100.0),
    angle_deg=20.0,
    seed=0,
    smoke=0.0,
    texture=0.0,
    halo_px=1.5,
    fire=True,
    noise_k=0.05,
) -> Frame:
    rng = np.random.default_rng(seed)
    h = thermal_to_rgb()
    off = (h[0, 2], h[1, 2])
    truth_t = (
        _ellipse_mask(THERMAL_SHAPE, centre, axes, angle_deg)
        if fire
        else np.zeros(THERMAL_SHAPE, bool)
    )
    truth_r = (
        _ellipse_mask(RGB_SHAPE, centre, axes, angle_deg, SCALE, off)
        if fire
        else np.zeros(RGB_SHAPE, bool)
    )
    # thermal: 300 K background, 800 K fire, a warm halo, blur, noise; counts = K / 0.01
    temp = np.full(THERMAL_SHAPE, 300.0) + rng.normal(0, 2.0, THERMAL_SHAPE)
    temp = cv2.GaussianBlur(temp, (0, 0), 8)
    temp[truth_t] = 800.0
    if halo_px > 0 and fire:
        dist = cv2.distanceTransform((~truth_t).astype(np.uint8), cv2.DIST_L2, 5)
        halo = (dist > 0) & (dist <= 3 * halo_px)
        temp[halo] += 200.0 * np.exp(-dist[halo] / halo_px)
    temp = cv2.GaussianBlur(temp, (0, 0), 1.2)
    temp += rng.normal(0, noise_k, THERMAL_SHAPE)
    counts = np.clip(temp / 0.01, 0, 65535).astype(np.uint16)
    # rgb: vegetation (green-brown) with optional stripes (texture), char inside
    rgb = np.empty((*RGB_SHAPE, 3), np.float64)
    rgb[...] = (60, 140, 110)
    rgb += rng.normal(0, 6, (*RGB_SHAPE, 3))
    if texture > 0:
        yy, xx = np.mgrid[0 : RGB_SHAPE[0], 0 : RGB_SHAPE[1]]
        stripes = ((xx + yy) // 9) % 2 == 0
        rgb[stripes] -= 80 * texture
    rgb[truth_r] = (35, 35, 40)
    rgb[truth_r] += rng.normal(0, 6, (int(truth_r.sum()), 3))
    if smoke > 0:
        rgb = (1 - smoke) * rgb + smoke * 170.0
    rgb = cv2.GaussianBlur(np.clip(rgb, 0, 255).astype(np.uint8), (0, 0), 0.7)
    return Frame(counts, rgb, truth_t, truth_r, h)
