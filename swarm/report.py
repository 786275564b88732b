"""Mission figures from the out-of-band truth telemetry: summary.json, events.jsonl, tracks.png.

Every figure comes from the ``truth/<id>`` records the runtimes publish (true poses, what each
agent received and when) and from the sim's ground truth, never from what an agent believes.
Both the process launcher and the in-memory runner call ``summarize`` then ``write_outputs``.

Definitions
-----------
formation_rms_m
    RMS over followers and truth samples of ``|p_i - (p_L + R(psi_L) o_i)|`` with the *true*
    leader pose (psi_L its course over ground) and the follower's slot offset; perimeter-slot
    formations use the point ``slot * spacing`` behind the leader along the leader's true
    track. Samples count from ``settle_s`` after the start and after each handover, while the
    follower holds a valid leader.
min_separation_m
    Smallest 3-D distance between any two live agents (tracks interpolated on a common
    0.1 s grid). ``collision_violations`` counts grid instants where a pair is closer than
    ``collision_buffer_m`` horizontally *and* inside the altitude layer.
guidance_latency_ms
    Publish-to-receive over every guidance a follower accepted (receive time minus the
    message's timestamp, both mission time), percentiles p50/p95/p99. The leader stamps a
    guidance with the control tick that builds it and publishes it before running the camera
    frame due at that instant, so the leader's perception time is not in this figure.
    On simulated time (``--inproc``) it is the netem link's delay only (zero on a link
    without delay); the summary table then prints ``n/a (simulated time)`` for zeros.
guidance_age_ms_p95
    95th percentile over follower truth samples, from ``SETTLE_S`` after the follower's first
    record, of "now minus the timestamp of the newest accepted guidance".
loop_ms
    The leader's frame-to-publish processing time (wall clock, diagnostics), p50/p95: for
    each camera frame whose perimeter a sent guidance carried, from the frame's arrival (the
    sim's rendering stands in for the camera's capture and is left out) through the pipeline
    and handing the perimeter to the agent logic, plus the control tick that built that
    guidance (budget fit included) and its encode. The wait for the guidance schedule is not
    included; frames superseded before any guidance carried them give no sample.
handovers
    One entry per new leadership term that was claimed: ``t_s`` of the claim, ``old`` and
    ``new`` leader, ``gap_s`` = the longest time any survivor went between the last guidance
    of the old term and the first of the new one (the new leader counts to its claim).
perimeter_iou
    Followers' latest received perimeter (filled) against the sim's burning-or-burned ground,
    evaluated inside the footprint of the frame that perimeter came from, at that frame's time;
    averaged over the (1 Hz) samples of the run.
path_length_norm
    Mean path length per UAV divided by the truth perimeter length at the end.
agents[i].final_role, last_role, alive_at_end
    ``last_role`` is the role of the agent's last truth record. ``alive_at_end`` is false for
    an agent that was killed (``kill`` or a ``killed`` event), exited early (an ``exited``
    event) or whose truth stream ended more than ``END_MARGIN_S`` before the mission's end;
    its ``final_role`` is then ``"killed"`` (killed on purpose) or ``"stopped"`` instead of
    the role it last reported, so that a dead leader is not listed as a second leader.
"""

from __future__ import annotations

import json
import math
from collections import defaultdict
from pathlib import Path

import numpy as np

from agents.formation import FormationParams, rotate, slot_offset
from swarm.perimeter_figures import boundary_jitter_m, perimeter_iou, perimeter_length_m

__all__ = ["load_truth", "summarize", "tracks_by_agent", "write_outputs"]

SETTLE_S = 10.0
#: An agent whose last truth record is older than this at the mission's end did not finish, s.
END_MARGIN_S = 1.0


def load_truth(payloads) -> list[dict]:
    """Decode truth payloads (bytes/str JSON) into records, skipping undecodable ones."""
    out = []
    for p in payloads:
        try:
            out.append(json.loads(p))
        except (ValueError, TypeError):
            continue
    return out


def _pct(values, q) -> float | None:
    v = [x for x in values if x is not None and math.isfinite(x)]
    return float(np.percentile(v, q)) if v else None


def _pcts(values, qs=(50, 95, 99)) -> dict:
    return {f"p{q}": _pct(values, q) for q in qs}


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


def _interp_pose(track: dict, t: float):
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


def _behind_on_track(track: dict, t: float, arc_m: float):
    ts, xyz = track["t"], track["xyz"]
    k = int(np.searchsorted(ts, t, side="right"))
    pts = xyz[:k, :2][::-1]
    head = _interp_pose(track, t)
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


def _handovers(tracks, events, t_end) -> list[dict]:
    claims = sorted(
        (e for e in events if e.get("kind") == "role" and e.get("reason") == "claimed"),
        key=lambda e: (e["term"], e["t_s"]),
    )
    # Winner per term: the lowest-id claimant (the election's tie-break between claimants).
    by_term: dict[int, list[dict]] = defaultdict(list)
    for e in claims:
        by_term[int(e["term"])].append(e)
    out = []
    prev_leader, prev_term = _initial_leader(tracks), 0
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


