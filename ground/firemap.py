"""The fire map: one whole perimeter from many partial views (sans-I/O, pure numpy + OpenCV).

Each Guidance is one *view*: the camera footprint it was seen in (``codec.Guidance.footprint``)
and the burned polygons inside it. The map is a raster of the local ENU plane (``cell_m``
cells) with, per cell, whether it was last seen burned and when it was last seen:

* **newer views replace what they cover**: inside a view's footprint, every cell takes that
  view's verdict (burned inside a polygon, not burned elsewhere) and its time; outside, the
  map keeps what older views said;
* **the perimeter** is the boundary of the burned cells, traced as closed rings (holes
  included) and cut into *stretches*, each with the time it was observed and a status:
  ``fresh`` (seen within ``stale_s``), ``stale`` (seen, but longer ago) or ``unseen`` (the
  burned side was seen, the other side never was: where the fire goes there is unknown);
* ground never seen but enclosed by burned ground counts as burned (``infer_enclosed``): the
  team flies the perimeter, so a fire's interior is seen only near its edge; once the edge
  closes around it, the interior is the fire's;
* specks smaller than ``min_region_m2`` (islands of burned cells, holes of unburned ones) are
  dropped: where two views' polygons meet, a cell or two of disagreement is not a fire or a
  clearing;
* a view whose polylines are not all closed carries no area and is not taken (it changes
  nothing); one so far from the others that the raster would pass ``max_cells`` is refused.

Coordinates are ENU metres; times are mission seconds (what the caller passes as ``now_s``).
The grid grows to take any view, in whole blocks, so the map has no fixed extent.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from pipeline.metrics import fill_polygons
from pipeline.rdp import rdp, rdp_ring

__all__ = ["STATUSES", "FireMap", "Stretch"]

#: What a perimeter stretch can be.
STATUSES = ("fresh", "stale", "unseen")
_BLOCK_CELLS = 256
_NEVER = np.float32(np.nan)


@dataclass(frozen=True)
class Stretch:
    """A run of one perimeter ring that shares a status.

    Attributes
    ----------
    points_m : (N, 2) float64 ENU metres, in ring order (N >= 2).
    seen_s : mission time the burned side of this stretch was last seen (its oldest cell).
    status : "fresh", "stale" or "unseen".
    ring : index of the ring (``FireMap.rings``) the stretch belongs to.
    """

    points_m: np.ndarray
    seen_s: float
    status: str
    ring: int


class FireMap:
    """The burned area observed so far and the perimeter it implies.

    Parameters
    ----------
    cell_m : float
        Raster cell size, metres (about the GSD of the views, or coarser).
    stale_s : float
        A stretch seen longer ago than this is ``stale``.
    """

    def __init__(
        self,
        cell_m: float = 1.0,
        stale_s: float = 120.0,
        *,
        infer_enclosed: bool = True,
        min_region_m2: float = 25.0,
        max_cells: int = 4096 * 4096,
    ) -> None:
        if not (math.isfinite(cell_m) and cell_m > 0):
            raise ValueError(f"FireMap cell_m must be > 0, got {cell_m!r}")
        self.cell_m = float(cell_m)
        self.stale_s = float(stale_s)
        self.infer_enclosed = infer_enclosed
        self.min_region_m2 = float(min_region_m2)
        self.max_cells = int(max_cells)
        self.views = 0
        self._x0 = self._y0 = 0.0  # ENU of the grid's cell (0, 0) corner
        #: what the views said, per cell: seen burned
        self.seen_burned = np.zeros((0, 0), dtype=bool)
        #: when each cell was last seen, mission s (NaN: never)
        self.seen_s = np.zeros((0, 0), dtype=np.float32)
        self._area: np.ndarray | None = None

    # -- views --------------------------------------------------------------------------------

    def add_view(
        self,
        t_s: float,
        footprint_m: Sequence[Sequence[float]],
        polylines_m: Sequence[np.ndarray],
        closed: Sequence[bool],
    ) -> bool:
        """Take one view; False (nothing changed) when it carries no area.

        ``footprint_m`` is the view's ground footprint (>= 3 corners); ``polylines_m`` the
        perimeter polylines seen in it, ``closed`` one flag each. Closed polylines are burned
        areas (even-odd: a polygon inside another is a hole).

        Raises
        ------
        ValueError
            The view lies so far from the others that the map would pass ``max_cells`` (one
            bad frame must not take the bridge's memory); the map is left unchanged.
        """
        fp = np.asarray(footprint_m, dtype=np.float64).reshape(-1, 2)
        if len(fp) < 3 or not all(closed):
            return False
        polys = [np.asarray(p, dtype=np.float64).reshape(-1, 2) for p in polylines_m]
        self._cover(np.vstack([fp, *polys]) if polys else fp)
        (r0, r1, c0, c1), offset = self._window(fp)
        shape = (r1 - r0, c1 - c0)
        inside = _raster(fp, offset, self.cell_m, shape)
        fire = np.zeros(shape, dtype=bool)
        for p in polys:
            if len(p) >= 3:
                fire ^= _raster(p, offset, self.cell_m, shape)  # even-odd: holes stay holes
        sel = inside
        self.seen_burned[r0:r1, c0:c1][sel] = fire[sel]
        self.seen_s[r0:r1, c0:c1][sel] = np.float32(t_s)
        self.views += 1
        self._area = None
        return True

    # -- reading the map ----------------------------------------------------------------------

    @property
    def burned(self) -> np.ndarray:
        """The map's burned area per cell: seen burned, plus (``infer_enclosed``) ground never
        seen that burned ground encloses."""
        if self._area is None:
            area = self.seen_burned
            if self.infer_enclosed and area.any():
                _, labels = cv2.connectedComponents((~area).astype(np.uint8), connectivity=4)
                border = np.unique(
                    np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]])
                )
                enclosed = ~area & ~np.isin(labels, border) & ~np.isfinite(self.seen_s)
                area = area | enclosed
            min_cells = self.min_region_m2 / self.cell_m**2
            if min_cells > 1 and area.any():
                area = _drop_specks(area, min_cells)  # islands
                area = ~_drop_specks(~area, min_cells, keep_border=True)  # holes
            self._area = area
        return self._area

    @property
    def bounds_m(self) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max) of the raster; cell (row r, col c) is centred at
        ``(x_min + (c + 0.5) cell_m, y_min + (r + 0.5) cell_m)``."""
        h, w = self.burned.shape
        return (self._x0, self._y0, self._x0 + w * self.cell_m, self._y0 + h * self.cell_m)

    def burned_area_m2(self) -> float:
        return float(self.burned.sum()) * self.cell_m**2

    def burned_mask_at(self, x_m: np.ndarray, y_m: np.ndarray) -> np.ndarray:
        """Whether the map has each point burned (False outside the grid)."""
        return self._sample(self.burned, x_m, y_m, False).astype(bool)

    def seen_at(self, x_m: np.ndarray, y_m: np.ndarray) -> np.ndarray:
        """When each point was last seen, mission seconds (NaN: never)."""
        return self._sample(self.seen_s, x_m, y_m, np.nan).astype(np.float64)

    def rings(self, *, tol_m: float | None = None) -> list[np.ndarray]:
        """The perimeter as closed rings in ENU metres (outer boundaries and holes), each
        simplified within ``tol_m`` (default: one cell) and at least 3 vertices."""
        out = []
        for ring in self._contours():
            pts = self._metres(ring)
            pts = rdp_ring(pts, self.cell_m if tol_m is None else tol_m)
            if len(pts) >= 3:
                out.append(pts)
        return out

    def polygons(self, *, tol_m: float | None = None) -> list[tuple[np.ndarray, list[np.ndarray]]]:
        """The burned area as polygons: ``(outer ring, [hole rings])``, ENU metres, outer rings
        counter-clockwise and holes clockwise (RFC 7946's winding), simplified as in
        :meth:`rings`."""
        if not self.burned.any():
            return []
        contours, hierarchy = cv2.findContours(
            self.burned.astype(np.uint8), cv2.RETR_CCOMP, cv2.CHAIN_APPROX_NONE
        )
        tol = self.cell_m if tol_m is None else tol_m
        rings = [rdp_ring(self._metres(c), tol) if len(c) >= 3 else None for c in contours]
        out = []
        for i, h in enumerate(hierarchy[0]):
            if h[3] != -1 or rings[i] is None or len(rings[i]) < 3:
                continue  # a hole, or too small to be a polygon
            holes, j = [], h[2]
            while j != -1:
                if rings[j] is not None and len(rings[j]) >= 3:
                    holes.append(_wound(rings[j], ccw=False))
                j = hierarchy[0][j][0]
            out.append((_wound(rings[i], ccw=True), holes))
        return out

    def stretches(self, now_s: float, *, tol_m: float | None = None) -> list[Stretch]:
        """The perimeter cut into stretches of one status each (see the module doc), each
        simplified within ``tol_m`` (default: one cell); ``Stretch.ring`` indexes
        :meth:`rings`."""
        tol = self.cell_m if tol_m is None else tol_m
        out: list[Stretch] = []
        for k, chain in enumerate(self._contours()):
            pts = self._metres(chain)
            status, seen = self._classify(pts, now_s)
            for idx in _runs(status):
                run = pts[idx]
                t = seen[idx]
                t_s = float(np.nanmin(t)) if np.isfinite(t).any() else math.nan
                out.append(Stretch(rdp(run, tol), t_s, str(status[idx[0]]), k))
        return out

    def coverage(self, x_m: np.ndarray, y_m: np.ndarray, now_s: float, window_s: float) -> float:
        """Fraction of the points (e.g. samples of the true perimeter) seen within the last
        ``window_s`` seconds: the paper's intersection–merge coverage."""
        seen = self.seen_at(np.asarray(x_m), np.asarray(y_m))
        if seen.size == 0:
            return 0.0
        recent = np.isfinite(seen) & (now_s - seen <= window_s)
        return float(recent.mean())

    # -- internals ----------------------------------------------------------------------------

    def _metres(self, cells: np.ndarray) -> np.ndarray:
        c = cells.reshape(-1, 2).astype(np.float64)
        return np.column_stack(
            [self._x0 + (c[:, 0] + 0.5) * self.cell_m, self._y0 + (c[:, 1] + 0.5) * self.cell_m]
        )

    def _window(self, pts: np.ndarray):
        """The grid rows/cols covering ``pts`` (clipped to the grid) and that window's corner."""
        c0 = max((math.floor((pts[:, 0].min() - self._x0) / self.cell_m)) - 1, 0)
        c1 = min((math.ceil((pts[:, 0].max() - self._x0) / self.cell_m)) + 1, self.seen_s.shape[1])
        r0 = max((math.floor((pts[:, 1].min() - self._y0) / self.cell_m)) - 1, 0)
        r1 = min((math.ceil((pts[:, 1].max() - self._y0) / self.cell_m)) + 1, self.seen_s.shape[0])
        offset = (self._x0 + c0 * self.cell_m, self._y0 + r0 * self.cell_m)
        return (r0, r1, c0, c1), offset

    def _cover(self, pts: np.ndarray) -> None:
        """Grow the grid (whole blocks, a margin around) until it holds every point."""
        block = _BLOCK_CELLS * self.cell_m
        lo = np.floor((pts.min(axis=0) - self.cell_m * 4) / block) * block
        hi = np.ceil((pts.max(axis=0) + self.cell_m * 4) / block) * block
        h, w = self.seen_burned.shape
        if h and w:
            lo = np.minimum(lo, [self._x0, self._y0])
            hi = np.maximum(hi, [self._x0 + w * self.cell_m, self._y0 + h * self.cell_m])
            if (
                lo[0] == self._x0
                and lo[1] == self._y0
                and (hi[0] <= self._x0 + w * self.cell_m and hi[1] <= self._y0 + h * self.cell_m)
            ):
                return
        new_w = round((hi[0] - lo[0]) / self.cell_m)
        new_h = round((hi[1] - lo[1]) / self.cell_m)
        if new_w * new_h > self.max_cells:
            raise ValueError(
                f"a view at {pts.mean(axis=0).round(0).tolist()} m would grow the fire map to "
                f"{new_w} x {new_h} cells, over its {self.max_cells} (it stays as it was)"
            )
        burned = np.zeros((new_h, new_w), dtype=bool)
        seen = np.full((new_h, new_w), _NEVER, dtype=np.float32)
        if h and w:
            dc = round((self._x0 - lo[0]) / self.cell_m)
            dr = round((self._y0 - lo[1]) / self.cell_m)
            burned[dr : dr + h, dc : dc + w] = self.seen_burned
            seen[dr : dr + h, dc : dc + w] = self.seen_s
        self._x0, self._y0 = float(lo[0]), float(lo[1])
        self.seen_burned, self.seen_s = burned, seen
        self._area = None

    def _sample(self, grid: np.ndarray, x_m, y_m, fill):
        x = np.asarray(x_m, dtype=np.float64)
        y = np.asarray(y_m, dtype=np.float64)
        out = np.full(x.shape, fill, dtype=grid.dtype if grid.size else np.float64)
        if not grid.size:
            return out
        col = np.floor((x - self._x0) / self.cell_m).astype(np.int64)
        row = np.floor((y - self._y0) / self.cell_m).astype(np.int64)
        ok = (row >= 0) & (row < grid.shape[0]) & (col >= 0) & (col < grid.shape[1])
        out[ok] = grid[row[ok], col[ok]]
        return out

    def _contours(self) -> list[np.ndarray]:
        if not self.burned.any():
            return []
        contours, _ = cv2.findContours(
            self.burned.astype(np.uint8), cv2.RETR_CCOMP, cv2.CHAIN_APPROX_NONE
        )
        return [c for c in contours if len(c) >= 3]

    def _classify(self, chain: np.ndarray, now_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Per boundary cell (centre in ``chain``): its status, and when it was seen. A cell is
        ``unseen`` when none of its four neighbours outside the burned area was ever seen."""
        step = self.cell_m
        outside_seen = np.zeros(len(chain), dtype=bool)
        for dx, dy in ((step, 0.0), (-step, 0.0), (0.0, step), (0.0, -step)):
            x, y = chain[:, 0] + dx, chain[:, 1] + dy
            outside_seen |= ~self.burned_mask_at(x, y) & np.isfinite(self.seen_at(x, y))
        seen = self.seen_at(chain[:, 0], chain[:, 1])
        age = now_s - seen
        status = np.where(~outside_seen, "unseen", np.where(age <= self.stale_s, "fresh", "stale"))
        return status, seen


def _drop_specks(mask: np.ndarray, min_cells: float, *, keep_border: bool = False) -> np.ndarray:
    """``mask`` without its 8-connected regions smaller than ``min_cells`` (with
    ``keep_border``, regions touching the grid's edge are kept whatever their size)."""
    _, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    small = stats[:, cv2.CC_STAT_AREA] < min_cells
    small[0] = False  # the background of the labelling
    if keep_border:
        edge = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
        small[edge] = False
    return mask & ~small[labels] if small.any() else mask


def _wound(ring: np.ndarray, *, ccw: bool) -> np.ndarray:
    x, y = ring[:, 0], ring[:, 1]
    area2 = float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))
    return ring if (area2 > 0) == ccw else ring[::-1]


def _raster(polygon: np.ndarray, offset, cell_m: float, shape) -> np.ndarray:
    """The cells of a window (corner ``offset``, ``shape`` rows × cols) whose centre lies
    inside ``polygon`` (exact: ``pipeline.metrics.fill_polygons``)."""
    px = (polygon - np.asarray(offset)) / cell_m - 0.5  # pixel coordinates of the window
    return fill_polygons([px], shape)


def _runs(status: np.ndarray) -> list[np.ndarray]:
    """Index runs of equal status along a closed chain; each run ends on the next run's first
    index (so the stretches join), and a chain of one status is one run back to its start."""
    n = len(status)
    change = np.flatnonzero(status != np.roll(status, 1))
    if len(change) == 0:
        return [np.arange(n + 1) % n]
    return [
        np.arange(a, b + 1) % n for a, b in zip(change, [*change[1:], change[0] + n], strict=True)
    ]
