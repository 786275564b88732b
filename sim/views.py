"""Pictures for people: false-colour thermal, truth overlay, top view of the world."""

from __future__ import annotations

import math

import cv2
import numpy as np

from pipeline.camera import CameraIntrinsics, CameraPose, footprint_m

from .sensors import COUNTS_GAIN_K, COUNTS_OFFSET_K, FramePair
from .world import World

__all__ = ["draw_world_view", "false_colour_thermal", "truth_overlay"]


def false_colour_thermal(frame: FramePair) -> np.ndarray:
    """Thermal counts as a BGR uint8 image: log-stretched kelvin, inferno palette.

    The log stretch keeps the few-kelvin ground variation (rocks, road, slopes) visible next
    to flames hundreds of kelvin hotter. Uncalibrated counts (``counts_to_kelvin`` None) are
    shown through the default scaling, for display only.
    """
    gain, offset = frame.counts_to_kelvin or (COUNTS_GAIN_K, COUNTS_OFFSET_K)
    kelvin = frame.thermal_counts.astype(np.float32) * np.float32(gain) + np.float32(offset)
    lo = float(np.percentile(kelvin, 0.5)) - 1.0
    hi = max(float(kelvin.max()), lo + 10.0)
    v = np.log1p(np.maximum(kelvin - lo, 0)) / math.log1p(hi - lo)
    return cv2.applyColorMap(np.clip(v * 255, 0, 255).astype(np.uint8), cv2.COLORMAP_INFERNO)


def truth_overlay(frame: FramePair) -> np.ndarray:
    """RGB with the truth region tinted and outlined (red), and the thermal footprint (cyan)."""
    img = frame.rgb.copy()
    mask = frame.truth_rgb.astype(np.uint8)
    tint = img.copy()
    tint[mask > 0] = (0, 0, 255)
    img = cv2.addWeighted(img, 0.75, tint, 0.25, 0)
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    cv2.drawContours(img, contours, -1, (0, 0, 255), 2, cv2.LINE_AA)
    w, h = frame.thermal_intrinsics.width_px, frame.thermal_intrinsics.height_px
    corners = np.array(
        [[[-0.5, -0.5]], [[w - 0.5, -0.5]], [[w - 0.5, h - 0.5]], [[-0.5, h - 0.5]]], np.float64
    )
    # Where the calibration says the thermal image lies (a misaligned rig shows the offset).
    poly = cv2.perspectiveTransform(corners, frame.thermal_to_rgb)
    cv2.polylines(img, [np.round(poly).astype(np.int32)], True, (255, 255, 0), 2, cv2.LINE_AA)
    return img


def draw_world_view(
    world: World,
    poses: list[CameraPose],
    t_s: float,
    intrinsics: CameraIntrinsics,
    *,
    max_px: int = 1000,
) -> np.ndarray:
    """Top view (north up) around the fire: ground, burning (orange) and burned (dark) cells,
    each camera footprint (cyan) and vehicle (white, with heading), 100 m scale bar."""
    grid = world.grid
    burned = world.arrival_s <= np.float32(t_s)
    pts = (
        [grid.pixel_to_world(np.argwhere(burned)[:, ::-1].astype(np.float64))]
        if burned.any()
        else []
    )
    for p in poses:
        pts.append(footprint_m(intrinsics, p))
        pts.append(np.array([[p.x_m, p.y_m]]))
    allp = np.vstack(pts)
    pad = 60.0
    x0, y0 = allp.min(axis=0) - pad
    x1, y1 = allp.max(axis=0) + pad
    cr = grid.world_to_pixel(np.array([[x0, y1], [x1, y0]]))
    c0, r0 = np.clip(np.floor(cr[0]).astype(int), 0, grid.size_px - 1)
    c1, r1 = np.clip(np.ceil(cr[1]).astype(int), 1, grid.size_px)
    arr = np.asarray(world.arrival_s[r0:r1, c0:c1])
    ground = np.asarray(world.landscape.bgr[2 * r0 : 2 * r1 : 2, 2 * c0 : 2 * c1 : 2])
    img = (ground.astype(np.float32) * 0.8).astype(np.uint8)
    scn = world.scenario
    img[arr <= t_s] = (40, 40, 45)
    img[(arr <= t_s) & (arr > t_s - scn.residence_s)] = (0, 140, 255)
    scale = (
        min(1.0, max_px / max(img.shape[:2]))
        if max(img.shape[:2]) > max_px
        else max_px / max(img.shape[:2])
    )
    scale = min(scale, 4.0)
    img = cv2.resize(img, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)

    def to_img(xy: np.ndarray) -> np.ndarray:
        p = grid.world_to_pixel(np.atleast_2d(xy)) - np.array([c0, r0]) + 0.5
        return np.round(p * scale).astype(np.int32)

    for p in poses:
        cv2.polylines(
            img, [to_img(footprint_m(intrinsics, p))], True, (255, 255, 0), 2, cv2.LINE_AA
        )
        c = to_img(np.array([p.x_m, p.y_m]))[0]
        tip = to_img(
            np.array([p.x_m + 15 * math.cos(p.yaw_rad), p.y_m + 15 * math.sin(p.yaw_rad)])
        )[0]
        cv2.circle(img, tuple(int(v) for v in c), 6, (255, 255, 255), -1, cv2.LINE_AA)
        cv2.line(
            img,
            tuple(int(v) for v in c),
            tuple(int(v) for v in tip),
            (255, 255, 255),
            2,
            cv2.LINE_AA,
        )
    bar = round(100.0 / grid.cell_m * scale)
    h = img.shape[0]
    cv2.line(img, (10, h - 15), (10 + bar, h - 15), (255, 255, 255), 3)
    cv2.putText(
        img, "100 m", (10, h - 22), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA
    )
    label = f"{scn.name} t={t_s:g}s wind {scn.wind_mps:g} m/s to {scn.wind_to_deg:g} deg"
    cv2.putText(
        img, label, (10, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (255, 255, 255), 1, cv2.LINE_AA
    )
    return img
