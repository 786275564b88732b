"""How real sensors and fires vary in look: small pure functions behind the scenario knobs.

The sensor rig (``sim.sensors``) calls these; each one models one effect a perception stage
tuned to a single renderer's look could trip on:

- heated ground beyond the front (:func:`ground_heat_counts`), leaning the way the halo does;
- white/grey ash on burned-out ground (:func:`ash_cover_tile`), brighter than vegetation;
- exposure and gamma of the RGB camera (:func:`tone_lut`);
- a misaligned RGB boresight (:func:`boresight_error_homography`) and another RGB resolution
  (:func:`scaled_intrinsics`);
- the direction a downwind lean takes in a nadir image (:func:`lean_direction_px`).

Every function returns None (or its input) when its knob is at the default, so that the
default rendering path is exactly the nominal one.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from pipeline.camera import CameraIntrinsics

__all__ = [
    "ash_cover_tile",
    "blend_towards_grey",
    "boresight_error_homography",
    "ground_heat_counts",
    "lean_direction_px",
    "periodic_noise",
    "periodic_tile_view",
    "scaled_intrinsics",
    "tone_lut",
]


def lean_direction_px(direction_rad: float, yaw_rad: float) -> tuple[float, float]:
    """Unit image vector ``(dx, dy)`` (x right, y down) of a world direction, nadir camera.

    With yaw ``psi`` the image top points along ``(cos psi, sin psi)`` and the image right along
    ``(sin psi, -cos psi)``, so a world direction ``d`` shows as ``(-sin(d - psi), -cos(d - psi))``.
    """
    rel = direction_rad - yaw_rad
    return (-math.sin(rel), -math.cos(rel))


def ground_heat_counts(
    burned_u8: np.ndarray,
    gsd_m: float,
    heat_counts: float,
    decay_m: float,
    lean: float,
    lean_dir_px: tuple[float, float],
) -> np.ndarray | None:
    """Excess of unburned ground heated by the fire next to it, float32 counts, or None.

    Radiation and hot gas from the flames heat the ground just beyond the burned region:
    ``heat_counts * exp(-d / decay_m)`` at a distance ``d`` outside it, stronger downwind, by
    ``max(0, 1 + lean * cos(angle between the outward direction and lean_dir_px))``. The
    outward direction is the gradient of the distance to the burned region (a unit vector
    outside it), taken along ``lean_dir_px`` with one 3x3 directional Sobel filter. The smooth
    field is computed at half resolution (about 1 ms a frame); it is zero on burned ground.

    Parameters
    ----------
    burned_u8 : ndarray (H, W) uint8
        255 on burning or burned ground (``arrival <= t``), 0 elsewhere.
    """
    if heat_counts <= 0 or not cv2.countNonZero(burned_u8):
        return None
    h, w = burned_u8.shape
    small = cv2.resize(burned_u8, (w // 2, h // 2), interpolation=cv2.INTER_AREA)
    outside = cv2.compare(small, 127, cv2.CMP_LE)
    d_half = cv2.distanceTransform(outside, cv2.DIST_L2, cv2.DIST_MASK_5)  # half pixels
    ux, uy = lean_dir_px
    sobel_x = np.array([[-1, 0, 1], [-2, 0, 2], [-1, 0, 1]], np.float32)
    kernel = (ux * sobel_x + uy * sobel_x.T) * np.float32(1.0 / 8.0)
    cos_out = cv2.filter2D(d_half, cv2.CV_32F, kernel, borderType=cv2.BORDER_REPLICATE)
    lean_factor = cv2.max(cos_out * np.float32(lean) + np.float32(1.0), 0.0)
    # The edge lies half a (half-resolution) pixel outside the last burned pixel centre.
    decay = cv2.exp((d_half - np.float32(0.5)) * np.float32(-2.0 * gsd_m / decay_m))
    heat = cv2.resize(
        cv2.multiply(decay, lean_factor, scale=float(heat_counts)),
        (w, h),
        interpolation=cv2.INTER_LINEAR,
    )
    return cv2.bitwise_and(heat, heat, mask=cv2.bitwise_not(burned_u8))


def periodic_noise(rng: np.random.Generator, size_px: int, scale_px: float) -> np.ndarray:
    """Zero-mean unit-std smooth noise that tiles seamlessly, float32 (size_px, size_px).

    White noise low-passed by a Gaussian of ``scale_px`` in the Fourier domain, so it wraps
    without seams (a pattern anchored to the ground can repeat it across the whole domain).
    """
    white = rng.standard_normal((size_px, size_px))
    f = np.fft.fftfreq(size_px)[:, None] ** 2 + np.fft.rfftfreq(size_px)[None, :] ** 2
    smooth = np.fft.irfft2(
        np.fft.rfft2(white) * np.exp(-2.0 * math.pi**2 * scale_px**2 * f), s=white.shape
    )
    return ((smooth - smooth.mean()) / max(float(smooth.std()), 1e-12)).astype(np.float32)


#: The ash cover tile: cell size (m) and the patch sizes of its two octaves (m).
ASH_CELL_M = 0.5
_ASH_TILE_PX = 1024
_ASH_SCALES_M = (2.5, 0.7)


def ash_cover_tile(rng: np.random.Generator, ash_frac: float) -> np.ndarray | None:
    """Ash cover (0-255) of burned-out ground on a seamless ground tile, uint8, or None.

    White and grey ash lies in patches where fuel burned out completely: smooth noise (patches
    of a few metres with ragged edges) thresholded so that ``ash_frac`` of the tile is covered,
    with soft patch edges. The tile has :data:`ASH_CELL_M` cells.
    """
    if ash_frac <= 0:
        return None
    n = _ASH_TILE_PX
    noise = 0.85 * periodic_noise(rng, n, _ASH_SCALES_M[0] / ASH_CELL_M) + 0.5 * periodic_noise(
        rng, n, _ASH_SCALES_M[1] / ASH_CELL_M
    )
    thr = float(np.quantile(noise, 1.0 - min(ash_frac, 1.0)))
    soft = 0.3 * float(noise.std())
    cover = np.clip((noise - thr) / soft + 0.5, 0.0, 1.0)
    return np.round(cover * 255.0).astype(np.uint8)


def periodic_tile_view(
    tile2x2: np.ndarray, tile_to_dst: np.ndarray, size: tuple[int, int]
) -> tuple[np.ndarray, np.ndarray, bool]:
    """How to warp a seamless tile, repeated over the plane, into a ``size = (w, h)`` image.

    ``tile2x2`` is the tile repeated 2 x 2 (period ``n`` = half its side) and ``tile_to_dst``
    maps tile pixels to destination pixels. Returns ``(src, matrix, wrap)`` for
    :func:`sim.sensors.warp_to_camera`: the 2 x 2 repetition shifted by whole periods to cover
    the destination (a plain warp, several times faster than ``BORDER_WRAP``), or the tile
    itself with ``wrap=True`` when the destination does not fit in it (always fits: a
    destination less than one period across).
    """
    n = tile2x2.shape[0] // 2
    w, h = size
    corners = np.array([[-0.5, -0.5, 1.0], [w - 0.5, -0.5, 1.0], [-0.5, h - 0.5, 1.0],
                        [w - 0.5, h - 0.5, 1.0]])  # fmt: skip
    uvw = corners @ np.linalg.inv(tile_to_dst).T
    uv = uvw[:, :2] / uvw[:, 2:]
    lo = np.floor(uv.min(axis=0) / n) * n
    if np.all(uv.max(axis=0) - lo < 2 * n - 2):
        shift = np.array([[1.0, 0.0, lo[0]], [0.0, 1.0, lo[1]], [0.0, 0.0, 1.0]])
        return tile2x2, tile_to_dst @ shift, False
    return tile2x2[:n, :n], tile_to_dst, True


def tone_lut(exposure: float, gamma: float) -> np.ndarray | None:
    """256-entry uint8 lookup table of the RGB camera's exposure and gamma, or None (identity).

    ``out = 255 * min(1, exposure * in / 255) ** gamma``: over-exposure saturates at 255,
    under-exposure crushes contrast into fewer levels; gamma > 1 darkens the mid-tones.
    """
    if exposure == 1.0 and gamma == 1.0:
        return None
    x = np.minimum(1.0, exposure * np.arange(256) / 255.0)
    return np.clip(np.round(255.0 * x**gamma), 0, 255).astype(np.uint8)


def boresight_error_homography(
    intr: CameraIntrinsics, shift_px: tuple[float, float], rot_deg: float
) -> np.ndarray | None:
    """Nominal RGB pixels -> actual RGB pixels of a slightly misaligned camera, 3x3, or None.

    A small pointing error shifts the image nearly uniformly (``focal * angle`` pixels), and a
    roll error rotates it about its centre: rotation by ``rot_deg`` (counter-clockwise as
    displayed, y down) about the image centre, then the shift ``(dx, dy)``.
    """
    dx, dy = (float(v) for v in shift_px)
    if dx == 0.0 and dy == 0.0 and rot_deg == 0.0:
        return None
    c, s = math.cos(math.radians(rot_deg)), math.sin(math.radians(rot_deg))
    cx, cy = intr.cx_px, intr.cy_px
    return np.array(
        [
            [c, s, cx - c * cx - s * cy + dx],
            [-s, c, cy + s * cx - c * cy + dy],
            [0.0, 0.0, 1.0],
        ]
    )


def scaled_intrinsics(intr: CameraIntrinsics, scale: float) -> CameraIntrinsics:
    """The same camera at another resolution (same field of view); ``intr`` itself at 1."""
    if scale == 1.0:
        return intr
    return CameraIntrinsics(
        width_px=max(1, round(intr.width_px * scale)),
        height_px=max(1, round(intr.height_px * scale)),
        hfov_rad=intr.hfov_rad,
    )


def blend_towards_grey(roi: np.ndarray, alpha_u8: np.ndarray, grey: float) -> None:
    """``roi = roi * (255 - a) / 255 + grey * a / 255`` in place, per channel, in uint8.

    Parameters
    ----------
    roi : ndarray (H, W, 3) uint8
        A view into an image, blended in place.
    alpha_u8 : ndarray (H, W) uint8
        Opacity of the grey, 255 = opaque.
    grey : float
        Grey level (0-255) blended towards.

    Notes
    -----
    The per-opacity terms (``255 - a`` and the grey's share ``round(grey * a / 255)``) are
    taken on one channel and then replicated: bit-identical to taking them on three (both
    element-wise operations round alike in their vector body and scalar tail), at a third of
    the cost. The product stays a ``cv2.multiply`` of the same shapes: its rounding differs
    between its vector body and its scalar tail, so no table can replace it bit for bit.
    """
    inv3 = cv2.cvtColor(cv2.bitwise_not(alpha_u8), cv2.COLOR_GRAY2BGR)
    share3 = cv2.cvtColor(cv2.convertScaleAbs(alpha_u8, alpha=grey / 255.0), cv2.COLOR_GRAY2BGR)
    cv2.multiply(roi, inv3, dst=roi, scale=1 / 255)
    cv2.add(roi, share3, dst=roi)
