"""The ground: field patchwork, fuel multipliers, road, rocks, tree rows, terrain and sun.

Everything here is a pure function of ``(scenario, seed)`` producing rasters on a north-up
grid centred on the world origin (:class:`Grid`). Two resolutions: the fuel raster at
``scenario.cell_m`` (the fire model's grid) and the appearance rasters (RGB colour, thermal
ambient temperature) twice as fine, so that a camera at 100-150 m sees field, rock and road
edges that are sharper than the thermal optics can resolve.

Appearance knobs: ``veg_tint`` (colour gain of every field type and tree crown),
``texture_scale`` (size of the fine grain, tone patches and crop rows) and ``sun_elev_deg``
(with a value, tree rows and rocks cast shadows away from the sun and terrain shading deepens
as the sun gets lower; None keeps the nominal, shadowless look).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from .scenarios import Scenario

__all__ = [
    "AMBIENT_CODE_K",
    "AMBIENT_CODE_ZERO",
    "FIELD_TYPES",
    "ROCK_HEIGHT_M",
    "SHADOW_COOLING_CODE",
    "SHADOW_GAIN_BGR",
    "TREE_HEIGHT_M",
    "Grid",
    "Landscape",
    "add_tree_shadows",
    "apply_shadow",
    "build_landscape",
    "fine_grain",
    "road_line_m",
    "rock_shadow_mask",
    "shadow_offset_px",
    "smooth_noise",
    "terrain_shading_gain",
]

#: Field types: (name, spread multiplier, BGR colour, thermal offset K). Dry grass spreads
#: fastest and is warm in the sun; forest spreads slowest and is cool (shade, transpiration).
FIELD_TYPES: tuple[tuple[str, float, tuple[int, int, int], float], ...] = (
    ("grass", 1.25, (92, 168, 176), 3.0),
    ("crop", 1.0, (70, 150, 120), 0.5),
    ("stubble", 1.1, (110, 175, 205), 4.0),
    ("shrub", 0.85, (60, 120, 95), -0.5),
    ("forest", 0.7, (45, 92, 60), -2.5),
)

#: Heights that cast shadows under a low sun: tree rows (hedgerows) and rocks.
TREE_HEIGHT_M = 8.0
ROCK_HEIGHT_M = 1.0

#: Appearance ambient temperature code: ``K = ambient_K + (code - ZERO) * CODE_K``.
AMBIENT_CODE_ZERO = 64
AMBIENT_CODE_K = 0.25


@dataclass(frozen=True)
class Grid:
    """A square north-up raster centred on the world origin.

    Pixel ``(row, col)`` has its centre at ``x = x0 + (col + 0.5) * cell``,
    ``y = -x0 - (row + 0.5) * cell`` with ``x0 = -size_m / 2``.
    """

    size_px: int
    cell_m: float

    @property
    def half_m(self) -> float:
        return 0.5 * self.size_px * self.cell_m

    def pixel_to_world_affine(self) -> np.ndarray:
        """3x3 float64 matrix mapping raster ``(col, row, 1)`` to world ``(x, y, 1)``."""
        c, h = self.cell_m, self.half_m
        return np.array([[c, 0.0, -h + 0.5 * c], [0.0, -c, h - 0.5 * c], [0.0, 0.0, 1.0]])

    def world_to_pixel(self, xy_m: np.ndarray) -> np.ndarray:
        """(N, 2) world metres -> (N, 2) fractional ``(col, row)``."""
        xy = np.asarray(xy_m, dtype=np.float64)
        return np.column_stack(
            [
                (xy[:, 0] + self.half_m) / self.cell_m - 0.5,
                (self.half_m - xy[:, 1]) / self.cell_m - 0.5,
            ]
        )

    def pixel_to_world(self, cr: np.ndarray) -> np.ndarray:
        """(N, 2) fractional ``(col, row)`` -> (N, 2) world metres."""
        cr = np.asarray(cr, dtype=np.float64)
        return np.column_stack(
            [
                (cr[:, 0] + 0.5) * self.cell_m - self.half_m,
                self.half_m - (cr[:, 1] + 0.5) * self.cell_m,
            ]
        )


@dataclass(frozen=True)
class Landscape:
    """Rasters of the ground.

    Attributes
    ----------
    fuel_grid, appearance_grid : Grid
    fuel_mult : ndarray (N, N) float32
        Spread-rate multiplier (1 = nominal fuel, 0 = does not burn).
    bgra : ndarray (2N, 2N, 4) uint8
        Unburned ground colour in OpenCV BGR order, with the ambient code as a fourth channel:
        the RGB camera warps all four in one call (OpenCV vectorises four-channel bilinear
        warps and not three-channel ones; the colour comes out bit for bit the same, faster).
    ambient_code : ndarray (2N, 2N) uint8
        Ground temperature code, see :data:`AMBIENT_CODE_ZERO` (contiguous, for the thermal
        camera's one-channel warp).
    """

    fuel_grid: Grid
    appearance_grid: Grid
    fuel_mult: np.ndarray
    bgra: np.ndarray
    ambient_code: np.ndarray

    @property
    def bgr(self) -> np.ndarray:
        """Unburned ground colour, (2N, 2N, 3) uint8 BGR: a view of :attr:`bgra`."""
        return self.bgra[..., :3]


def smooth_noise(rng: np.random.Generator, size_px: int, scale_px: float) -> np.ndarray:
    """Zero-mean unit-std smooth noise, (size_px, size_px) float32, correlation ~ ``scale_px``."""
    k = max(2, math.ceil(size_px / max(scale_px, 1.0))) + 3
    coarse = rng.standard_normal((k, k)).astype(np.float32)
    big = cv2.resize(
        coarse, (k * size_px // (k - 3), k * size_px // (k - 3)), interpolation=cv2.INTER_CUBIC
    )
    off = (big.shape[0] - size_px) // 2
    out = big[off : off + size_px, off : off + size_px]
    return (out - out.mean()) / max(float(out.std()), 1e-6)


def fine_grain(noise: np.ndarray, texture_scale: float) -> np.ndarray:
    """Fine brightness grain of vegetation: white ``noise`` blurred to ~0.35 m x texture_scale.

    The amplitude does not depend on the grain size (a finer or coarser grain is rescaled to
    the standard deviation of the nominal one).
    """
    grain = cv2.GaussianBlur(noise, (0, 0), 0.7) * 2.2
    if texture_scale != 1.0:
        scaled = cv2.GaussianBlur(noise, (0, 0), 0.7 * texture_scale)
        grain = scaled * np.float32(float(grain.std()) / max(float(scaled.std()), 1e-6))
    return grain


def terrain_shading_gain(sun_elev_deg: float | None) -> float:
    """Relative brightness change per unit of terrain slope shading.

    A slope's irradiance varies as ``sin(elev) + cos(elev) * slope``, so its relative variation
    grows as ``1 / tan(elev)``: nominal (0.06) at 45 degrees or with no sun elevation given,
    capped at 3x for a sun below about 18 degrees.
    """
    if sun_elev_deg is None:
        return 0.06
    return 0.06 * min(3.0, 1.0 / math.tan(math.radians(sun_elev_deg)))


def shadow_offset_px(
    sun_az_deg: float, sun_elev_deg: float, height_m: float, grid: Grid
) -> tuple[float, float]:
    """Raster ``(dcol, drow)`` from an object's foot to the tip of its shadow.

    The shadow of an object ``height_m`` tall points away from the sun and is
    ``height_m / tan(elevation)`` long (rows grow southwards).
    """
    length_px = height_m / math.tan(math.radians(sun_elev_deg)) / grid.cell_m
    az = math.radians(sun_az_deg)
    return (-length_px * math.cos(az), length_px * math.sin(az))


def rock_shadow_mask(
    n: int,
    centres_px: np.ndarray,
    axes_px: np.ndarray,
    angles_deg: np.ndarray,
    offset_px: tuple[float, float],
) -> np.ndarray:
    """uint8 (n, n) mask (255) of the ground shaded by the rocks, the rocks themselves left out.

    Each rock's elliptical outline swept by ``offset_px`` away from the sun: the convex hull of
    the ellipse at the rock and at the shadow's tip.
    """
    mask = np.zeros((n, n), np.uint8)
    dc, dr = offset_px
    shift = np.array([round(dc), round(dr)], np.int32)
    rocks = list(
        zip(
            np.asarray(centres_px, int).tolist(),
            np.asarray(axes_px, int).tolist(),
            np.asarray(angles_deg, float).tolist(),
            strict=True,
        )
    )
    for centre, axes, ang in rocks:
        outline = cv2.ellipse2Poly(tuple(centre), tuple(axes), round(ang), 0, 360, 20)
        hull = cv2.convexHull(np.concatenate([outline, outline + shift]))
        cv2.fillConvexPoly(mask, hull, 255)
    for centre, axes, ang in rocks:
        # The rock's own (antialiased) outline, one pixel wider, stays sunlit.
        cv2.ellipse(mask, tuple(centre), tuple(axes), ang, 0, 360, 0, -1)
        cv2.ellipse(mask, tuple(centre), tuple(axes), ang, 0, 360, 0, 2)
    return mask


def add_tree_shadows(
    mask: np.ndarray, crowns: list[tuple[tuple[int, int], int]], offset_px: tuple[float, float]
) -> None:
    """Add to ``mask`` (in place) the shadows of tree crowns ``(centre_px, radius_px)``.

    A crown's disc swept from its foot to ``offset_px`` away from the sun; the crowns
    themselves (sunlit from above) are left out.
    """
    dc, dr = offset_px
    for (cx, cy), r in crowns:
        tip = (round(cx + dc), round(cy + dr))
        cv2.circle(mask, tip, r, 255, -1)
        cv2.line(mask, (cx, cy), tip, 255, 2 * r + 1)
    for ctr, r in crowns:
        cv2.circle(mask, ctr, r, 0, -1)


#: Shaded ground is lit by the blue sky only: BGR gains in a shadow.
SHADOW_GAIN_BGR = (0.55, 0.46, 0.42)
#: Shaded ground is slightly cooler (in ambient code steps of AMBIENT_CODE_K: 1 K).
SHADOW_COOLING_CODE = 4


def apply_shadow(bgr: np.ndarray, ambient_code: np.ndarray, mask: np.ndarray) -> None:
    """Darken (bluish: sky light only) and slightly cool the ground under ``mask``, in place."""
    dark = cv2.multiply(bgr, (*SHADOW_GAIN_BGR, 0.0))
    cv2.copyTo(dark, mask, bgr)
    cv2.subtract(ambient_code, SHADOW_COOLING_CODE, dst=ambient_code, mask=mask)


def road_line_m(scn: Scenario) -> tuple[np.ndarray, np.ndarray] | None:
    """The road as ``(point_m, unit_direction)`` in world metres, or None without a road."""
    if scn.road_width_m <= 0.0:
        return None
    th = scn.wind_dir_rad
    hx, hy = scn.head_xy_m
    p = np.array([hx + scn.road_ahead_m * math.cos(th), hy + scn.road_ahead_m * math.sin(th)])
    ang = th + math.pi / 2 + math.radians(scn.road_angle_deg)
    return p, np.array([math.cos(ang), math.sin(ang)])


def _field_layout(scn: Scenario, rng: np.random.Generator, grid: Grid) -> tuple[np.ndarray, list]:
    """Field-type id raster (uint8) on ``grid`` and the field polygons (pixel coordinates)."""
    n = grid.size_px
    ids = np.zeros((n, n), np.uint8)
    cell_px = scn.field_size_m / grid.cell_m
    rot = rng.uniform(0, math.pi / 2)
    m = math.ceil(1.5 * n / cell_px) + 2
    # A rotated, jittered lattice of quadrilateral fields covering the raster.
    jit = rng.uniform(-0.3, 0.3, size=(m + 1, m + 1, 2)) * cell_px
    idx = np.arange(m + 1) - m / 2
    gu, gv = np.meshgrid(idx * cell_px, idx * cell_px)
    pu = gu + jit[..., 0]
    pv = gv + jit[..., 1]
    cr, sr = math.cos(rot), math.sin(rot)
    px = n / 2 + cr * pu - sr * pv
    py = n / 2 + sr * pu + cr * pv
    weights = np.array([0.3, 0.25, 0.15, 0.18, 0.12])
    polys = []
    types = rng.choice(len(FIELD_TYPES), size=(m, m), p=weights)
    for i in range(m):
        for j in range(m):
            quad = np.array(
                [
                    [px[i, j], py[i, j]],
                    [px[i, j + 1], py[i, j + 1]],
                    [px[i + 1, j + 1], py[i + 1, j + 1]],
                    [px[i + 1, j], py[i + 1, j]],
                ]
            )
            if (
                quad[:, 0].max() < 0
                or quad[:, 1].max() < 0
                or quad[:, 0].min() > n
                or quad[:, 1].min() > n
            ):
                continue
            cv2.fillPoly(
                ids, [np.round(quad * 16).astype(np.int32)], int(types[i, j]), cv2.LINE_8, 4
            )
            polys.append((quad, int(types[i, j])))
    return ids, polys


def build_landscape(scn: Scenario, seed: int) -> Landscape:
    """Build every ground raster for ``(scn, seed)``; deterministic across processes."""
    rng = np.random.default_rng([int(seed) & 0xFFFFFFFF, 0x1A2D])
    n_fuel = round(scn.domain_m / scn.cell_m)
    fuel_grid = Grid(n_fuel, scn.cell_m)
    app = Grid(2 * n_fuel, scn.cell_m / 2)
    n = app.size_px
    ids, polys = _field_layout(scn, rng, app)

    # --- fuel -------------------------------------------------------------------------
    mult_lut = np.array(
        [1.0 + scn.fuel_type_contrast * (t[1] - 1.0) for t in FIELD_TYPES], np.float32
    )
    fuel = mult_lut[ids[::2, ::2]]
    fuel *= 1.0 + scn.fuel_variation * np.clip(
        smooth_noise(rng, n_fuel, scn.fuel_scale_m / scn.cell_m) / 2.0, -1, 1
    )

    # --- colour and temperature per field type, modulated by terrain shading -----------
    contrast = scn.texture_contrast
    tint = np.array(scn.veg_tint)
    mean_bgr = np.mean([t[2] for t in FIELD_TYPES], axis=0)
    lut_bgr = np.array([mean_bgr + contrast * (np.array(t[2]) - mean_bgr) for t in FIELD_TYPES])
    lut_bgr = np.clip(lut_bgr * tint, 10, 245)
    lut_k = np.array([t[3] for t in FIELD_TYPES], np.float32)
    height = smooth_noise(rng, n // 8, 300.0 / (8 * app.cell_m))
    gy, gx = np.gradient(height)
    az = math.radians(scn.sun_az_deg)
    # Sun-facing slopes (gradient of height towards the sun; rows grow southwards) are warmer.
    shade_small = np.clip(
        0.6 * (gx * math.cos(az) - gy * math.sin(az)) / (np.std(gx) + 1e-6), -2, 2
    )
    tex = scn.texture_scale
    tone_small = smooth_noise(rng, n // 4, 25.0 * tex / (4 * app.cell_m))
    shade_small = cv2.resize(
        shade_small.astype(np.float32), (n // 4, n // 4), interpolation=cv2.INTER_LINEAR
    )
    # Crop rows: stripes inside crop fields, a classic strong non-fire edge texture.
    rows_ang = rng.uniform(0, math.pi)
    k_px = 2 * math.pi / (4.0 * tex / app.cell_m)  # 4 m row spacing (x texture_scale)
    half = np.arange(0, n, 2, dtype=np.float32)
    stripes = np.sin(
        (half[None, :] * np.float32(k_px * math.cos(rows_ang)))
        + (half[:, None] * np.float32(k_px * math.sin(rows_ang)))
    )
    stripes = cv2.resize(stripes, (n, n), interpolation=cv2.INTER_LINEAR)
    crop = (ids == 1).astype(np.float32)
    tile = fine_grain(rng.normal(0.0, 1.0, (512, 512)).astype(np.float32), tex)
    # Brightness modulation: terrain shading, tone patches, fine grain, crop rows.
    light_small = 1.0 + terrain_shading_gain(scn.sun_elev_deg) * shade_small + 0.07 * tone_small
    light = cv2.resize(light_small, (n, n), interpolation=cv2.INTER_LINEAR)
    light += 0.05 * cv2.repeat(tile, n // 512, n // 512)
    light += (0.12 * contrast) * stripes * crop
    del stripes, crop
    chans = []
    for c in range(3):
        lut = np.clip(lut_bgr[:, c], 0, 255).astype(np.uint8)
        base = cv2.LUT(ids, np.concatenate([lut, np.zeros(256 - len(lut), np.uint8)]))
        chans.append(cv2.multiply(base, light, dtype=cv2.CV_8U))
    bgr_u8 = cv2.merge(chans)
    del chans, light
    amb_small = (scn.sun_heating_K * 0.5) * shade_small + 0.8 * tone_small
    amb_small = cv2.resize(amb_small / AMBIENT_CODE_K, (n, n), interpolation=cv2.INTER_LINEAR)
    code_lut = np.clip(AMBIENT_CODE_ZERO + lut_k / AMBIENT_CODE_K, 0, 255).astype(np.uint8)
    base = cv2.LUT(ids, np.concatenate([code_lut, np.zeros(256 - len(code_lut), np.uint8)]))
    amb_code = cv2.add(base, amb_small, dtype=cv2.CV_8U)

    # Tree rows along field edges: dark, cool crowns.
    crowns: list[tuple[tuple[int, int], int]] = []
    if polys and scn.tree_rows > 0:
        picks = rng.choice(len(polys), size=min(scn.tree_rows, len(polys)), replace=False)
        for k in picks:
            quad = polys[k][0]
            e = int(rng.integers(0, 4))
            p0, p1 = quad[e], quad[(e + 1) % 4]
            length = float(np.hypot(*(p1 - p0)))
            step = rng.uniform(5.0, 7.0) / app.cell_m
            for s in np.arange(0.0, length, step):
                c = p0 + (p1 - p0) * (s / max(length, 1e-6)) + rng.normal(0, 0.4 / app.cell_m, 2)
                r = int(rng.uniform(1.8, 3.4) / app.cell_m)
                g = int(rng.integers(70, 100))
                ctr = (int(c[0]), int(c[1]))
                crown = tuple(int(g * f * t) for f, t in zip((0.5, 1.0, 0.55), tint, strict=True))
                cv2.circle(bgr_u8, ctr, r, crown, -1, cv2.LINE_AA)
                cv2.circle(amb_code, ctr, r, AMBIENT_CODE_ZERO - 8, -1)
                crowns.append((ctr, r))

    # Rocks: grey, sun-heated: hot-but-not-fire thermal distractors.
    k = scn.rock_count
    centres = rng.integers(0, n, (k, 2))
    axes_px = np.column_stack([rng.uniform(0.6, 3.0, k), rng.uniform(0.5, 2.2, k)]) / app.cell_m
    angles = rng.uniform(0, 180, k)
    greys = rng.integers(115, 185, k)
    heat = scn.rock_heating_K * rng.uniform(0.6, 1.2, k)
    codes = np.clip(AMBIENT_CODE_ZERO + heat / AMBIENT_CODE_K, 0, 255).astype(int)
    for i in range(k):
        c = (int(centres[i, 0]), int(centres[i, 1]))
        axes = (int(axes_px[i, 0]), int(axes_px[i, 1]))
        g = int(greys[i])
        cv2.ellipse(
            bgr_u8, c, axes, float(angles[i]), 0, 360, (g, g, int(g * 1.02)), -1, cv2.LINE_AA
        )
        cv2.ellipse(amb_code, c, axes, float(angles[i]), 0, 360, int(codes[i]), -1)
    if scn.sun_elev_deg is not None:
        az, elev = scn.sun_az_deg, scn.sun_elev_deg
        shadow = rock_shadow_mask(
            n, centres, axes_px.astype(int), angles, shadow_offset_px(az, elev, ROCK_HEIGHT_M, app)
        )
        add_tree_shadows(shadow, crowns, shadow_offset_px(az, elev, TREE_HEIGHT_M, app))
        apply_shadow(bgr_u8, amb_code, shadow)

    # The road: asphalt with light dirt shoulders; stops (or slows) the fire.
    road = road_line_m(scn)
    if road is not None:
        p, d = road
        far = 2.0 * scn.domain_m
        ends = np.array([p - far * d, p + far * d])
        for g_, width_m, colour, heat in (
            (app, scn.road_width_m + 3.0, (150, 175, 190), 6.0),
            (app, scn.road_width_m, (88, 88, 92), scn.road_heating_K),
        ):
            cr = np.round(g_.world_to_pixel(ends) * 16).astype(np.int64)
            pts = [tuple(int(v) for v in cr[0]), tuple(int(v) for v in cr[1])]
            w_px = max(1, round(width_m / g_.cell_m))
            cv2.line(bgr_u8, pts[0], pts[1], colour, w_px, cv2.LINE_AA, 4)
            code = int(np.clip(AMBIENT_CODE_ZERO + heat / AMBIENT_CODE_K, 0, 255))
            cv2.line(amb_code, pts[0], pts[1], code, w_px, cv2.LINE_8, 4)
        road_mask = np.zeros((n_fuel, n_fuel), np.uint8)
        cr = np.round(fuel_grid.world_to_pixel(ends) * 16).astype(np.int64)
        # One cell wider than the asphalt so that no straight ray can cross between samples.
        w_px = max(2, math.ceil(scn.road_width_m / scn.cell_m) + 1)
        cv2.line(
            road_mask,
            tuple(int(v) for v in cr[0]),
            tuple(int(v) for v in cr[1]),
            1,
            w_px,
            cv2.LINE_8,
            4,
        )
        fuel[road_mask > 0] = scn.road_fuel_mult

    return Landscape(
        fuel_grid=fuel_grid,
        appearance_grid=app,
        fuel_mult=np.ascontiguousarray(fuel, dtype=np.float32),
        bgra=cv2.merge([*cv2.split(bgr_u8), amb_code]),
        ambient_code=np.ascontiguousarray(amb_code),
    )
