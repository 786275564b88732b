"""The paper's "naive follow-edge" baseline leader: chase the nearest raw edge vertex.

A pure edge tracker, as the baseline the paper compares against: no tangent look-ahead, no
heading low-pass, no speed schedule or formation feedback. Each tick it finds the perimeter
vertex nearest the leader (fire on its left, as ``tangent_follow`` orients the paths; border
segments are skipped), and heads straight at the next vertex pushed out by the stand-off on
the unburned side, at full speed. Fed unsimplified perimeters (``fusion-no-rdp``), it chases
every wiggle of the raw edge.
"""

from __future__ import annotations

import math

import numpy as np

from agents.tangent import TangentParams, TangentResult, oriented_paths

__all__ = ["LEADER_STRATEGIES", "naive_follow_edge"]

#: How a leader may steer: the paper's method, or the naive baseline.
LEADER_STRATEGIES: tuple[str, ...] = ("tangent", "naive-edge")


def naive_follow_edge(
    position_xy,
    polylines_m,
    closed,
    params: TangentParams | None = None,
    border=None,
) -> TangentResult | None:
    """Velocity at ``params.v0_mps`` straight at the vertex after the nearest one; None when no
    perimeter segment is usable."""
    params = params if params is not None else TangentParams()
    p = np.asarray(position_xy, dtype=np.float64)
    best = None
    for path, on_border in oriented_paths(polylines_m, closed, border):
        if len(path) < 2:
            continue
        usable = np.flatnonzero(~on_border)
        if not len(usable):
            continue
        d = np.hypot(*(path[usable] - p).T)
        j = int(np.argmin(d))
        if best is None or d[j] < best[0]:
            best = (float(d[j]), path, int(usable[j]))
    if best is None:
        return None
    dist, path, k = best
    k1 = min(k + 1, len(path) - 1)
    seg = path[k1] - path[k] if k1 != k else path[k] - path[k - 1]
    norm = float(np.hypot(*seg))
    if norm < 1e-9:
        return None
    t = seg / norm
    out = np.array([t[1], -t[0]])  # right of the direction of travel: the unburned side
    target = path[k1] + params.standoff_m * out
    aim = target - p
    heading = math.atan2(aim[1], aim[0]) if np.hypot(*aim) > 1e-9 else math.atan2(t[1], t[0])
    v = params.v0_mps
    return TangentResult(
        v * math.cos(heading),
        v * math.sin(heading),
        heading,
        dist - params.standoff_m,
        (float(path[k][0]), float(path[k][1])),
    )
