"""Pictures for people: false-colour thermal, truth overlay, top view of the world."""

from __future__ import annotations

import math

import cv2
import numpy as np

from pipeline.camera import CameraIntrinsics, CameraPose, footprint_m

from .sensors import COUNTS_GAIN_K, COUNTS_OFFSET_K, FramePair
from .world import World

__all__ = [
    "THERMAL_BAR_TITLE",
    "colour_bar_ticks_k",
    "draw_world_view",
    "false_colour_thermal",
    "heading_deg_from_north",
    "thermal_with_colour_bar",
    "truth_overlay",
    "world_legend",
]

#: Title of the thermal picture's colour bar.
THERMAL_BAR_TITLE = "kelvin (K)"
#: Colour-bar panel beside the thermal picture: its width and the gradient's, px.
BAR_PANEL_PX = 120
BAR_WIDTH_PX = 24
#: Top view colours (BGR): camera footprint, vehicle, burning and burned ground.
FOOTPRINT_BGR = (255, 255, 0)
VEHICLE_BGR = (255, 255, 255)
BURNING_BGR = (0, 140, 255)
BURNED_BGR = (40, 40, 45)
FONT = cv2.FONT_HERSHEY_SIMPLEX


def heading_deg_from_north(yaw_rad: float) -> float:
    """An ENU yaw (rad, CCW from east) as a heading for people: degrees clockwise from north,
    [0, 360)."""
    return (90.0 - math.degrees(yaw_rad)) % 360.0


def _kelvin(frame: FramePair) -> np.ndarray:
    gain, offset = frame.counts_to_kelvin or (COUNTS_GAIN_K, COUNTS_OFFSET_K)
    return frame.thermal_counts.astype(np.float32) * np.float32(gain) + np.float32(offset)


def _display_range_k(kelvin: np.ndarray) -> tuple[float, float]:
    lo = float(np.percentile(kelvin, 0.5)) - 1.0
    return lo, max(float(kelvin.max()), lo + 10.0)


def _stretch_fraction(kelvin, lo_k: float, hi_k: float):
    """Kelvin to 0..1 along the colour map, log-stretched over ``lo_k..hi_k``."""
    v = np.log1p(np.maximum(kelvin - lo_k, 0)) / math.log1p(hi_k - lo_k)
    return np.clip(v, 0, 1)


def _stretch(kelvin: np.ndarray, lo_k: float, hi_k: float) -> np.ndarray:
    """Kelvin to 0..255 colour-map indices (see :func:`_stretch_fraction`)."""
    return (_stretch_fraction(kelvin, lo_k, hi_k) * 255).astype(np.uint8)


def _unstretch(v: np.ndarray, lo_k: float, hi_k: float) -> np.ndarray:
    """The kelvin of stretch fraction ``v`` (0..1): the inverse of :func:`_stretch_fraction`."""
    return lo_k + np.expm1(v * math.log1p(hi_k - lo_k))


def false_colour_thermal(frame: FramePair) -> np.ndarray:
    """Thermal counts as a BGR uint8 image: log-stretched kelvin, inferno palette.

    The log stretch keeps the few-kelvin ground variation (rocks, road, slopes) visible next
    to flames hundreds of kelvin hotter. Uncalibrated counts (``counts_to_kelvin`` None) are
    shown through the default scaling, for display only.
    """
    kelvin = _kelvin(frame)
    return cv2.applyColorMap(_stretch(kelvin, *_display_range_k(kelvin)), cv2.COLORMAP_INFERNO)


def colour_bar_ticks_k(lo_k: float, hi_k: float, count: int = 6) -> list[float]:
    """Kelvin values for the colour bar, spread evenly along the log stretch: both ends to
    the kelvin, the ones between rounded to 10 K on a wide range (and dropped when that
    puts them next to another)."""
    step = 10.0 if hi_k - lo_k >= 100 else 1.0
    between = _unstretch(np.linspace(0.0, 1.0, count)[1:-1], lo_k, hi_k)
    ticks = [float(math.ceil(lo_k)), float(math.floor(hi_k))]
    min_gap = 0.5 / count  # in stretch fraction
    for k in step * np.round(between / step):
        f = _stretch_fraction(np.array([*ticks, k]), lo_k, hi_k)
        if np.min(np.abs(f[:-1] - f[-1])) >= min_gap:
            ticks.append(float(k))
    return sorted(ticks)


def thermal_with_colour_bar(frame: FramePair) -> np.ndarray:
    """:func:`false_colour_thermal` with a kelvin colour bar on its right (the same stretch:
    a colour in the picture reads off the bar)."""
    kelvin = _kelvin(frame)
    lo_k, hi_k = _display_range_k(kelvin)
    img = cv2.applyColorMap(_stretch(kelvin, lo_k, hi_k), cv2.COLORMAP_INFERNO)
    title = THERMAL_BAR_TITLE if frame.counts_to_kelvin else f"{THERMAL_BAR_TITLE}, nominal"
    return np.hstack([img, _colour_bar(img.shape[0], lo_k, hi_k, title)])


