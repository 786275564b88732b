"""Truth telemetry: what a runtime publishes under ``truth/<id>`` for the mission report.

Out-of-band and never impaired; no agent logic reads it. One JSON object per record: the true
pose and velocity, role/mode/term/leader, guidance receipts since the last record
(``[recv_s, ts_s, sender, term, seq]``), guidance sent since the last record (with the footprint
and time of the frame its perimeter came from), the leader's loop times, counters, and at
``perimeter_truth_hz`` the agent's latest perimeter picture.
"""

from __future__ import annotations

import json
import math

import numpy as np

__all__ = ["REJECTED_REASONS", "advance", "mode_name", "role_name", "truth_record"]


#: Why a radio frame is turned away: a tag that does not verify (or a key id not ours), no tag
#: where the team signs, a replayed or duplicated seq (or one too old for the window), guidance
#: the election does not follow (an old term, or a sender that is not the leader of its term),
#: and anything else that is not a valid frame for its key and sender.
REJECTED_REASONS: tuple[str, ...] = ("bad_tag", "unsigned", "replay", "stale_term", "malformed")


def advance(t_next: float, period: float, now_s: float) -> float:
    """The next due time of a periodic duty after ``now_s``."""
    t_next += period
    return t_next if t_next > now_s else now_s + period


def truth_record(rt, now_s: float) -> bytes:
    """The ``truth/<id>`` JSON record of runtime ``rt`` at ``now_s`` (drains its pending
    receive/send/loop lists, so each item is published once)."""
    a, tr = rt.agent, rt.truth
    sol = rt.nav.solution(now_s)
    err = math.hypot(sol.x_m - tr.x_m, sol.y_m - tr.y_m)
    rx = a.guidance_rx
    a.guidance_rx = []
    sent = a.sent_guidance
    a.sent_guidance = []
    loop = rt._pending_loop_ms
    rt._pending_loop_ms = []
    age = None
    if a.last_valid_guidance_ts_s is not None:
        age = now_s - a.last_valid_guidance_ts_s
    rec = {
        "id": rt.id,
        "pid": rt.pid,
        "t_s": round(now_s, 4),
        "x": tr.x_m,
        "y": tr.y_m,
        "z": tr.z_m,
        "yaw": tr.yaw_rad,
        "vx": tr.vx_mps,
        "vy": tr.vy_mps,
        "est": [sol.x_m, sol.y_m, sol.z_m],
        "nav_err_m": err,
        "pos_sigma_m": sol.pos_sigma_m,
        "gnss": sol.gnss_status,
        "role": role_name(a.role),
        "mode": mode_name(int(a.mode)),
        "term": a.lead.term,
        "leader": a.lead.leader,
        "valid_leader": a.lead.has_valid_leader(now_s),
        "slot": a.slot() if not a.is_leader else 0,
        "target": None if a.target_xy is None else [float(v) for v in a.target_xy],
        "health": a.health(now_s),
        "battery": rt.battery_frac,
        "path_m": rt._path_m,
        "guidance_age_s": age,
        "guidance_rx": [list(r) for r in rx],
        "sent_guidance": sent,
        "loop_ms": loop,
        "counters": dict(rt.counters),
        "roles_held": sorted(role_name(r) for r in rt._roles_held),
        # The geometry the report needs to score formation and buffers, from the source.
        "formation": rt.config.formation,
        "spacing_m": a.p.formation_params.spacing_m,
        "buffer_m": a.p.avoid.buffer_m,
        "layer_m": a.p.avoid.layer_m,
    }
    if a.is_leader and rt._last_frame is not None:
        rec["frame"] = rt._last_frame
    if now_s >= rt._next["perimeter"]:
        rt._next["perimeter"] = advance(
            rt._next["perimeter"], 1.0 / rt.config.perimeter_truth_hz, now_s
        )
        if a.perimeter:
            rec["perimeter"] = {
                "polylines_m": [np.asarray(p).round(2).tolist() for p in a.perimeter],
                "closed": list(a.perimeter_closed),
                "src": a.perimeter_src,
                "footprint_m": None
                if a.perimeter_footprint is None
                else np.asarray(a.perimeter_footprint).tolist(),
            }
    return json.dumps(rec, separators=(",", ":")).encode("utf-8")


_MODE_NAMES = {0: "NOMINAL", 1: "DEGRADED", 2: "HANDOVER", 3: "AVOID", 4: "SAFE_HOLD"}
_ROLE_NAMES = {0: "follower", 1: "leader", 2: "candidate"}


def mode_name(m: int) -> str:
    return _MODE_NAMES.get(int(m), str(m))


def role_name(r: int) -> str:
    return _ROLE_NAMES.get(int(r), str(r))
