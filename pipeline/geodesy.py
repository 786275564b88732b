"""Local ENU metres ↔ WGS84, for what people and their tools read (GeoJSON, KML, the ground
bridge): one implementation, on ``pymap3d`` (exact ENU → ECEF → geodetic on the WGS84
ellipsoid, numpy-vectorised; no flat-earth shortcut, so any offset is exact).

Agents work in a local ENU frame in metres about a mission origin; only outputs for people
convert, through :func:`enu_to_wgs84` and back through :func:`wgs84_to_enu`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pymap3d

__all__ = ["GeoOrigin", "enu_to_wgs84", "parse_origin", "wgs84_to_enu"]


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


def parse_origin(text: str) -> GeoOrigin:
    """``"LAT,LON[,ALT]"`` (degrees, degrees, metres) → :class:`GeoOrigin`; ValueError names
    the bad part."""
    parts = [p.strip() for p in text.split(",")]
    if len(parts) not in (2, 3):
        raise ValueError(f"want LAT,LON,ALT, got {text!r}")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise ValueError(f"want three numbers LAT,LON,ALT, got {text!r}") from None
    lat, lon = values[0], values[1]
    alt = values[2] if len(values) == 3 else 0.0
    if not -90.0 <= lat <= 90.0:
        raise ValueError(f"latitude {lat} is outside [-90, 90]")
    if not -180.0 <= lon <= 180.0:
        raise ValueError(f"longitude {lon} is outside [-180, 180]")
    if not math.isfinite(alt):
        raise ValueError(f"altitude {alt} is not finite")
    return GeoOrigin(lat, lon, alt)


def _columns3(points: np.ndarray, name: str) -> np.ndarray:
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] not in (2, 3):
        raise ValueError(f"{name} must have shape (N, 2) or (N, 3), got {p.shape}")
    if p.shape[1] == 2:
        p = np.column_stack([p, np.zeros(len(p))])
    return p


def enu_to_wgs84(origin: GeoOrigin, enu_m: np.ndarray) -> np.ndarray:
    """Local ENU points → WGS84 ``(lon_deg, lat_deg, h_m)``.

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
    p = _columns3(enu_m, "enu_m")
    lat, lon, h = pymap3d.enu2geodetic(
        p[:, 0], p[:, 1], p[:, 2], origin.lat_deg, origin.lon_deg, origin.alt_m
    )
    lon = (np.asarray(lon) + 180.0) % 360.0 - 180.0
    lon = np.where(lon == -180.0, 180.0, lon)
    return np.column_stack([lon, np.asarray(lat), np.asarray(h)])


def wgs84_to_enu(origin: GeoOrigin, lon_lat_h: np.ndarray) -> np.ndarray:
    """The inverse of :func:`enu_to_wgs84`: ``(lon_deg, lat_deg[, h_m])`` rows → ENU metres
    ``(e, n, u)`` about ``origin`` (h = 0 when only two columns)."""
    p = _columns3(lon_lat_h, "lon_lat_h")
    e, n, u = pymap3d.geodetic2enu(
        p[:, 1], p[:, 0], p[:, 2], origin.lat_deg, origin.lon_deg, origin.alt_m
    )
    return np.column_stack([np.asarray(e), np.asarray(n), np.asarray(u)])
