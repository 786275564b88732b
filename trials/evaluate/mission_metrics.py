"""The paper's mission metrics that the swarm summary does not already carry, from the truth
telemetry of one in-process mission (pure functions over records and the sim's world).

Definitions (paper, "Metrics"):

iou_series
    Perimeter coverage over time: the followers' received-perimeter IoU inside the source
    frame's footprint (``swarm.perimeter_figures.perimeter_iou``, the summary's own figure),
    evaluated per time bin instead of over the whole mission.
heading_jitter_deg
    Boundary jitter as the temporal variation of vertex headings: between two consecutive
    perimeters a follower received, each new segment is matched to the previous perimeter's
    segment nearest its midpoint; the figure is the mean absolute heading change (degrees,
    folded to [0, 90] since a front has no direction), averaged over followers and updates.
    Segments along the footprint's border (midpoint within ``BORDER_TOL_M`` of it) are left
    out on both sides, as for the signed distance: they are the image border, not fire edge.
sd_mean_m, sd_std_m, sd_abs_p95_m
    Boundary jitter as signed-distance statistics: the signed distance of every received
    vertex to the sim's true perimeter at the source frame's time (+ outside the burned area),
    its mean (bias), standard deviation (spread) and 95th percentile of its magnitude.
    Vertices within ``BORDER_TOL_M`` of the frame's footprint edge are left out (the
    pipeline closes a cut region along the image border; that is not fire edge).
leader_speed_mps
    What the team really flew: the leader's median true ground speed over the mission's last
    two thirds.
"""

from __future__ import annotations

import math

import numpy as np

#: A received vertex this close to its frame's footprint edge is a border cut, not fire edge, m.
BORDER_TOL_M = 2.0

__all__ = [
    "heading_jitter_deg",
    "iou_series",
    "leader_sent",
    "leader_speed_mps",
    "signed_distance_stats",
]


def leader_speed_mps(tracks: dict, *, skip_frac: float = 1.0 / 3.0) -> float | None:
    """Median true ground speed of whoever leads, over the mission's last two thirds (the
    first third is the climb-out, acceleration and the search for the fire)."""
    t_end = max((float(tr["t"][-1]) for tr in tracks.values()), default=0.0)
    speeds = [
        math.hypot(*tr["v"][k])
        for tr in tracks.values()
        for k, r in enumerate(tr["records"])
        if r.get("role") == "leader" and r["t_s"] >= skip_frac * t_end
    ]
    return float(np.median(speeds)) if speeds else None


def leader_sent(tracks: dict) -> dict:
    """Every guidance a leader sent, by (sender, term, seq), as the summary indexes them."""
    out = {}
    for i, tr in tracks.items():
        for r in tr["records"]:
            for s in r.get("sent_guidance", []):
                out[(i, s["term"], s["seq"])] = s
    return out


def iou_series(tracks: dict, world, bin_s: float) -> list[tuple[float, float]]:
    """(bin start s, mean IoU) per time bin of ``bin_s`` with at least one sample."""
    from swarm.perimeter_figures import perimeter_iou

    sent = leader_sent(tracks)
    t_end = max((float(tr["t"][-1]) for tr in tracks.values()), default=0.0)
    out = []
    for k in range(math.ceil(t_end / bin_s) + 1):
        lo, hi = k * bin_s, (k + 1) * bin_s
        window = {
            i: {**tr, "records": [r for r in tr["records"] if lo <= r["t_s"] < hi]}
            for i, tr in tracks.items()
        }
        iou, n = perimeter_iou(window, world, sent)
        if n and iou is not None:
            out.append((lo, float(iou)))
    return out


def _received(tracks: dict):
    """Per follower, its distinct received perimeters in time order: (src, polylines)."""
    for tr in tracks.values():
        seen = None
        out = []
        for r in tr["records"]:
            per = r.get("perimeter")
            if not per or r.get("role") == "leader":
                continue
            src = per.get("src") or {}
            ident = (src.get("sender"), src.get("term"), src.get("seq"))
            if ident == seen:
                continue
            seen = ident
            polys = [np.asarray(p, dtype=float).reshape(-1, 2) for p in per["polylines_m"]]
            keep = [p for p in polys if len(p) >= 2]
            out.append((src, keep, per["closed"], per.get("footprint_m")))
        yield out


