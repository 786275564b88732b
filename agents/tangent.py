"""``tangent_follow`` (paper Appendix A): fly along the perceived perimeter at a stand-off.

The leader keeps the fire on its left (counter-clockwise around a closed perimeter), at
``standoff_m`` outside it on the unburned side. Each call finds the nearest perimeter point
and heads along the perimeter's tangent there, corrected by the cross-track error over the
look-ahead distance: heading vector ``t * lookahead + (-e) * n_out`` where ``e`` is how far
outside the stand-off line we are. It also walks ``lookahead_m`` forward along the perimeter
to report the curvature ahead (the leader slows for tight turns).

Segments that run along the camera footprint's border are not fire perimeter (the pipeline
closes cut regions along the border) and are never followed. Which ones they are travels on
the wire as border runs (``codec.Polyline.border``): the leader computes them once, from the
frame's footprint (:func:`border_runs`), and every agent steers by the same runs.

All geometry is local ENU metres; arrays are float64.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "TangentParams",
    "TangentResult",
    "border_runs",
    "border_segment_mask",
    "oriented_paths",
    "segment_count",
    "segment_flags",
    "tangent_follow",
]

#: Runs of border segments of one polyline: ``(first segment, count)`` pairs, as on the wire.
Runs = tuple[tuple[int, int], ...]


@dataclass(frozen=True)
class TangentParams:
    """Perimeter following parameters.

    Attributes
    ----------
    v0_mps : forward speed along the perimeter (paper: 10-15 m/s).
    standoff_m : distance kept outside the perimeter, on the unburned side.
    lookahead_m : arc length walked forward to pick the heading.
    border_tol_m : a segment with both ends this close to the footprint edge is a border cut.
    """

    v0_mps: float = 11.0
    standoff_m: float = 15.0
    lookahead_m: float = 25.0
    border_tol_m: float = 1.5


@dataclass(frozen=True)
class TangentResult:
    """A velocity command (ENU m/s) and the geometry it came from."""

    vx_mps: float
    vy_mps: float
    heading_rad: float
    cross_track_m: float  # signed: > 0 outside the stand-off line
    nearest_xy: tuple[float, float]
    curvature_inv_m: float = 0.0  # signed turn of the perimeter over the look-ahead (> 0 left)


def _point_segment_distance(
    p: np.ndarray, a: np.ndarray, b: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Distances (M,) from p to segments a->b (M, 2) and the parameters u (M,) in [0, 1]."""
    ab = b - a
    L2 = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-12)
    u = np.clip(np.einsum("ij,ij->i", p - a, ab) / L2, 0.0, 1.0)
    q = a + ab * u[:, None]
    return np.hypot(*(p - q).T), u


def border_segment_mask(points: np.ndarray, footprint_m: np.ndarray, tol_m: float) -> np.ndarray:
    """True for each segment i (points[i] -> points[i+1]) lying on the footprint border: both
    its ends within ``tol_m`` of the same footprint edge (a segment from one edge across to
    another is a fire edge that spans the frame, not the border).

    Parameters
    ----------
    points : (N, 2) float64, the path (closed paths repeat the first point at the end).
    footprint_m : (M, 2) float64 corners, or an empty array for "no footprint".
    """
    n_seg = len(points) - 1
    if n_seg <= 0 or len(footprint_m) < 3:
        return np.zeros(max(n_seg, 0), dtype=bool)
    fa = footprint_m
    fb = np.roll(footprint_m, -1, axis=0)
    on = np.zeros(n_seg, dtype=bool)
    for a, b in zip(fa, fb, strict=True):
        d, _ = _point_segment_distance(
            points, np.broadcast_to(a, points.shape), np.broadcast_to(b, points.shape)
        )
        near = d <= tol_m
        on |= near[:-1] & near[1:]
    return on


def segment_count(n_points: int, closed: bool) -> int:
    """Segments of a polyline: K for a closed one of K >= 3 vertices, else K - 1."""
    return n_points if closed and n_points > 2 else max(n_points - 1, 0)


def segment_flags(n_points: int, closed: bool, runs: Runs) -> np.ndarray:
    """One bool per segment (``segment_count`` of them): True inside one of ``runs``."""
    flags = np.zeros(segment_count(n_points, closed), dtype=bool)
    for start, count in runs:
        flags[start : start + count] = True
    return flags


