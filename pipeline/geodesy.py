"""Local ENU metres → WGS84 longitude/latitude, for writing GeoJSON (RFC 7946).

The exact route: ENU offsets are rotated into ECEF at the origin, added to the origin's ECEF
position and converted back to geodetic coordinates (Bowring's closed form, refined by a few
fixed-point steps; sub-millimetre anywhere on Earth). No approximation of a flat earth is made,
so the result is exact for any offset, not only over a few kilometres.

Pure numpy; no dependency on the rest of the project.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["GeoOrigin", "enu_to_wgs84"]

# WGS84 ellipsoid
_A_M = 6378137.0
_F = 1.0 / 298.257223563
_E2 = _F * (2.0 - _F)
_B_M = _A_M * (1.0 - _F)
_EP2 = _E2 / (1.0 - _E2)


@dataclass(frozen=True)
class GeoOrigin:
    """WGS84 position of a local ENU frame's origin.

    Parameters
    ----------
    lat_deg, lon_deg : float
        Geodetic latitude in [-90, 90] and longitude in [-180, 180], degrees.
    alt_m : float
        Ellipsoidal height of the origin (the ground plane z = 0), metres.
    """

    lat_deg: float
    lon_deg: float
    alt_m: float = 0.0

    def __post_init__(self) -> None:
        for name in ("lat_deg", "lon_deg", "alt_m"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"origin {name} must be finite, got {getattr(self, name)!r}")
        if not -90.0 <= self.lat_deg <= 90.0:
            raise ValueError(f"origin lat_deg must be in [-90, 90], got {self.lat_deg}")
        if not -180.0 <= self.lon_deg <= 180.0:
            raise ValueError(f"origin lon_deg must be in [-180, 180], got {self.lon_deg}")


def _geodetic_to_ecef(lat: float, lon: float, h: float) -> np.ndarray:
    n = _A_M / math.sqrt(1.0 - _E2 * math.sin(lat) ** 2)
    return np.array(
        [
            (n + h) * math.cos(lat) * math.cos(lon),
            (n + h) * math.cos(lat) * math.sin(lon),
            (n * (1.0 - _E2) + h) * math.sin(lat),
        ]
    )


def enu_to_wgs84(origin: GeoOrigin, enu_m: np.ndarray) -> np.ndarray:
    """Convert local ENU points to WGS84 ``(lon_deg, lat_deg, h_m)``.

    Parameters
    ----------
    origin : GeoOrigin
        WGS84 position of the ENU frame's origin.
    enu_m : ndarray, shape (N, 2) or (N, 3), float
        East, north (and up; 0 when only two columns) offsets from the origin, metres.

    Returns
    -------
    ndarray, shape (N, 3), float64
        Longitude (deg, in (-180, 180]), latitude (deg) and ellipsoidal height (m), in that
        order (GeoJSON's lon, lat order).
    """
    p = np.asarray(enu_m, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] not in (2, 3):
        raise ValueError(f"enu_m must have shape (N, 2) or (N, 3), got {p.shape}")
    if p.shape[1] == 2:
        p = np.column_stack([p, np.zeros(len(p))])
    lat0, lon0 = math.radians(origin.lat_deg), math.radians(origin.lon_deg)
    sl, cl = math.sin(lat0), math.cos(lat0)
    so, co = math.sin(lon0), math.cos(lon0)
    # columns: the east, north and up unit vectors in ECEF
    rot = np.array([[-so, -sl * co, cl * co], [co, -sl * so, cl * so], [0.0, cl, sl]])
    ecef = _geodetic_to_ecef(lat0, lon0, origin.alt_m) + p @ rot.T
    x, y, z = ecef[:, 0], ecef[:, 1], ecef[:, 2]
    lon = np.arctan2(y, x)
    r = np.hypot(x, y)
    # Bowring's initial guess, then fixed-point refinement of the latitude
    beta = np.arctan2(z * _A_M, r * _B_M)
    lat = np.arctan2(z + _EP2 * _B_M * np.sin(beta) ** 3, r - _E2 * _A_M * np.cos(beta) ** 3)
    for _ in range(3):
        n = _A_M / np.sqrt(1.0 - _E2 * np.sin(lat) ** 2)
        h = np.where(
            np.abs(np.cos(lat)) > 1e-9,
            r / np.maximum(np.cos(lat), 1e-300) - n,
            np.abs(z) - _B_M,
        )
        lat = np.arctan2(z, r * (1.0 - _E2 * n / (n + h)))
    n = _A_M / np.sqrt(1.0 - _E2 * np.sin(lat) ** 2)
    h = np.where(
        np.abs(np.cos(lat)) > 1e-9, r / np.maximum(np.cos(lat), 1e-300) - n, np.abs(z) - _B_M
    )
    return np.column_stack([np.degrees(lon), np.degrees(lat), h])
