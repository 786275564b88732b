"""The fire map as a geofence: inclusion polygons a GCS downloads, and when they changed.

Each fire-map polygon's outer ring becomes one inclusion polygon, decimated (Ramer–Douglas–
Peucker with a rising tolerance) to at most ``max_vertices`` vertices, simple (no
self-intersection) and of at least 3. The fence keeps its id while every polygon stays within
``tolerance_m`` (Hausdorff) of the one a GCS already has, so small wiggles of the perimeter do
not make every GCS download it again.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass

import numpy as np
import shapely

from ground.firemap import FireMap
from pipeline.geodesy import GeoOrigin, enu_to_wgs84
from pipeline.rdp import rdp_ring

__all__ = ["FenceKeeper", "FenceSnapshot", "decimate_ring"]


@dataclass(frozen=True)
class FenceSnapshot:
    """The fence as a GCS downloads it: lat/lon (degrees) polygons, and its id."""

    polygons: tuple[tuple[tuple[float, float], ...], ...]
    fence_id: int

    @property
    def items(self) -> list[tuple[int, float, float]]:
        """(vertex count of its polygon, lat, lon) per mission item, in order."""
        return [(len(p), lat, lon) for p in self.polygons for lat, lon in p]


def decimate_ring(ring: np.ndarray, max_vertices: int) -> np.ndarray | None:
    """At most ``max_vertices`` vertices, a simple polygon, >= 3 vertices (None: impossible)."""
    tol, pts = 0.5, ring
    for _ in range(40):
        if len(pts) <= max_vertices and len(pts) >= 3 and shapely.Polygon(pts).is_valid:
            return pts
        tol *= 1.3
        pts = rdp_ring(ring, tol)
    return None


class FenceKeeper:
    """The current fence of a fire map and its id (see the module doc)."""

    def __init__(self, origin: GeoOrigin, max_vertices: int = 64, tolerance_m: float = 2.0):
        self.origin = origin
        self.max_vertices = max_vertices
        self.tolerance_m = tolerance_m
        self.fence: FenceSnapshot | None = None
        self._polys_m: list[np.ndarray] = []

    @property
    def fence_id(self) -> int:
        return 0 if self.fence is None else self.fence.fence_id

    def update(self, firemap: FireMap) -> bool:
        """Take the fire map's polygons; True when the fence (and its id) changed."""
        polys_m = [decimate_ring(outer, self.max_vertices) for outer, _ in firemap.polygons()]
        polys_m = [p for p in polys_m if p is not None]
        if not polys_m:
            return False
        if self.fence is not None and _close(polys_m, self._polys_m, self.tolerance_m):
            return False  # within tolerance of the fence a GCS already has: keep its id
        polygons = []
        for p in polys_m:
            ll = enu_to_wgs84(self.origin, p)[:, :2]
            polygons.append(tuple((round(float(lat), 7), round(float(lon), 7)) for lon, lat in ll))
        self.fence = FenceSnapshot(tuple(polygons), zlib.crc32(repr(polygons).encode()) or 1)
        self._polys_m = polys_m
        return True


def _close(a: list[np.ndarray], b: list[np.ndarray], tol_m: float) -> bool:
    if len(a) != len(b):
        return False
    for p, q in zip(a, b, strict=True):
        if shapely.Polygon(p).hausdorff_distance(shapely.Polygon(q)) > tol_m:
            return False
    return True
