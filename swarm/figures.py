"""The mission report's figures from tracks and events: handovers, separation and collision
buffer, formation error, jitter, and how fast a killed leader was replaced (definitions in
``swarm.report``)."""

from __future__ import annotations

import math
from collections import defaultdict

import numpy as np

from agents.formation import FormationParams, rotate, slot_offset
from swarm.tracks import behind_on_track, interp_pose

__all__ = [
    "SETTLE_S",
    "find_handovers",
    "formation_error",
    "formation_error_series",
    "initial_leader",
    "jitter",
    "kill_figures",
    "separation",
]

#: Figures that need a settled team start this long after an agent's first record (and after
#: each handover), s.
SETTLE_S = 10.0


def find_handovers(tracks, events, t_end) -> list[dict]:
    claims = sorted(
        (e for e in events if e.get("kind") == "role" and e.get("reason") == "claimed"),
        key=lambda e: (e["term"], e["t_s"]),
    )
    # Winner per term: the lowest-id claimant (the election's tie-break between claimants).
    by_term: dict[int, list[dict]] = defaultdict(list)
    for e in claims:
        by_term[int(e["term"])].append(e)
    out = []
    prev_leader, prev_term = initial_leader(tracks), 0
    for term in sorted(by_term):
        cands = by_term[term]
        e = min(cands, key=lambda c: c["agent"])
        new = int(e["agent"])
        t_h = float(e["t_s"])
        gaps = []
        for i, tr in tracks.items():
            if tr["t"][-1] < t_h + 0.5 or (i == prev_leader and tr["t"][-1] < t_h + 1.0):
                continue  # not a survivor
            if i == prev_leader:
                continue
            rx = [g for r in tr["records"] for g in r.get("guidance_rx", [])]
            old = [g[0] for g in rx if g[3] == prev_term and g[0] <= t_h + 1e-6]
            new_rx = [g[0] for g in rx if g[3] >= term and g[0] >= t_h - 1e-6]
            last_old = max(old) if old else None
            first_new = t_h if i == new else min(new_rx) if new_rx else t_end
            if last_old is not None:
                gaps.append(first_new - last_old)
        out.append(
            {
                "t_s": round(t_h, 3),
                "old": prev_leader,
                "new": new,
                "term": term,
                "claimants": sorted({int(c["agent"]) for c in cands}),
                "gap_s": round(max(gaps), 3) if gaps else None,
            }
        )
        prev_leader, prev_term = new, term
    return out


def initial_leader(tracks) -> int | None:
    for _i, tr in sorted(tracks.items()):
        r = tr["records"][0]
        if r.get("role") == "leader":
            return int(r["id"])
    return None


def separation(tracks, buffer_m, layer_m, dt=0.1):
    """(closest 3-D distance, closest horizontal distance, violations, closest horizontal
    distance while within ``layer_m`` vertically), m, over ``dt``-spaced samples of the true
    positions of every pair alive at once. A violation is one sample of one pair closer than
    ``buffer_m`` horizontally *and* ``layer_m`` vertically: UAVs on different altitude layers
    may cross."""
    ids = sorted(tracks)
    if len(ids) < 2:
        return None, None, 0, None
    t0 = min(tr["t"][0] for tr in tracks.values())
    t1 = max(tr["t"][-1] for tr in tracks.values())
    grid = np.arange(t0, t1 + 1e-9, dt)
    pos, alive = {}, {}
    for i in ids:
        tr = tracks[i]
        pos[i] = np.column_stack([np.interp(grid, tr["t"], tr["xyz"][:, k]) for k in range(3)])
        alive[i] = (grid >= tr["t"][0]) & (grid <= tr["t"][-1])
    min3d, minh, violations, min_level = math.inf, math.inf, 0, math.inf
    for a_idx, a in enumerate(ids):
        for b in ids[a_idx + 1 :]:
            both = alive[a] & alive[b]
            if not both.any():
                continue
            d = pos[a][both] - pos[b][both]
            dh = np.hypot(d[:, 0], d[:, 1])
            d3 = np.sqrt(dh**2 + d[:, 2] ** 2)
            min3d = min(min3d, float(d3.min()))
            minh = min(minh, float(dh.min()))
            level = np.abs(d[:, 2]) < layer_m
            violations += int(((dh < buffer_m) & level).sum())
            if level.any():
                min_level = min(min_level, float(dh[level].min()))
    return min3d, minh, violations, (min_level if math.isfinite(min_level) else None)


