"""epsilon scheduling: keep each Guidance inside the byte budget by simplifying harder.

The paper's discussion names "epsilon scheduling" as the guard against over-long messages:
instead of truncating a message (which would cut a polygon open), the leader re-runs
Ramer-Douglas-Peucker on the world polylines with a larger tolerance until the encoded size
fits. Only when even the coarsest useful shapes do not fit are the smallest polylines left out
(whole, never cut), largest-first order kept.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

__all__ = ["fit_polylines_to_budget", "rdp"]


def rdp(points: np.ndarray, eps_m: float, closed: bool = False) -> np.ndarray:
    """Ramer-Douglas-Peucker simplification of an (N, 2) float64 path (iterative).

    For a closed polygon the split starts at the vertex farthest from the first one, so both
    halves keep their shape; the result has no repeated end point. At least 2 points (open)
    or 3 points (closed) are kept when the input has them.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    n = len(pts)
    if n <= 2 or eps_m <= 0:
        return pts.copy()
    if closed:
        far = int(np.argmax(np.hypot(*(pts - pts[0]).T)))
        if far == 0:
            return pts[:1].copy()
        a = _rdp_open(pts[: far + 1], eps_m)
        b = _rdp_open(np.vstack([pts[far:], pts[:1]]), eps_m)
        out = np.vstack([a[:-1], b[:-1]])
        if len(out) < 3 and n >= 3:
            third = int(np.argmax(_seg_dist(pts, pts[0], pts[far])))
            idx = sorted({0, far, third})
            out = pts[idx]
        return out
    return _rdp_open(pts, eps_m)


def _seg_dist(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    L2 = float(ab @ ab)
    if L2 < 1e-18:
        return np.hypot(*(p - a).T)
    u = np.clip(((p - a) @ ab) / L2, 0.0, 1.0)
    q = a + np.outer(u, ab)
    return np.hypot(*(p - q).T)


def _rdp_open(pts: np.ndarray, eps_m: float) -> np.ndarray:
    keep = np.zeros(len(pts), dtype=bool)
    keep[0] = keep[-1] = True
    stack = [(0, len(pts) - 1)]
    while stack:
        i, j = stack.pop()
        if j <= i + 1:
            continue
        d = _seg_dist(pts[i + 1 : j], pts[i], pts[j])
        k = int(np.argmax(d))
        if d[k] > eps_m:
            m = i + 1 + k
            keep[m] = True
            stack.append((i, m))
            stack.append((m, j))
    return pts[keep]


def _extent(pts: np.ndarray) -> float:
    return float(np.ptp(pts[:, 0]) + np.ptp(pts[:, 1])) if len(pts) else 0.0


def fit_polylines_to_budget(
    polylines_m: Sequence[np.ndarray],
    closed: Sequence[bool],
    eps0_m: float,
    budget_bytes: int,
    size_of: Callable[[list[np.ndarray], list[bool], float], int],
    growth: float = 1.5,
    max_rounds: int = 12,
) -> tuple[list[np.ndarray], list[bool], float, int]:
    """Simplify until ``size_of(polylines, closed, eps)`` <= ``budget_bytes``.

    Parameters
    ----------
    polylines_m : the perception's world polylines, each (N, 2) float64.
    closed : one flag per polyline.
    eps0_m : the tolerance the perception already used (the starting point).
    size_of : encoded size in bytes of a message carrying these polylines and this eps.

    Returns
    -------
    (polylines, closed, eps_m, size_bytes) that fit; ``eps_m`` is the tolerance applied to the
    returned polylines (``eps0_m`` when they fit as given, else the raised one). The polylines
    may be fewer (smallest dropped whole) when no tolerance makes all of them fit. An empty
    list always fits.
    """
    order = sorted(range(len(polylines_m)), key=lambda i: -_extent(np.asarray(polylines_m[i])))
    polys = [np.asarray(polylines_m[i], dtype=np.float64).reshape(-1, 2) for i in order]
    flags = [bool(closed[i]) for i in order]
    eps = float(eps0_m)
    cur = polys
    size = size_of(cur, flags, eps)
    rounds = 0
    while size > budget_bytes and rounds < max_rounds:
        eps = max(eps, 1e-3) * growth
        cur = [rdp(p, eps, c) for p, c in zip(polys, flags, strict=True)]
        size = size_of(cur, flags, eps)
        rounds += 1
    while size > budget_bytes and cur:
        cur, flags = cur[:-1], flags[:-1]
        size = size_of(cur, flags, eps)
    return cur, flags, eps, size
