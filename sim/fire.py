"""Fire spread: an arrival-time raster from elliptical (Huygens) growth over heterogeneous fuel.

Model. With constant wind the fire from a point ignition is the Anderson/Richards ellipse:
length-to-breadth ``LB(U)`` (Anderson 1983), the ignition at the rear focus, head rate
``R_h = base + gain * U``, so the rate of spread in a direction ``phi`` from the wind is the
focal polar form of that ellipse::

    R(phi) = R_h (1 - e) / (1 - e cos phi),      e = sqrt(1 - 1 / LB^2)

In heterogeneous fuel with spread multiplier ``m(x)`` the arrival time along the straight ray
from an ignition ``s`` (ignited at ``t_s``) is ``t_s + (1 / R(phi)) * integral of 1/m dl``.
Fronts in real fuel are not smooth: an optional smooth random displacement of the front
(``front_roughness_m``, length scale ``roughness_scale_m``, tapered to zero near the
ignition) adds ``rough(x) / R(phi)`` to the arrival time, fingers and bays of a few metres.
Without it the model is exact for uniform fuel (it reproduces the analytic ellipse); it
slows the front through slow fuel, delays it across a road with a small multiplier and stops
it at a road with ``m = 0``. Rays do not bend around slow patches (a straight-ray Huygens
approximation: a front does not wrap around a slow patch or the end of a barrier, it is
delayed behind it); several ignitions (spot fires) combine by taking the earliest arrival.

Computation, all in compiled OpenCV/numpy: resample the slowness raster onto a polar grid
around the ignition (``cv2.remap``), cumulative-sum along each ray (float64), divide by
``R(phi)`` per ray, resample back onto the Cartesian grid. About 0.2-0.4 s per ignition for
a 2 km x 2 km domain at 1 m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from .landscape import Grid
from .scenarios import Scenario

__all__ = [
    "NEVER_S",
    "Ignition",
    "arrival_time_s",
    "ignitions",
    "spread_rate_mps",
]

#: Arrival time stored for cells the fire never reaches (finite so that interpolation works).
NEVER_S = 1.0e6

_MAX_SLOWNESS = 1.0e3  # a multiplier of 0 becomes 1/1000: blocked for any mission horizon


@dataclass(frozen=True)
class Ignition:
    """An ignition point: world metres and mission time (negative = before the epoch)."""

    x_m: float
    y_m: float
    t_s: float


def spread_rate_mps(scn: Scenario, phi_rad: np.ndarray) -> np.ndarray:
    """Uniform-fuel rate of spread (m/s) in directions ``phi_rad`` measured from the wind."""
    e = scn.eccentricity
    return scn.head_ros_mps * (1.0 - e) / (1.0 - e * np.cos(phi_rad))


def ignitions(scn: Scenario, seed: int) -> tuple[Ignition, ...]:
    """The main ignition and the seeded spot fires of ``(scn, seed)``.

    Spots land ``spot_distance_m`` (+-40 %) ahead of where the uniform-fuel head is when
    they ignite, scattered +-35 m across the wind, at mission times in ``spot_window_s``.
    """
    ix, iy = scn.ignition_point_m
    out = [Ignition(ix, iy, -scn.preburn_s)]
    if scn.spot_count:
        rng = np.random.default_rng([int(seed) & 0xFFFFFFFF, 0x5907])
        lo, hi = scn.spot_window_s
        th = scn.wind_dir_rad
        u = np.array([math.cos(th), math.sin(th)])
        v = np.array([-u[1], u[0]])
        times = np.sort(rng.uniform(lo, hi, scn.spot_count))
        for t in times:
            ahead = scn.head_ros_mps * (t + scn.preburn_s) + scn.spot_distance_m * rng.uniform(
                0.6, 1.4
            )
            side = rng.uniform(-35.0, 35.0)
            p = np.array([ix, iy]) + ahead * u + side * v
            out.append(Ignition(float(p[0]), float(p[1]), float(t)))
    return tuple(out)


def _arrival_one(
    slowness: np.ndarray, rough: np.ndarray | None, grid: Grid, scn: Scenario, ign: Ignition
) -> np.ndarray:
    """Arrival time (float32 seconds, NEVER_S if unreached) from one ignition."""
    n = grid.size_px
    cell = grid.cell_m
    # Rays only need to reach as far as the fastest fire can by the horizon.
    reach_m = scn.head_ros_mps * 1.6 * (scn.horizon_s - ign.t_s)
    diag_m = math.sqrt(2.0) * grid.size_px * cell
    r_max = min(reach_m, diag_m) + 2 * cell
    dr = cell
    n_r = math.ceil(r_max / dr) + 1
    # Angular sampling: even at LB = 8 the head lobe (R > R_h / 2) spans 2 x 7 degrees,
    # about 80 rays at 4096.
    n_ang = 4096
    ang = np.arange(n_ang + 1) * (2 * math.pi / n_ang)  # one extra row closes the seam
    src = grid.world_to_pixel(np.array([[ign.x_m, ign.y_m]]))[0]
    radii_px = (np.arange(n_r - 1) + 0.5) * (dr / cell)  # midpoints of each radial step
    map_x = (src[0] + np.outer(np.cos(ang), radii_px)).astype(np.float32)
    map_y = (src[1] - np.outer(np.sin(ang), radii_px)).astype(np.float32)
    slow_polar = cv2.remap(
        slowness, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
    )
    cum = np.empty((n_ang + 1, n_r), np.float64)
    cum[:, 0] = 0.0
    np.cumsum(slow_polar, axis=1, dtype=np.float64, out=cum[:, 1:])
    if rough is not None:
        # Front displacement in metres, tapered in over the first 30 m from the ignition.
        disp = cv2.remap(rough, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        taper = (np.minimum(1.0, radii_px * (cell / 30.0)) / dr).astype(np.float32)
        cum[:, 1:] += disp * taper[None, :]  # in units of radial steps, like the cumsum
        del disp
    del map_x, map_y
    phi = ang - scn.wind_dir_rad
    cum *= (dr / spread_rate_mps(scn, phi))[:, None]
    cum += ign.t_s
    t_polar = cum.astype(np.float32)
    del cum, slow_polar

    # Back to the Cartesian grid, only inside the reachable square.
    r_px = r_max / cell
    c0 = max(0, int(src[0] - r_px))
    c1 = min(n, int(src[0] + r_px) + 2)
    r0 = max(0, int(src[1] - r_px))
    r1 = min(n, int(src[1] + r_px) + 2)
    out = np.full((n, n), NEVER_S, np.float32)
    if c1 <= c0 or r1 <= r0:
        return out
    dx = (np.arange(c0, c1, dtype=np.float64) - src[0]).astype(np.float32)[None, :]
    dy = (src[1] - np.arange(r0, r1, dtype=np.float64)).astype(np.float32)[:, None]
    rad = np.sqrt(dx * dx + dy * dy)
    rad *= np.float32(cell / dr)
    theta = np.arctan2(dy, dx)
    theta[theta < 0] += np.float32(2 * math.pi)
    theta *= np.float32(n_ang / (2 * math.pi))
    sub = cv2.remap(
        t_polar,
        rad,
        theta,
        cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_CONSTANT,
        borderValue=NEVER_S,
    )
    out[r0:r1, c0:c1] = sub
    return out


def arrival_time_s(fuel_mult: np.ndarray, grid: Grid, scn: Scenario, seed: int) -> np.ndarray:
    """Arrival-time raster (float32 mission seconds; ``NEVER_S`` where the fire never gets).

    Parameters
    ----------
    fuel_mult : ndarray (N, N) float32
        Spread-rate multiplier on ``grid`` (0 = does not burn).
    """
    slowness = (1.0 / np.maximum(fuel_mult, 1.0 / _MAX_SLOWNESS)).astype(np.float32)
    rough = None
    if scn.front_roughness_m > 0:
        from .landscape import smooth_noise

        rng = np.random.default_rng([int(seed) & 0xFFFFFFFF, 0xF12E])
        scale_px = scn.roughness_scale_m / grid.cell_m
        rough = smooth_noise(rng, grid.size_px, scale_px) * np.float32(scn.front_roughness_m)
    arrival = None
    for ign in ignitions(scn, seed):
        t = _arrival_one(slowness, rough, grid, scn, ign)
        arrival = t if arrival is None else np.minimum(arrival, t, out=arrival)
    assert arrival is not None
    arrival[arrival > scn.horizon_s + 1.0] = NEVER_S
    return arrival