def _colour_bar(height_px: int, lo_k: float, hi_k: float, title: str) -> np.ndarray:
    """A white panel with a vertical inferno gradient (hot at the top) and kelvin ticks."""
    panel = np.full((height_px, BAR_PANEL_PX, 3), 255, np.uint8)
    top, bottom = 30, height_px - 12
    x0 = 10
    frac = np.linspace(1.0, 0.0, bottom - top)[:, None]
    idx = np.repeat(np.clip(frac * 255, 0, 255).astype(np.uint8), BAR_WIDTH_PX, axis=1)
    panel[top:bottom, x0 : x0 + BAR_WIDTH_PX] = cv2.applyColorMap(idx, cv2.COLORMAP_INFERNO)
    cv2.putText(panel, title, (4, 18), FONT, 0.42, (0, 0, 0), 1, cv2.LINE_AA)
    for k in colour_bar_ticks_k(lo_k, hi_k):
        y = round(bottom - 1 - float(_stretch_fraction(k, lo_k, hi_k)) * (bottom - top - 1))
        x1 = x0 + BAR_WIDTH_PX
        cv2.line(panel, (x1, y), (x1 + 5, y), (0, 0, 0), 1)
        cv2.putText(panel, f"{k:.0f} K", (x1 + 8, y + 5), FONT, 0.42, (0, 0, 0), 1, cv2.LINE_AA)
    return panel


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
    each camera footprint (cyan) and vehicle (white, with heading), 100 m scale bar, a title
    with the wind and a legend of every mark (headings in degrees from north)."""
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
    img[arr <= t_s] = BURNED_BGR
    img[(arr <= t_s) & (arr > t_s - scn.residence_s)] = BURNING_BGR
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
            img, [to_img(footprint_m(intrinsics, p))], True, FOOTPRINT_BGR, 2, cv2.LINE_AA
        )
        c = to_img(np.array([p.x_m, p.y_m]))[0]
        tip = to_img(
            np.array([p.x_m + 15 * math.cos(p.yaw_rad), p.y_m + 15 * math.sin(p.yaw_rad)])
        )[0]
        _draw_vehicle(img, c, tip)
    bar = round(100.0 / grid.cell_m * scale)
    h = img.shape[0]
    cv2.line(img, (10, h - 15), (10 + bar, h - 15), (255, 255, 255), 3)
    cv2.putText(img, "100 m", (10, h - 22), FONT, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
    wind_deg = heading_deg_from_north(scn.wind_dir_rad)
    label = (
        f"{scn.name} t={t_s:g} s, north up; wind {scn.wind_mps:g} m/s towards "
        f"{wind_deg:03.0f} deg (from north)"
    )
    cv2.putText(img, label, (10, 20), FONT, 0.55, (255, 255, 255), 1, cv2.LINE_AA)
    _draw_legend(img, world_legend(poses, scn.residence_s))
    return img


def world_legend(poses: list[CameraPose], residence_s: float) -> list[tuple[str, str]]:
    """The top view's legend: ``(mark, label)`` with mark one of "footprint", "vehicle",
    "burning", "burned"; vehicle headings in degrees from north."""
    headings = ", ".join(f"{heading_deg_from_north(p.yaw_rad):03.0f}" for p in poses)
    return [
        ("footprint", "camera footprint (thermal view)"),
        ("vehicle", f"UAV, line = heading {headings} deg from north"),
        ("burning", f"burning (ignited in the last {residence_s:g} s)"),
        ("burned", "burned out"),
    ]


def _draw_vehicle(img: np.ndarray, centre_px, tip_px) -> None:
    c = tuple(int(v) for v in centre_px)
    cv2.circle(img, c, 6, VEHICLE_BGR, -1, cv2.LINE_AA)
    cv2.line(img, c, tuple(int(v) for v in tip_px), VEHICLE_BGR, 2, cv2.LINE_AA)


def _draw_legend(img: np.ndarray, entries: list[tuple[str, str]]) -> None:
    """A dark box in the top-right corner, one swatch and label per entry."""
    row_px, text_scale = 22, 0.45
    width = 44 + max(cv2.getTextSize(t, FONT, text_scale, 1)[0][0] for _m, t in entries)
    x0, y0 = img.shape[1] - width - 10, 32
    box = img[y0 : y0 + row_px * len(entries) + 8, x0 : x0 + width]
    box[:] = (box * 0.35).astype(np.uint8)
    for k, (mark, text) in enumerate(entries):
        cy = y0 + 15 + row_px * k
        _draw_swatch(img, mark, (x0 + 18, cy))
        cv2.putText(img, text, (x0 + 36, cy + 5), FONT, text_scale, (255, 255, 255), 1, cv2.LINE_AA)


def _draw_swatch(img: np.ndarray, mark: str, centre_px: tuple[int, int]) -> None:
    cx, cy = centre_px
    if mark == "footprint":
        cv2.rectangle(img, (cx - 10, cy - 7), (cx + 10, cy + 7), FOOTPRINT_BGR, 2, cv2.LINE_AA)
    elif mark == "vehicle":
        _draw_vehicle(img, (cx - 4, cy), (cx + 12, cy - 6))
    else:
        colour = BURNING_BGR if mark == "burning" else BURNED_BGR
        cv2.rectangle(img, (cx - 10, cy - 7), (cx + 10, cy + 7), colour, -1)
        cv2.rectangle(img, (cx - 10, cy - 7), (cx + 10, cy + 7), (200, 200, 200), 1)