def _initial_leader(tracks) -> int | None:
    for _i, tr in sorted(tracks.items()):
        r = tr["records"][0]
        if r.get("role") == "leader":
            return int(r["id"])
    return None


def _separation(tracks, buffer_m, layer_m, dt=0.1):
    ids = sorted(tracks)
    if len(ids) < 2:
        return None, None, 0
    t0 = min(tr["t"][0] for tr in tracks.values())
    t1 = max(tr["t"][-1] for tr in tracks.values())
    grid = np.arange(t0, t1 + 1e-9, dt)
    pos, alive = {}, {}
    for i in ids:
        tr = tracks[i]
        pos[i] = np.column_stack([np.interp(grid, tr["t"], tr["xyz"][:, k]) for k in range(3)])
        alive[i] = (grid >= tr["t"][0]) & (grid <= tr["t"][-1])
    min3d, minh, violations = math.inf, math.inf, 0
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
            violations += int(((dh < buffer_m) & (np.abs(d[:, 2]) < layer_m)).sum())
    return min3d, minh, violations


def _formation(tracks, handover_times, formation, spacing_m, settle_s=SETTLE_S):
    fp = FormationParams(spacing_m=spacing_m)
    errs = []
    for i, tr in tracks.items():
        for r in tr["records"]:
            if r.get("role") != "follower" or not r.get("valid_leader"):
                continue
            t = r["t_s"]
            if t < tr["t"][0] + settle_s or any(0 <= t - th < settle_s for th in handover_times):
                continue
            lt = tracks.get(int(r["leader"]))
            if lt is None or int(r["leader"]) == i:
                continue
            slot = int(r.get("slot") or 0)
            if slot < 1:
                continue
            target = None
            if formation == "perimeter-slot":
                target = _behind_on_track(lt, t, slot * spacing_m)
            if target is None:
                lp = _interp_pose(lt, t)
                if lp is None:
                    continue
                p_l, yaw = lp
                target = p_l + rotate(yaw, slot_offset(slot, fp))
            errs.append(float(np.hypot(r["x"] - target[0], r["y"] - target[1])))
    if not errs:
        return None, 0, None
    e = np.asarray(errs)
    return float(np.sqrt(np.mean(e**2))), len(errs), float(np.percentile(e, 95))


def _jitter(tracks) -> dict:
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