def border_runs(points: np.ndarray, closed: bool, footprint_m, tol_m: float) -> Runs:
    """The runs of segments of a polyline that lie on the footprint's border (both ends within
    ``tol_m`` of the same footprint edge), in the polyline's own vertex order: what the leader
    sends."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    fp = np.zeros((0, 2)) if footprint_m is None else np.asarray(footprint_m, dtype=np.float64)
    n_seg = segment_count(len(pts), closed)
    if n_seg == 0 or len(fp) < 3:
        return ()
    path = np.vstack([pts, pts[:1]]) if n_seg == len(pts) else pts
    flags = border_segment_mask(path, fp.reshape(-1, 2), tol_m)
    runs, start = [], None
    for i, on in enumerate([*flags.tolist(), False]):
        if on and start is None:
            start = i
        elif not on and start is not None:
            runs.append((start, i - start))
            start = None
    return tuple(runs)


def oriented_paths(
    polylines_m: tuple[np.ndarray, ...] | list[np.ndarray],
    closed: tuple[bool, ...] | list[bool],
    border: tuple[Runs, ...] | list[Runs] | None = None,
) -> list[tuple[np.ndarray, np.ndarray]]:
    """``(path, on_border)`` pairs with the fire on the left: closed polylines counter-clockwise
    with the first vertex repeated at the end; ``on_border`` flags each segment of the path."""
    out = []
    runs_of = border if border is not None else [()] * len(polylines_m)
    for pts, is_closed, runs in zip(polylines_m, closed, runs_of, strict=True):
        pts = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
        if len(pts) < 2:
            continue
        flags = segment_flags(len(pts), bool(is_closed), tuple(runs))
        if is_closed and len(pts) > 2:
            x, y = pts[:, 0], pts[:, 1]
            area2 = float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))
            if area2 < 0:
                # reversed, segment j joins what were vertices K-1-j and K-2-j: old K-2-j
                pts = pts[::-1]
                k = len(flags)
                flags = np.concatenate([flags[k - 2 :: -1], flags[k - 1 :]])
            pts = np.vstack([pts, pts[:1]])
        out.append((pts, flags))
    return out


def tangent_follow(
    position_xy: tuple[float, float],
    polylines_m: tuple[np.ndarray, ...] | list[np.ndarray],
    closed: tuple[bool, ...] | list[bool],
    params: TangentParams = TangentParams(),
    border: tuple[Runs, ...] | list[Runs] | None = None,
) -> TangentResult | None:
    """Velocity command along the perimeter, or None when no perimeter segment is usable.

    Parameters
    ----------
    position_xy : the follower's (here: the leader's) position, ENU metres.
    polylines_m : perimeter polylines, each (N, 2) float64 world metres.
    closed : whether each polyline is a closed polygon (interior = fire).
    border : per polyline, the runs of segments on the camera footprint's border (never
        followed); None: every segment is fire edge.
    """
    p = np.asarray(position_xy, dtype=np.float64)
    best = None
    for path, on_border in oriented_paths(polylines_m, closed, border):
        a, b = path[:-1], path[1:]
        usable = ~on_border
        seg_len = np.hypot(*(b - a).T)
        usable &= seg_len > 1e-6
        if not usable.any():
            continue
        d, u = _point_segment_distance(p, a, b)
        d = np.where(usable, d, np.inf)
        k = int(np.argmin(d))
        if best is None or d[k] < best[0]:
            best = (float(d[k]), path, usable, seg_len, k, float(u[k]))
    if best is None:
        return None
    _, path, usable, seg_len, k, u = best
    a, b = path[k], path[k + 1]
    t_near = (b - a) / seg_len[k]
    n_out = np.array([t_near[1], -t_near[0]])  # right of travel = outside (fire on the left)
    q = a + (b - a) * u
    e_m = float(np.dot(p - q, n_out)) - params.standoff_m

    # Walk forward along usable segments to the look-ahead point; stop at a border cut.
    remaining = params.lookahead_m
    seg, s_in = k, u * seg_len[k]
    n_seg = len(seg_len)
    for _ in range(n_seg):
        left = seg_len[seg] - s_in
        if remaining <= left:
            s_in += remaining
            remaining = 0.0
            break
        remaining -= left
        nxt = seg + 1 if seg + 1 < n_seg else (0 if np.allclose(path[0], path[-1]) else None)
        if nxt is None or not usable[nxt]:
            s_in = seg_len[seg]
            break
        seg, s_in = nxt, 0.0
    t_la = (path[seg + 1] - path[seg]) / seg_len[seg]
    # Heading: the tangent where we are, corrected by the cross-track error over the
    # look-ahead distance. (Steering at the look-ahead point itself would cut every curve
    # inside by about L^2 / 2R; the look-ahead serves as a curvature preview instead.)
    h = t_near * params.lookahead_m - e_m * n_out
    heading = math.atan2(h[1], h[0])
    return TangentResult(
        vx_mps=params.v0_mps * math.cos(heading),
        vy_mps=params.v0_mps * math.sin(heading),
        heading_rad=heading,
        cross_track_m=e_m,
        nearest_xy=(float(q[0]), float(q[1])),
        curvature_inv_m=_turn(t_near, t_la) / max(params.lookahead_m, 1e-6),
    )


def _turn(a: np.ndarray, b: np.ndarray) -> float:
    """Signed angle from direction a to direction b, radians."""
    return math.atan2(a[0] * b[1] - a[1] * b[0], a[0] * b[0] + a[1] * b[1])