def formation_error_series(tracks, formation, spacing_m):
    """(t_s, error_m, agent) arrays over every follower record with a valid leader: the
    horizontal distance from the follower's true position to its slot behind its leader's
    true track."""
    fp = FormationParams(spacing_m=spacing_m)
    ts, errs, ids = [], [], []
    for i, tr in tracks.items():
        for r in tr["records"]:
            if r.get("role") != "follower" or not r.get("valid_leader"):
                continue
            t = r["t_s"]
            lt = tracks.get(int(r["leader"]))
            if lt is None or int(r["leader"]) == i:
                continue
            slot = int(r.get("slot") or 0)
            if slot < 1:
                continue
            target = None
            if formation == "perimeter-slot":
                target = behind_on_track(lt, t, slot * spacing_m)
            if target is None:
                lp = interp_pose(lt, t)
                if lp is None:
                    continue
                p_l, yaw = lp
                target = p_l + rotate(yaw, slot_offset(slot, fp))
            ts.append(t)
            ids.append(i)
            errs.append(float(np.hypot(r["x"] - target[0], r["y"] - target[1])))
    return np.asarray(ts, dtype=float), np.asarray(errs, dtype=float), np.asarray(ids, int)


def formation_error(tracks, handover_times, formation, spacing_m, settle_s=SETTLE_S):
    """(RMS, samples, p95) of :func:`formation_error_series`, leaving out each agent's first
    ``settle_s`` and the ``settle_s`` after each handover."""
    t, e, ids = formation_error_series(tracks, formation, spacing_m)
    first = np.array([tracks[i]["t"][0] for i in ids], dtype=float)
    keep = t >= first + settle_s
    for th in handover_times:
        keep &= ~((t - th >= 0) & (t - th < settle_s))
    e = e[keep]
    if not len(e):
        return None, 0, None
    return float(np.sqrt(np.mean(e**2))), len(e), float(np.percentile(e, 95))


def jitter(tracks) -> dict:
    """Guidance inter-arrival jitter (ms) at followers and the leader's course jitter (deg)."""
    inter = []
    for tr in tracks.values():
        rx = sorted(g[0] for r in tr["records"] for g in r.get("guidance_rx", []))
        if len(rx) > 2:
            inter.extend(np.diff(rx).tolist())
    course_d2 = []
    for tr in tracks.values():
        rs = [
            r
            for r in tr["records"]
            if r.get("role") == "leader" and math.hypot(r["vx"], r["vy"]) > 2.0
        ]
        if len(rs) > 3:
            c = np.unwrap([math.atan2(r["vy"], r["vx"]) for r in rs])
            course_d2.extend(np.degrees(np.diff(c, 2)).tolist())
    return {
        "guidance_interarrival_jitter_ms": float(np.std(inter) * 1000.0) if inter else None,
        "leader_course_jitter_deg": float(np.sqrt(np.mean(np.square(course_d2))))
        if course_d2
        else None,
    }


def kill_figures(kill: dict, tracks, handovers) -> dict:
    """How fast the team replaced a killed leader: new-term guidance at every survivor."""
    t_k = float(kill["t_s"])
    after = [h for h in handovers if h["t_s"] >= t_k - 1e-6]
    out = {"t_s": t_k, "agent": kill.get("agent"), "new_leader": None, "replaced_within_s": None}
    if not after:
        return out
    h = after[0]
    out["new_leader"] = h["new"]
    worst = 0.0
    for i, tr in tracks.items():
        if i in (kill.get("agent"), h["new"]) or tr["t"][-1] < t_k + 0.5:
            continue
        rx = [g for r in tr["records"] for g in r.get("guidance_rx", [])]
        first = [g[0] for g in rx if g[3] >= h["term"] and g[0] >= t_k]
        if not first:
            return out
        worst = max(worst, min(first) - t_k)
    out["replaced_within_s"] = round(worst, 3)
    return out