def summarize(
    truth_records: list[dict],
    events: list[dict],
    scenario,
    seed: int,
    *,
    world=None,
    formation: str | None = None,
    spacing_m: float | None = None,
    buffer_m: float | None = None,
    layer_m: float | None = None,
    link_stats: dict | None = None,
    kill: dict | None = None,
    extra: dict | None = None,
) -> dict:
    """The mission's summary.json as a dict (see the module docstring for definitions).

    Parameters
    ----------
    truth_records : decoded ``truth/<id>`` records (any order, any agents); raw JSON payloads
        are decoded first.
    events : the runtimes' event dicts (``t_s``, ``agent``, ``kind``, ...).
    scenario : sim.Scenario (or its name).
    world : sim.World for the perimeter figures (None skips them).
    kill : ``{"t_s", "agent"}`` when a leader was killed on purpose.
    """
    if truth_records and isinstance(truth_records[0], bytes | str):
        truth_records = load_truth(truth_records)
    tracks = tracks_by_agent(truth_records)
    # Formation geometry and buffers: as given, else as the runtimes recorded them.
    first = truth_records[0] if truth_records else {}
    formation = formation or first.get("formation", "offset")
    spacing_m = float(spacing_m if spacing_m is not None else first.get("spacing_m", 15.0))
    buffer_m = float(buffer_m if buffer_m is not None else first.get("buffer_m", 8.0))
    if layer_m is None:
        layer_m = first.get("layer_m")
    if layer_m is None:
        layer_m = 0.75 * float(getattr(scenario, "alt_separation_m", 8.0))
    t_end = max((tr["t"][-1] for tr in tracks.values()), default=0.0)
    t_start = min((tr["t"][0] for tr in tracks.values()), default=0.0)
    handovers = _handovers(tracks, events, t_end)
    formation_rms, n_form, formation_p95 = _formation(
        tracks, [h["t_s"] for h in handovers], formation, spacing_m
    )
    min3d, minh, violations = _separation(tracks, buffer_m, layer_m)
    latencies, ages, loops = [], [], []
    leader_sent = {}
    sent = recv = malformed = stale = dup = 0
    killed_ids = {e.get("agent") for e in events if e.get("kind") == "killed"}
    if kill is not None:
        killed_ids.add(kill.get("agent"))
    exited_ids = {e.get("agent") for e in events if e.get("kind") == "exited"}
    agents = []
    for i, tr in sorted(tracks.items()):
        rs = tr["records"]
        last = rs[-1]
        roles = set()
        for r in rs:
            roles.update(r.get("roles_held", [r.get("role")]))
            for g in r.get("guidance_rx", []):
                latencies.append((g[0] - g[1]) * 1000.0)
            settled = r["t_s"] >= tr["t"][0] + SETTLE_S
            if r.get("role") == "follower" and r.get("guidance_age_s") is not None and settled:
                ages.append(r["guidance_age_s"] * 1000.0)
            loops.extend(r.get("loop_ms", []))
            for s in r.get("sent_guidance", []):
                leader_sent[(i, s["term"], s["seq"])] = s
        c = last.get("counters", {})
        sent += c.get("sent", 0)
        recv += c.get("received", 0)
        malformed += c.get("malformed", 0)
        stale += c.get("stale", 0)
        dup += c.get("duplicate", 0)
        agents.append(
            {
                "id": i,
                "pid": last.get("pid"),
                "roles_held": sorted(roles),
                "path_length_m": round(float(last.get("path_m", 0.0)), 2),
                "final_role": _final_role(i, tr, last, killed_ids, exited_ids, t_end),
                "last_role": last.get("role"),
                "alive_at_end": _final_role(i, tr, last, killed_ids, exited_ids, t_end)
                not in ("killed", "stopped"),
                "final_mode": last.get("mode"),
                "nav_err_max_m": round(max(r.get("nav_err_m", 0.0) for r in rs), 3),
                "guidance_rx": sum(len(r.get("guidance_rx", [])) for r in rs),
            }
        )
    iou, n_iou = perimeter_iou(tracks, world, leader_sent)
    path_norm = None
    perim_len = None
    if world is not None and agents:
        perim_len = perimeter_length_m(world, t_end)
        if perim_len > 0:
            path_norm = float(np.mean([a["path_length_m"] for a in agents]) / perim_len)
    modes = defaultdict(int)
    for e in events:
        if e.get("kind") == "mode":
            modes[e["new"]] += 1
    sizes = [s["size_bytes"] for s in leader_sent.values()]
    summary = {
        "scenario": getattr(scenario, "name", str(scenario)),
        "seed": int(seed),
        "duration_s": round(t_end - t_start, 3),
        "n_agents": len(agents),
        "agents": agents,
        "formation": formation,
        "formation_rms_m": formation_rms,
        "formation_p95_m": formation_p95,
        "formation_samples": n_form,
        "min_separation_m": None if min3d is None or not math.isfinite(min3d) else min3d,
        "min_horizontal_separation_m": None if minh is None or not math.isfinite(minh) else minh,
        "collision_buffer_m": buffer_m,
        "collision_violations": violations,
        "guidance_latency_ms": _pcts(latencies),
        "guidance_age_ms_p95": _pct(ages, 95),
        "handovers": handovers,
        "messages": {
            "sent": sent,
            "received": recv,
            "malformed": malformed,
            "stale": stale,
            "duplicate": dup,
        },
        "guidance_bytes": {"max": max(sizes) if sizes else None, "p50": _pct(sizes, 50)},
        "perimeter_iou": iou,
        "perimeter_iou_samples": n_iou,
        "perimeter_length_m": perim_len,
        "path_length_norm": path_norm,
        "loop_ms": _pcts(loops, (50, 95)),
        "mode_entries": dict(modes),
        **_jitter(tracks),
        "boundary_jitter_m": boundary_jitter_m(tracks),
    }
    if link_stats is not None:
        summary["link_stats"] = link_stats
    if kill is not None:
        summary["kill"] = _kill_figures(kill, tracks, handovers)
    if extra:
        summary.update(extra)
    return summary


def _final_role(i, track, last: dict, killed_ids, exited_ids, t_end: float):
    """The role an agent ended the mission in: ``"killed"``/``"stopped"`` when it did not live
    to the end (see the module docstring), else its last reported role."""
    if i in killed_ids:
        return "killed"
    if i in exited_ids or track["t"][-1] < t_end - END_MARGIN_S:
        return "stopped"
    return last.get("role")


def _kill_figures(kill: dict, tracks, handovers) -> dict:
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


def write_outputs(
    out_dir, summary: dict, events: list[dict], truth_records: list[dict], world
) -> None:
    """Write summary.json, events.jsonl and tracks.png into ``out_dir`` (created)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=_json_default) + "\n")
    with (out / "events.jsonl").open("w") as f:
        for e in sorted(events, key=lambda e: (e.get("t_s", 0.0), e.get("agent", 0))):
            f.write(json.dumps(e, default=_json_default) + "\n")

    from swarm.plot import plot_tracks  # matplotlib only when writing

    plot_tracks(out / "tracks.png", truth_records, world, summary)


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)
