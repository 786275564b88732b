"""Ablation ``rgb-only`` and the baselines ``canny-contours``, ``otsu-fill``, ``snake``, ``grabcut``
(the paper's "Ablations and Comparisons", with the plainest thermal answer beside them).

All five return closed polygons in thermal pixels, simplified by the same stage E as fusion
(without the vertex EMA, which is part of the method under test), so that only the boundary
source differs:

* ``rgb-only`` — the RGB frame alone: Otsu on the luminance at half resolution, the darker
  class taken as burned ground, open–close and hole filling;
* ``canny-contours`` — full-frame Canny on the RGB luminance, closing, the largest external
  contours filled (paper: "Canny+contours");
* ``otsu-fill`` — the simplest thermal answer: Otsu's threshold on the raw 16-bit counts, the
  largest region, holes filled (no cropping, no weak threshold, no sub-pixel edge, no RGB);
* ``snake`` — a light active contour (Kass et al. 1988, semi-implicit Euler with a pentadiagonal
  internal-energy matrix) initialised on the thermal boundary and pulled by the RGB edge energy;
* ``grabcut`` — ``cv2.grabCut`` on the RGB seen in the thermal grid, seeded from the thermal
  mask (sure fire inside, sure background outside, uncertain in a band around its boundary).
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import cv2
import numpy as np

from . import band, sense, simplify, thermal
from .config import PipelineConfig, ResolvedParams
from .state import PipelineState

__all__ = ["active_contour", "run"]

_MAX_FIRES = 3


def _simplify_params(cfg: PipelineConfig, rp: ResolvedParams) -> simplify.SimplifyParams:
    return simplify.SimplifyParams(
        eps_px=rp.rdp_eps_px,
        min_segment_px=rp.min_segment_px,
        min_turn_deg=cfg.min_turn_deg,
        min_interior_deg=cfg.min_interior_deg,
        corner_turn_deg=cfg.corner_turn_deg,
        corner_window_px=cfg.corner_window_px,
        max_vertices=cfg.max_vertices,
    )


def _polygons_from_mask(
    mask: np.ndarray, cfg: PipelineConfig, rp: ResolvedParams, *, largest: int | None = None
) -> list[np.ndarray]:
    contours = thermal.outer_contours(mask, min_area_px=rp.min_region_px)
    if largest is not None:
        contours = sorted(contours, key=lambda c: -cv2.contourArea(c.reshape(-1, 1, 2)))[:largest]
    sp = _simplify_params(cfg, rp)
    out = []
    for c in contours:
        pts = band.resample_closed(c, step_px=1.0, smooth=1)
        if len(pts) >= 3:
            edge = band.border_mask(pts, mask.shape, margin_px=1.0)
            pts[edge] = np.clip(np.round(pts[edge]), 0, [mask.shape[1] - 1, mask.shape[0] - 1])
            out.append(simplify.simplify_closed(pts, sp, on_border=edge))
    return out


def _to_thermal_grid(mask: np.ndarray, grid_to_mask: np.ndarray, shape: tuple[int, int]):
    """Resample a mask from another grid into the thermal grid (``grid_to_mask``: thermal → it)."""
    h, w = shape
    return cv2.warpPerspective(
        mask, grid_to_mask, (w, h), flags=cv2.INTER_NEAREST | cv2.WARP_INVERSE_MAP
    )


def _half_res(h_rgb: np.ndarray) -> np.ndarray:
    # full-resolution RGB pixel centre x ↔ half-resolution (x − 0.5)/2
    return np.array([[0.5, 0, -0.25], [0, 0.5, -0.25], [0, 0, 1.0]]) @ h_rgb


def rgb_only(rgb, h_rgb, shape, cfg, rp) -> list[np.ndarray]:
    """RGB alone: darker Otsu class of the half-resolution luminance, regularized."""
    lum = sense.luminance(rgb)
    small = cv2.resize(lum, (lum.shape[1] // 2, lum.shape[0] // 2), interpolation=cv2.INTER_AREA)
    _, dark = cv2.threshold(small, 0, 255, cv2.THRESH_BINARY_INV | cv2.THRESH_OTSU)
    dark = thermal.open_close(dark, radius_px=rp.morph_radius_px)
    mask = _to_thermal_grid(thermal.fill_holes(dark), _half_res(h_rgb), shape)
    return _polygons_from_mask(mask, cfg, rp)


def canny_contours(rgb, h_rgb, shape, cfg, rp) -> list[np.ndarray]:
    """Full-frame Canny, closing, and the largest dark regions its contours enclose.

    Canny runs on the full-resolution luminance; the regions it encloses are labelled at half
    resolution (each half-resolution pixel holding an edge is an edge). The frame border counts
    as an edge, so that a fire cut by the border is still enclosed; of the regions, the largest
    ones darker than the frame's median luminance (burned ground is dark) are taken as the
    fire, which is all an RGB-only edge-follower can know.
    """
    lum = sense.luminance(rgb)
    edges = cv2.Canny(lum, cfg.canny_low * 2, cfg.canny_high * 2, L2gradient=True)
    h, w = edges.shape
    small = cv2.resize(edges, (w // 2, h // 2), interpolation=cv2.INTER_AREA)
    small = cv2.compare(small, 0, cv2.CMP_GT)
    small = cv2.morphologyEx(small, cv2.MORPH_CLOSE, thermal.structuring_element(1))
    cv2.rectangle(small, (0, 0), (small.shape[1] - 1, small.shape[0] - 1), 255, 1)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(cv2.bitwise_not(small), connectivity=4)
    area = stats[:, cv2.CC_STAT_AREA].astype(np.float64)
    # mean luminance per region from every other half-resolution pixel (plenty for a mean)
    sub_labels = labels[::2, ::2].ravel()
    sub_lum = lum[::4, ::4][: labels[::2, ::2].shape[0], : labels[::2, ::2].shape[1]].ravel()
    sums = np.bincount(sub_labels, weights=sub_lum, minlength=n)
    mean_lum = sums / np.maximum(np.bincount(sub_labels, minlength=n), 1)
    median = float(np.median(sub_lum))
    dark = [k for k in np.argsort(-area) if k != 0 and mean_lum[k] < median]
    chosen = np.zeros(n, dtype=np.uint8)
    chosen[np.asarray(dark[:_MAX_FIRES], dtype=np.intp)] = 255
    filled = thermal.fill_holes(chosen[labels])
    # the enclosing edge pixels belong to the region they bound
    filled = cv2.dilate(filled, thermal.structuring_element(1))
    mask = _to_thermal_grid(filled, _half_res(h_rgb), shape)
    return _polygons_from_mask(mask, cfg, rp, largest=_MAX_FIRES)


def otsu_fill(thermal_counts, shape, cfg, rp) -> list[np.ndarray]:
    """Plain Otsu on the raw counts, the largest region with its holes filled."""
    top = 65535 if thermal_counts.dtype == np.uint16 else 255
    _, hot = cv2.threshold(thermal_counts, 0, top, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
    hot = cv2.compare(hot, 0, cv2.CMP_GT)
    contours, _ = cv2.findContours(hot, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        return []
    largest = max(contours, key=cv2.contourArea)
    filled = np.zeros(shape, np.uint8)
    cv2.drawContours(filled, [largest], -1, 255, thickness=cv2.FILLED)
    return _polygons_from_mask(filled, cfg, rp, largest=1)


@functools.lru_cache(maxsize=64)
def _snake_eigenvalues(n: int, alpha: float, beta: float, gamma: float) -> np.ndarray:
    """Eigenvalues of γI + A for a closed snake of n points (A circulant: tension α, rigidity β).

    A closed snake's internal-energy matrix is circulant, so the semi-implicit step
    ``(γI + A) x = γ x_prev + f`` is solved exactly by one FFT each way.
    """
    row = np.zeros(n)
    row[0] = 2 * alpha + 6 * beta
    row[1] = row[-1] = -alpha - 4 * beta
    row[2] = row[-2] = beta
    return np.fft.rfft(row).real + gamma


def active_contour(
    energy: np.ndarray,
    init: np.ndarray,
    *,
    iterations: int,
    alpha: float = 0.05,
    beta: float = 0.1,
    gamma: float = 1.0,
    step_px: float = 2.0,
) -> np.ndarray:
    """Closed active contour on an edge-energy image (Kass et al. 1988).

    The external force is the gradient of ``energy`` (higher = edge), normalised to at most one
    pixel per iteration; internal forces come from the semi-implicit pentadiagonal system.

    Parameters
    ----------
    energy : ndarray of float32, shape (H, W)
    init : ndarray, shape (N, 2)
        Closed initial contour (x, y) in ``energy`` pixels.
    iterations : int

    Returns
    -------
    ndarray of float64, shape (M, 2)
    """
    pts = band.resample_closed(init, step_px=step_px)
    if len(pts) < 5:
        return pts
    fx = cv2.Sobel(energy, cv2.CV_32F, 1, 0, ksize=3)
    fy = cv2.Sobel(energy, cv2.CV_32F, 0, 1, ksize=3)
    peak = float(max(np.abs(fx).max(), np.abs(fy).max(), 1e-6))
    fx /= peak
    fy /= peak
    eig = _snake_eigenvalues(len(pts), alpha, beta, gamma)
    h, w = energy.shape
    for _ in range(iterations):
        mx = pts[:, 0].astype(np.float32).reshape(1, -1)
        my = pts[:, 1].astype(np.float32).reshape(1, -1)
        ex = cv2.remap(fx, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE).ravel()
        ey = cv2.remap(fy, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE).ravel()
        rhs = gamma * pts + np.stack([ex, ey], axis=1)
        pts = np.fft.irfft(np.fft.rfft(rhs, axis=0) / eig[:, None], n=len(pts), axis=0)
        pts[:, 0] = np.clip(pts[:, 0], 0, w - 1)
        pts[:, 1] = np.clip(pts[:, 1], 0, h - 1)
    return pts


def _rgb_in_thermal_grid(rgb, h_rgb, shape, roi=None):
    """The RGB frame resampled into (a window of) the thermal grid."""
    h, w = shape
    x0, y0, ww, hh = roi if roi is not None else (0, 0, w, h)
    shift = np.array([[1.0, 0, x0], [0, 1.0, y0], [0, 0, 1.0]])
    return cv2.warpPerspective(
        rgb, h_rgb @ shift, (ww, hh), flags=cv2.INTER_AREA | cv2.WARP_INVERSE_MAP
    )


def snake(rgb, h_rgb, front, cfg, rp) -> list[np.ndarray]:
    """Active contour on the RGB edge energy, initialised on each thermal boundary."""
    shape = front.mask.shape
    lum = sense.luminance(_rgb_in_thermal_grid(rgb, h_rgb, shape)).astype(np.float32)
    gx, gy = cv2.Sobel(lum, cv2.CV_32F, 1, 0), cv2.Sobel(lum, cv2.CV_32F, 0, 1)
    energy = cv2.GaussianBlur(cv2.magnitude(gx, gy), (0, 0), 1.5)
    sp = _simplify_params(cfg, rp)
    out = []
    for b, border in zip(front.boundaries, front.on_border, strict=True):
        moved = active_contour(energy, b, iterations=cfg.snake_iterations)
        del border  # the contour is free to slide along the border; clipping keeps it inside
        out.append(simplify.simplify_closed(band.resample_closed(moved, step_px=1.0), sp))
    return out


def grabcut(rgb, h_rgb, front, cfg, rp) -> list[np.ndarray]:
    """``cv2.grabCut`` at half the thermal resolution, seeded from the thermal mask."""
    shape = front.mask.shape
    fire = thermal.fill_holes(front.mask)
    if not fire.any():
        return []
    img = cv2.resize(_rgb_in_thermal_grid(rgb, h_rgb, shape), (shape[1] // 2, shape[0] // 2))
    seed = cv2.resize(fire, (shape[1] // 2, shape[0] // 2), interpolation=cv2.INTER_NEAREST)
    ring = thermal.structuring_element(3)
    sure_fg = cv2.erode(seed, ring)
    maybe = cv2.dilate(seed, ring)
    gc = np.full(seed.shape, cv2.GC_BGD, np.uint8)
    gc[maybe > 0] = cv2.GC_PR_BGD
    gc[seed > 0] = cv2.GC_PR_FGD
    gc[sure_fg > 0] = cv2.GC_FGD
    bgd = np.zeros((1, 65), np.float64)
    fgd = np.zeros((1, 65), np.float64)
    try:
        cv2.grabCut(img, gc, None, bgd, fgd, cfg.grabcut_iterations, cv2.GC_INIT_WITH_MASK)
    except cv2.error:
        return _polygons_from_mask(fire, cfg, rp)  # one class empty: keep the seed
    fg = np.where((gc == cv2.GC_FGD) | (gc == cv2.GC_PR_FGD), 255, 0).astype(np.uint8)
    fg = cv2.resize(fg, (shape[1], shape[0]), interpolation=cv2.INTER_LINEAR)
    fg = thermal.fill_holes(cv2.compare(fg, 127, cv2.CMP_GT))
    return _polygons_from_mask(fg, cfg, rp)


def run(
    mode: str,
    thermal_counts: np.ndarray,
    rgb: np.ndarray,
    h_rgb: np.ndarray,
    *,
    cfg: PipelineConfig,
    rp: ResolvedParams,
    state: PipelineState,
    counts_to_kelvin: tuple[float, float] | None,
    timings: dict[str, float],
    timer: Callable[[], float],
) -> tuple[list[np.ndarray], float]:
    """Run a baseline mode; returns (closed polygons in thermal px, confidence)."""
    shape = thermal_counts.shape
    t0 = timer()
    if mode == "rgb-only":
        polys = rgb_only(rgb, h_rgb, shape, cfg, rp)
    elif mode == "canny-contours":
        polys = canny_contours(rgb, h_rgb, shape, cfg, rp)
    elif mode == "otsu-fill":
        polys = otsu_fill(thermal_counts, shape, cfg, rp)
    else:
        from .front import thermal_front

        front = thermal_front(
            thermal_counts,
            cfg=cfg,
            rp=rp,
            state=state,
            counts_to_kelvin=counts_to_kelvin,
            timings=timings,
            timer=timer,
        )
        t0 = timer()
        if mode == "snake":
            polys = snake(rgb, h_rgb, front, cfg, rp)
        elif mode == "grabcut":
            polys = grabcut(rgb, h_rgb, front, cfg, rp)
        else:
            raise ValueError(f"not a baseline mode: {mode!r}")
    timings[mode] = (timer() - t0) * 1e3
    h, w = shape
    polys = [np.clip(p, [0.0, 0.0], [w - 1.0, h - 1.0]) for p in polys]
    # baselines report no boundary confidence of their own: 1 when they found something
    return polys, (1.0 if polys else 0.0)