def _segments(polys, closed) -> tuple[np.ndarray, np.ndarray]:
    """Midpoints (M, 2) and headings (M,) of every segment."""
    mids, heads = [], []
    for p, c in zip(polys, closed, strict=False):
        q = np.vstack([p, p[:1]]) if c and len(p) >= 3 else p
        d = np.diff(q, axis=0)
        keep = np.hypot(d[:, 0], d[:, 1]) > 1e-9
        mids.append(0.5 * (q[:-1] + q[1:])[keep])
        heads.append(np.arctan2(d[keep, 1], d[keep, 0]))
    if not mids:
        return np.zeros((0, 2)), np.zeros(0)
    return np.vstack(mids), np.concatenate(heads)


def _fire_edge(mids: np.ndarray, heads: np.ndarray, footprint) -> tuple[np.ndarray, np.ndarray]:
    """The segments that are fire edge: those whose midpoint lies farther than
    ``BORDER_TOL_M`` from the frame's footprint edge (a border cut moves and turns with the
    camera, not with the fire)."""
    if footprint is None or len(footprint) < 3 or not len(mids):
        return mids, heads
    keep = np.abs(_signed_distance(mids, [np.asarray(footprint, dtype=float)])) > BORDER_TOL_M
    return mids[keep], heads[keep]


def heading_jitter_deg(tracks: dict) -> float | None:
    """Mean absolute change of segment heading between consecutive received perimeters."""
    vals = []
    for seq in _received(tracks):
        prev = None
        for _src, polys, closed, footprint in seq:
            mids, heads = _fire_edge(*_segments(polys, closed), footprint)
            if prev is not None and len(mids) and len(prev[0]):
                d2 = ((mids[:, None, :] - prev[0][None, :, :]) ** 2).sum(axis=2)
                match = prev[1][d2.argmin(axis=1)]
                diff = np.abs((heads - match + math.pi / 2) % math.pi - math.pi / 2)
                vals.append(float(np.degrees(diff).mean()))
            prev = (mids, heads)
    return float(np.mean(vals)) if vals else None


def _signed_distance(points: np.ndarray, rings: list[np.ndarray]) -> np.ndarray:
    """Distance of each point to the nearest ring edge, negative inside any ring (the
    pipeline's exact polyline signed distance, ``pipeline.metrics``, in the rings' units)."""
    from pipeline.metrics import polyline_signed_distance_px

    rings = [np.asarray(r, dtype=float) for r in rings]
    return polyline_signed_distance_px(rings, [True] * len(rings), points)


def signed_distance_stats(tracks: dict, world, *, max_updates: int = 40) -> dict:
    """Signed distance (m) of received vertices to the true perimeter at the frame's time."""
    sent = leader_sent(tracks)
    vals = []
    for seq in _received(tracks):
        step = max(1, len(seq) // max_updates)
        for src, polys, _closed, footprint in seq[::step]:
            info = sent.get((src.get("sender"), src.get("term"), src.get("seq"))) or {}
            t_s = (info.get("src") or {}).get("frame_t_s", info.get("t_s"))
            if t_s is None or not polys:
                continue
            pts = np.vstack(polys)
            if footprint is not None and len(footprint) >= 3:
                # vertices on the camera footprint's border close the frame, not the fire
                edge_m = np.abs(_signed_distance(pts, [np.asarray(footprint, dtype=float)]))
                pts = pts[edge_m > BORDER_TOL_M]
            rings = [r for r in world.truth_polygons_m(float(t_s)) if len(r) >= 3]
            if rings and len(pts):
                vals.append(_signed_distance(pts, rings))
    if not vals:
        return {"sd_mean_m": None, "sd_std_m": None, "sd_abs_p95_m": None}
    v = np.concatenate(vals)
    return {
        "sd_mean_m": float(v.mean()),
        "sd_std_m": float(v.std()),
        "sd_abs_p95_m": float(np.percentile(np.abs(v), 95)),
    }
