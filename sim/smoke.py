"""Smoke: plumes emitted by recently burned ground, drifting downwind, hazing the RGB image.

World side (:class:`SmokeModel`): on a coarse grid (16 m) every cell that burned emits smoke
decaying with ``exp(-age / 40 s)``; a plume kernel (exponential decay over
``smoke_length_m`` downwind, widening with distance) carries it downwind. The result is an
optical-depth field, about 1 in the core of a plume downwind of a long front.

Camera side (:func:`composite_smoke`): the depth is warped into a 1/8-resolution camera image,
modulated by a turbulent texture that drifts with the wind, turned into an opacity
``alpha = 1 - exp(-2.5 * density * depth * turbulence)`` (plus a thin haze) and blended over
the RGB image towards a light smoke grey. Opacity grows monotonically with the scenario's
``smoke_density`` at every pixel, so edge contrast falls as density rises. The thermal camera
(long-wave infrared) sees through this smoke and is not affected.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from .appearance import blend_towards_grey, periodic_tile_view
from .landscape import Grid, smooth_noise
from .scenarios import Scenario
from .warp import coarse_size, enlarge, warp_to_camera

__all__ = ["SMOKE_GREY", "SmokeModel", "composite_smoke", "turbulence_tile"]

#: Grey level smoke blends towards (sunlit smoke seen from above).
SMOKE_GREY = 198.0

_TURB_CELL_M = 6.0


class SmokeModel:
    """Plume optical depth on a coarse world grid as a function of time."""

    coarse_m = 16.0
    emit_tau_s = 40.0
    _PLUMES_KEPT = 8

    def __init__(self, arrival_s: np.ndarray, grid: Grid, scn: Scenario) -> None:
        f = round(self.coarse_m / grid.cell_m)
        n = grid.size_px // f
        self.arrival = cv2.resize(np.asarray(arrival_s), (n, n), interpolation=cv2.INTER_AREA)
        self.raster_to_world = Grid(n, grid.cell_m * f).pixel_to_world_affine()
        length_px = max(2.0, scn.smoke_length_m / self.coarse_m)
        half = math.ceil(length_px * 1.2)
        yy, xx = np.mgrid[-half : half + 1, -half : half + 1].astype(np.float32)
        th = scn.wind_dir_rad
        # Kernel offset u = source - receiver: sources lie upwind (-wind) of the receiver.
        along = -(xx * math.cos(th) - yy * math.sin(th))  # image rows grow southwards
        across = -xx * math.sin(th) - yy * math.cos(th)
        width = 0.6 + 0.18 * np.maximum(along, 0)
        k = np.where(
            along >= 0, np.exp(-along / length_px) * np.exp(-0.5 * (across / width) ** 2), 0
        )
        k /= max(float(k.sum()), 1e-6)
        # Scale so that a plume downwind of a long burning front has depth about 1.
        self.kernel = (k * (length_px / 3.0)).astype(np.float32)
        #: Coarse arrivals in order, and the plumes of the last few burning sets (see field).
        self._order_s = np.sort(self.arrival, axis=None)
        self._plumes: dict[int, np.ndarray] = {}

    def field(self, t_s: float) -> np.ndarray:
        """Optical depth at ``t_s``, float32 (n, n) on the grid of :attr:`raster_to_world`.

        Every emitting cell decays with the same ``exp(-t / emit_tau_s)``, so the plume of the
        ``k`` cells burning by ``t`` (the ``k`` earliest arrivals, last one ``a_k``) is
        ``exp(-(t - a_k) / tau) * P_k`` with ``P_k`` the plume at ``t = a_k``: one filter per
        newly burning cell (about one frame in ten at 9 Hz) instead of one per frame, the same
        for any order of queries.
        """
        t32 = np.float32(t_s)
        k = int(np.searchsorted(self._order_s, t32, side="right"))
        if k == 0:
            return np.zeros_like(self.arrival)
        a_k = self._order_s[k - 1]
        plume = self._plumes.get(k)
        if plume is None:
            age = a_k - self.arrival  # >= 0 on the k burning cells
            src = np.where(age >= 0, np.exp(-np.maximum(age, 0) / self.emit_tau_s), 0)
            plume = cv2.filter2D(
                src.astype(np.float32), cv2.CV_32F, self.kernel, borderType=cv2.BORDER_CONSTANT
            )
            if len(self._plumes) >= self._PLUMES_KEPT:
                self._plumes.pop(next(iter(self._plumes)))
            self._plumes[k] = plume
        return plume * np.float32(math.exp(-(float(t32) - float(a_k)) / self.emit_tau_s))


def turbulence_tile(rng: np.random.Generator) -> np.ndarray:
    """Tileable-by-wrap multiplicative plume texture, float32 (256, 256), mean about 1."""
    tile = 0.5 * smooth_noise(rng, 256, 10.0) + 0.25 * smooth_noise(rng, 256, 4.0)
    return np.clip(1.0 + 0.8 * tile, 0.15, 2.5).astype(np.float32)


def composite_smoke(
    img: np.ndarray,
    h_world_to_px: np.ndarray,
    depth: np.ndarray,
    depth_to_world: np.ndarray,
    turbulence: np.ndarray,
    scn: Scenario,
    t_s: float,
) -> None:
    """Blend smoke over the BGR image ``img`` in place.

    Parameters
    ----------
    img : ndarray (H, W, 3) uint8
    h_world_to_px : ndarray (3, 3)
        Ground -> image homography of the camera.
    depth, depth_to_world : from :meth:`SmokeModel.field` and its raster-to-world matrix.
    turbulence : the tile of :func:`turbulence_tile` repeated 2 x 2
        (``sim.appearance.periodic_tile_view``: a plain warp instead of a wrapping one).
    """
    h, w = img.shape[:2]
    sw, sh = coarse_size((w, h), 8)
    # Full-resolution pixel -> low-resolution pixel (pixel-centre convention).
    down = np.array([[1 / 8, 0, 1 / 16 - 0.5], [0, 1 / 8, 1 / 16 - 0.5], [0, 0, 1.0]])
    small = warp_to_camera(depth, down @ h_world_to_px @ depth_to_world, (sw, sh))
    # Turbulent texture anchored to the air mass: it drifts with the wind.
    wind = scn.wind_mps * np.array([math.cos(scn.wind_dir_rad), math.sin(scn.wind_dir_rad)])
    c = _TURB_CELL_M
    tile_to_world = np.array([[c, 0, wind[0] * t_s], [0, -c, wind[1] * t_s], [0, 0, 1.0]])
    src, m, wrap = periodic_tile_view(turbulence, down @ h_world_to_px @ tile_to_world, (sw, sh))
    turb = warp_to_camera(src, m, (sw, sh), wrap=wrap)
    optical = small * turb * np.float32(2.5 * scn.smoke_density)
    alpha = 1.0 - np.exp(-optical) * np.float32(1.0 - 0.12 * scn.smoke_density)
    if float(alpha.max()) < 3.0 / 255:
        return
    a8_small = np.clip(alpha * 255.0, 0, 242).astype(np.uint8)
    a8 = enlarge(a8_small, (w, h), 8)
    # Blend only inside the smoky part of the image (opacity of at least about 1 %): all of it
    # when every coarse opacity is (bilinear enlarging never goes below the smallest).
    if int(a8_small.min()) >= 3:
        x, y, bw, bh = 0, 0, w, h
    else:
        x, y, bw, bh = cv2.boundingRect(cv2.compare(a8, 3, cv2.CMP_GE))
    if bw == 0 or bh == 0:
        return
    blend_towards_grey(img[y : y + bh, x : x + bw], a8[y : y + bh, x : x + bw], SMOKE_GREY)
