"""epsilon scheduling: keep each Guidance inside the byte budget by simplifying harder.

The paper's discussion names "epsilon scheduling" as the guard against over-long messages:
instead of truncating a message (which would cut a polygon open), the leader re-runs
Ramer-Douglas-Peucker (``pipeline.rdp``, the perception's own) on the world polylines
with a larger tolerance until the encoded size
fits. Only when even the coarsest useful shapes do not fit are the smallest polylines left out
(whole, never cut), largest-first order kept.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from pipeline.rdp import rdp, rdp_ring

__all__ = ["fit_polylines_to_budget"]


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
        cur = [rdp_ring(p, eps) if c else rdp(p, eps) for p, c in zip(polys, flags, strict=True)]
        size = size_of(cur, flags, eps)
        rounds += 1
    while size > budget_bytes and cur:
        cur, flags = cur[:-1], flags[:-1]
        size = size_of(cur, flags, eps)
    return cur, flags, eps, size
