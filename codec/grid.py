"""Polylines in metres <-> integer cells of the GSD grid.

Vertex ``(x_m, y_m)`` becomes cell ``(round(x_m / gsd_m), round(y_m / gsd_m))``, where
``gsd_m`` is the value as it travels (1 mm steps), so the decoded vertex ``cell * gsd_m`` is
within ``gsd_m / 2`` of the original on each axis. The bit stream codes each polyline's first
cell relative to the anchor cell (`anchor_cell`: where the leader's transmitted position
falls), so that the start of a nearby front costs a few bits instead of a full coordinate.
"""

from __future__ import annotations

from math import floor

from codec.bits import MAX_VERTICES, GridPolyline
from codec.errors import DecodeError, EncodeError
from codec.messages import Polyline

__all__ = ["COORD_LIMIT_M", "MAX_POLYLINES", "anchor_cell", "from_grid", "max_cell", "to_grid"]

#: Horizontal range of every position the codec carries: the int24 range at 1 cm steps.
COORD_LIMIT_M = ((1 << 23) - 1) / 100
#: At most this many polylines in one Guidance (the count travels in one byte).
MAX_POLYLINES = 255


def max_cell(gsd_m: float) -> int:
    """Largest |cell| on the grid: the cell of `COORD_LIMIT_M`. Checked on cells, so that a
    decoded vertex (which may lie up to half a cell beyond the limit) re-encodes unchanged."""
    return floor(COORD_LIMIT_M / gsd_m + 0.5)


def anchor_cell(coord_m: float, gsd_m: float) -> int:
    """Anchor cell of one axis, computed from the wire integers so both ends agree exactly.

    ``coord_m`` is in 1 cm steps and ``gsd_m`` in 1 mm steps, as they travel.
    """
    return (round(coord_m * 100) * 10) // round(gsd_m * 1000)


def _bad_vertex(index: int, points: object, gsd_m: float) -> EncodeError:
    """Find the first offending vertex (the slow path, only on error) and name it."""
    where = f"polylines[{index}].points"
    for j, p in enumerate(points):  # type: ignore[call-overload]
        try:
            x, y = p
            ok = all(abs(floor(c / gsd_m + 0.5)) <= max_cell(gsd_m) for c in (x, y))
        except (TypeError, ValueError, OverflowError):
            ok = False
        if not ok:
            return EncodeError(
                f"{where}[{j}]",
                f"{p!r} is not a finite (x_m, y_m) pair within ±{COORD_LIMIT_M} m",
            )
    return EncodeError(where, "must be a sequence of (x_m, y_m) pairs")


def to_grid(polylines: object, gsd_m: float) -> list[GridPolyline]:
    """Validate and quantize the polylines of a Guidance to cells of the GSD grid.

    Raises
    ------
    EncodeError
        Naming ``polylines``, ``polylines[i]``, ``polylines[i].points`` or the vertex.
    """
    if not isinstance(polylines, tuple | list):
        raise EncodeError("polylines", "must be a tuple of codec.Polyline")
    if len(polylines) > MAX_POLYLINES:
        raise EncodeError(
            "polylines", f"has {len(polylines)} polylines; allowed 0..{MAX_POLYLINES}"
        )
    out: list[GridPolyline] = []
    lim = max_cell(gsd_m)
    for i, poly in enumerate(polylines):
        if not isinstance(poly, Polyline):
            raise EncodeError(f"polylines[{i}]", "must be a codec.Polyline")
        points = poly.points
        if hasattr(points, "tolist"):
            points = points.tolist()  # an (N, 2) array, without importing numpy
        try:
            n = len(points)
        except TypeError:
            raise _bad_vertex(i, (), gsd_m) from None
        if not 1 <= n <= MAX_VERTICES:
            raise EncodeError(
                f"polylines[{i}].points", f"has {n} vertices; allowed 1..{MAX_VERTICES}"
            )
        try:
            xs, ys = zip(*points, strict=True)  # ValueError unless every point is a pair
            cx = [floor(x / gsd_m + 0.5) for x in xs]
            cy = [floor(y / gsd_m + 0.5) for y in ys]
            ok = -lim <= min(cx) and max(cx) <= lim and -lim <= min(cy) and max(cy) <= lim
        except (TypeError, ValueError, OverflowError):
            ok = False
        if not ok:
            raise _bad_vertex(i, points, gsd_m)
        out.append((bool(poly.closed), cx, cy))
    return out


def from_grid(cells: list[GridPolyline], gsd_m: float) -> tuple[Polyline, ...]:
    """Metres from grid cells; DecodeError for a vertex outside the codec's range."""
    lim = max_cell(gsd_m)
    out = []
    for i, (closed, cx, cy) in enumerate(cells):
        if min(cx) < -lim or max(cx) > lim or min(cy) < -lim or max(cy) > lim:
            raise DecodeError(f"polyline {i}: vertex outside ±{COORD_LIMIT_M} m")
        xs = [c * gsd_m for c in cx]
        ys = [c * gsd_m for c in cy]
        out.append(Polyline(tuple(zip(xs, ys, strict=True)), closed))
    return tuple(out)
