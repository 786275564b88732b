"""Truth records as per-agent tracks, and the percentile helpers the figures share."""

from __future__ import annotations

import json
import math
from collections import defaultdict

import numpy as np

__all__ = [
    "behind_on_track",
    "interp_pose",
    "load_truth",
    "percentile_of",
    "percentiles_of",
    "tracks_by_agent",
]


def load_truth(payloads) -> list[dict]:
    """Decode truth payloads (bytes/str JSON) into records, skipping undecodable ones."""
    out = []
    for p in payloads:
        try:
            out.append(json.loads(p))
        except (ValueError, TypeError):
            continue
    return out


def percentile_of(values, q) -> float | None:
    v = [x for x in values if x is not None and math.isfinite(x)]
    return float(np.percentile(v, q)) if v else None


def percentiles_of(values, qs=(50, 95, 99)) -> dict:
    return {f"p{q}": percentile_of(values, q) for q in qs}


def tracks_by_agent(records: list[dict]) -> dict[int, dict[str, np.ndarray]]:
    by_id: dict[int, list[dict]] = defaultdict(list)
    for r in records:
        by_id[int(r["id"])].append(r)
    tracks = {}
    for i, rs in by_id.items():
        rs.sort(key=lambda r: r["t_s"])
        tracks[i] = {
            "t": np.array([r["t_s"] for r in rs]),
            "xyz": np.array([[r["x"], r["y"], r["z"]] for r in rs]),
            "v": np.array([[r.get("vx", 0.0), r.get("vy", 0.0)] for r in rs]),
            "yaw": np.array([r.get("yaw", 0.0) for r in rs]),
            "records": rs,
        }
    return tracks


def interp_pose(track: dict, t: float):
    ts = track["t"]
    if t < ts[0] - 0.3 or t > ts[-1] + 0.3:
        return None
    x = np.interp(t, ts, track["xyz"][:, 0])
    y = np.interp(t, ts, track["xyz"][:, 1])
    vx = np.interp(t, ts, track["v"][:, 0])
    vy = np.interp(t, ts, track["v"][:, 1])
    k = int(np.clip(np.searchsorted(ts, t), 0, len(ts) - 1))
    yaw = math.atan2(vy, vx) if math.hypot(vx, vy) > 1.0 else float(track["yaw"][k])
    return np.array([x, y]), yaw


def behind_on_track(track: dict, t: float, arc_m: float):
    ts, xyz = track["t"], track["xyz"]
    k = int(np.searchsorted(ts, t, side="right"))
    pts = xyz[:k, :2][::-1]
    head = interp_pose(track, t)
    if head is None or len(pts) == 0:
        return None
    prev, remaining = head[0], arc_m
    for q in pts:
        d = float(np.hypot(*(q - prev)))
        if d >= remaining and d > 0:
            return prev + (q - prev) * (remaining / d)
        remaining -= d
        prev = q
    return None
