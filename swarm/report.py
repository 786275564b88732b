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
    Publish-to-receive over every guidance a follower accepted (its arrival minus the
    message's timestamp, both mission time; an agent process stamps the arrival in its pump
    thread and handles the guidance at its next scheduled step), percentiles p50/p95/p99. The
    leader stamps a guidance with the control tick that builds it and publishes it before
    running the camera frame due at that instant, so the leader's perception time is not in
    this figure.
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

from swarm.figures import (
    SETTLE_S,
    find_handovers,
    formation_error,
    jitter,
    kill_figures,
    separation,
)
from swarm.perimeter_figures import boundary_jitter_m, perimeter_iou, perimeter_length_m
from swarm.telemetry import REJECTED_REASONS
from swarm.tracks import load_truth, percentile_of, percentiles_of, tracks_by_agent

__all__ = ["summarize", "write_outputs"]
#: An agent whose last truth record is older than this at the mission's end did not finish, s.
END_MARGIN_S = 1.0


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
    handovers = find_handovers(tracks, events, t_end)
    formation_rms, n_form, formation_p95 = formation_error(
        tracks, [h["t_s"] for h in handovers], formation, spacing_m
    )
    min3d, minh, violations, min_level = separation(tracks, buffer_m, layer_m)
    latencies, ages, loops = [], [], []
    leader_sent = {}
    sent = recv = malformed = stale = dup = held = 0
    rejected = dict.fromkeys(REJECTED_REASONS, 0)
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
        held += c.get("frames_repeated", 0)
        for reason in rejected:
            rejected[reason] += c.get(f"rejected_{reason}", 0)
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
        "collision_layer_m": float(layer_m),
        # a loss of separation as a safety reviewer counts it: both minima infringed at once
        "collision_definition": (
            f"10 Hz samples of true positions where two UAVs are closer than {buffer_m:g} m "
            f"horizontally while less than {float(layer_m):g} m apart vertically"
        ),
        "collision_violations": violations,
        "min_horizontal_separation_same_layer_m": min_level,
        # the agents' own alarms (on their navigation estimates, horizontal only): AVOID entries
        "buffer_breach_events": sum(1 for e in events if e.get("kind") == "buffer_breach"),
        "guidance_latency_ms": percentiles_of(latencies),
        "guidance_age_ms_p95": percentile_of(ages, 95),
        "handovers": handovers,
        "messages": {
            "sent": sent,
            "received": recv,
            "malformed": malformed,
            "stale": stale,
            "duplicate": dup,
        },
        "rejected": rejected,
        "guidance_bytes": {"max": max(sizes) if sizes else None, "p50": percentile_of(sizes, 50)},
        "perimeter_iou": iou,
        "perimeter_iou_samples": n_iou,
        "perimeter_length_m": perim_len,
        "path_length_norm": path_norm,
        "loop_ms": percentiles_of(loops, (50, 95)),
        # leader frames the thermal camera repeated (FFC freeze): held, not georeferenced again
        "thermal_frames_held": held,
        "mode_entries": dict(modes),
        **jitter(tracks),
        "boundary_jitter_m": boundary_jitter_m(tracks),
    }
    if link_stats is not None:
        summary["link_stats"] = link_stats
    if kill is not None:
        summary["kill"] = kill_figures(kill, tracks, handovers)
    if extra:
        summary.update(extra)
    return round_figures(summary)


#: A figure's resolution, by the end of its name (the first that matches).
_RESOLUTION = (("_m2", 1), ("_deg", 3), ("_ms", 3), ("_mps", 3), ("_s", 3), ("_m", 3))


def round_figures(obj, key: str = ""):
    """``obj`` with every float rounded to its figure's resolution (mm, ms, 0.001 s, 0.001°
    by the name's unit, else 6 decimals), so that 8.9e-13 reads 0.0 and 16.999999999999996
    reads 17.0. Dicts and lists are rounded through; their keys name the unit."""
    if isinstance(obj, dict):
        return {k: round_figures(v, str(k) if isinstance(k, str) else key) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [round_figures(v, key) for v in obj]
    if isinstance(obj, float | np.floating) and not isinstance(obj, bool):
        value = float(obj)
        if not math.isfinite(value):
            return value
        digits = next((d for suffix, d in _RESOLUTION if key.endswith(suffix)), 6)
        return round(value, digits) + 0.0  # + 0.0: no -0.0
    return obj


def _final_role(i, track, last: dict, killed_ids, exited_ids, t_end: float):
    """The role an agent ended the mission in: ``"killed"``/``"stopped"`` when it did not live
    to the end (see the module docstring), else its last reported role."""
    if i in killed_ids:
        return "killed"
    if i in exited_ids or track["t"][-1] < t_end - END_MARGIN_S:
        return "stopped"
    return last.get("role")


def write_outputs(
    out_dir, summary: dict, events: list[dict], truth_records: list[dict], world
) -> None:
    """Write summary.json, events.jsonl, tracks.png (and coverage.png when the summary has the
    fire map's figures) into ``out_dir`` (created)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=_json_default) + "\n")
    with (out / "events.jsonl").open("w") as f:
        for e in sorted(events, key=lambda e: (e.get("t_s", 0.0), e.get("agent", 0))):
            f.write(json.dumps(e, default=_json_default) + "\n")

    from swarm.plot import plot_coverage, plot_tracks  # matplotlib only when writing

    plot_tracks(out / "tracks.png", truth_records, world, summary)
    if summary.get("fire_map"):
        plot_coverage(out / "coverage.png", summary["fire_map"])


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)
