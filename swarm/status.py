"""The launcher's live status line, closing table and transport figures, and ``emberline
agent``'s status and closing lines: pure functions of truth records.

Inputs are the latest ``truth/<id>`` record per agent (dicts as the runtime publishes them:
``role``, ``mode``, ``guidance_age_s``, ``x``, ``y``, ``yaw``, ``target``...), so the same
functions serve the process launcher, the agent process and anything replaying a run.
Headings a person reads are degrees clockwise from north (:func:`heading_deg`); the records
keep ENU radians.

The status line's codes (``emberline swarm --help`` prints the same table, :data:`LEGEND`)::

    t=  12.3s/60s   mission time / planned duration
    0:L/NOM         agent 0 is the leader, in mode NOMINAL
      role          L leader, F follower, C candidate (claiming the lead), ? not known
      mode          NOM nominal, DEG degraded (GNSS poor: dead reckoning), HND handover
                    (leader weak or silent: reselection), AVD avoiding a peer inside the
                    collision buffers, SAF safe hold (dead reckoning too long: climb and hold)
    2:?             agent 2 not heard from yet
    3:x             agent 3 gone (its process exited or was killed)
    age 0.25s       the worst follower's guidance age: time since its last valid guidance
    form 5.0m       the worst follower's distance from its formation slot
    hdg 274         (agent) heading, degrees clockwise from north
    peers 0,2 (2/2) (agent) the peers whose liveliness it sees, of the team's others
    -               nothing to show yet
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Mapping, Sequence

__all__ = [
    "LEGEND",
    "format_agent_status",
    "format_agent_summary",
    "format_status",
    "format_summary_table",
    "formation_error_m",
    "guidance_loss",
    "heading_deg",
    "percentiles",
]

#: The status line's codes, as ``emberline swarm --help`` prints them: the module doc's table
#: (empty under ``python -OO``, which drops docstrings).
LEGEND = (__doc__ or "::").split("::", 1)[1].strip("\n").rstrip()

_ROLE = {"leader": "L", "follower": "F", "candidate": "C"}
_MODE = {"NOMINAL": "NOM", "DEGRADED": "DEG", "HANDOVER": "HND", "AVOID": "AVD", "SAFE_HOLD": "SAF"}


def formation_error_m(record: Mapping) -> float | None:
    """Horizontal distance (m) from a follower's true position to its formation target."""
    target = record.get("target")
    if record.get("role") != "follower" or not target:
        return None
    try:
        return math.hypot(
            float(record["x"]) - float(target[0]), float(record["y"]) - float(target[1])
        )
    except (KeyError, TypeError, ValueError, IndexError):
        return None


def heading_deg(yaw_rad: float) -> float:
    """An ENU yaw (radians, counter-clockwise from east) as a heading in degrees clockwise
    from north, in [0, 360)."""
    return (90.0 - math.degrees(yaw_rad)) % 360.0


def _cell(agent_id: int, rec: Mapping) -> str:
    role = _ROLE.get(str(rec.get("role")), "?")
    mode = _MODE.get(str(rec.get("mode")), str(rec.get("mode", "?"))[:3])
    return f"{agent_id}:{role}/{mode}"


def _clock(t_s: float, duration_s: float | None) -> str:
    return f"t={t_s:6.1f}s" + (f"/{duration_s:.0f}s" if duration_s else "")


def _age(ages: Sequence[float]) -> str:
    return f"age {max(ages):5.2f}s" if ages else "age   -  "


def _form(errors: Sequence[float]) -> str:
    return f"form {max(errors):5.1f}m" if errors else "form   -  "


def _guidance_age_s(rec: Mapping) -> float | None:
    age = rec.get("guidance_age_s")
    return float(age) if rec.get("role") == "follower" and age is not None else None


def format_status(
    t_s: float,
    duration_s: float | None,
    latest: Mapping[int, Mapping],
    n_agents: int,
    dead: Sequence[int] = (),
) -> str:
    """One line: mission time, each agent's role/mode, worst guidance age and formation error
    (the codes: :data:`LEGEND`).

    Parameters
    ----------
    t_s : float
        Mission time (s).
    duration_s : float or None
        Planned mission length (s), shown as ``t/duration``.
    latest : mapping of agent id to its latest truth record (agents not heard yet are ``?``).
    n_agents : int
    dead : ids of agents known to be gone (shown as ``x``).
    """
    cells = []
    ages, errors = [], []
    for i in range(n_agents):
        rec = latest.get(i)
        if i in dead:
            cells.append(f"{i}:x")
            continue
        if rec is None:
            cells.append(f"{i}:?")
            continue
        cells.append(_cell(i, rec))
        age = _guidance_age_s(rec)
        if age is not None:
            ages.append(age)
        err = formation_error_m(rec)
        if err is not None:
            errors.append(err)
    return f"{_clock(t_s, duration_s)}  {' '.join(cells)}  {_age(ages)}  {_form(errors)}"


def _peers(peers: Sequence[int], n_agents: int) -> str:
    others = max(0, n_agents - 1)
    return f"peers {','.join(map(str, sorted(peers))) or '-'} ({len(peers)}/{others})"


def format_agent_status(
    t_s: float,
    duration_s: float | None,
    agent_id: int,
    record: Mapping | None,
    peers: Sequence[int],
    n_agents: int,
) -> str:
    """``emberline agent``'s line: mission time, its own role/mode, heading (degrees from
    north), guidance age and formation error, and the peers it sees (the codes: :data:`LEGEND`).

    ``record`` is its latest truth record (None before the first step); ``peers`` the ids
    whose liveliness it sees.
    """
    if record is None:
        return f"{_clock(t_s, duration_s)}  {agent_id}:?  {_peers(peers, n_agents)}"
    age = _guidance_age_s(record)
    err = formation_error_m(record)
    hdg = "hdg   -" if record.get("yaw") is None else f"hdg {heading_deg(record['yaw']):3.0f}"
    return (
        f"{_clock(t_s, duration_s)}  {_cell(agent_id, record)}  {hdg}  "
        f"{_age([] if age is None else [age])}  {_form([] if err is None else [err])}  "
        f"{_peers(peers, n_agents)}"
    )


def format_agent_summary(
    t_s: float, agent_id: int, record: Mapping | None, peers: Sequence[int], n_agents: int
) -> str:
    """``emberline agent``'s closing line: when it stopped, as what, with whom, and its
    message counters (``record["counters"]``: sent, received, malformed)."""
    if record is None:
        return f"stopped at t={t_s:.2f}s before its first step; {_peers(peers, n_agents)}"
    c = record.get("counters") or {}
    role = str(record.get("role", "?"))
    mode = str(record.get("mode", "?"))
    leader = record.get("leader")
    led = "" if role == "leader" or leader is None else f" (leader {leader})"
    return (
        f"stopped at t={t_s:.2f}s as {role} in {mode}{led}, term {record.get('term', '-')}; "
        f"{_peers(peers, n_agents)}; messages sent {c.get('sent', 0)}, received "
        f"{c.get('received', 0)}, malformed {c.get('malformed', 0)}"
    )


def _fmt(value, unit: str = "", digits: int = 2) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.{digits}f}{unit}"
    return f"{value}{unit}"


def _latency_cell(summary: Mapping, lat: Mapping) -> str:
    text = " / ".join(_fmt(lat.get(k), " ms") for k in ("p50", "p95", "p99"))
    if summary.get("transport") != "inproc":
        return text
    if not any(lat.get(k) for k in ("p50", "p95", "p99")):
        return "n/a (simulated time)"
    return f"{text} (simulated link delay)"


def _collision_cell(summary: Mapping) -> str:
    """Violations with their definition beside them, and the agents' own alarms."""
    n = _fmt(summary.get("collision_violations"))
    if summary.get("collision_buffer_m") is None or summary.get("collision_layer_m") is None:
        return n
    text = (
        f"{n} (samples closer than {summary['collision_buffer_m']:g} m horizontally and "
        f"{summary['collision_layer_m']:g} m vertically)"
    )
    alarms = summary.get("buffer_breach_events")
    return text + (f"; {alarms} buffer alarm(s) -> AVOID" if alarms else "")


def _rejected_cell(rejected: Mapping | None) -> str:
    if not rejected:
        return "-"
    keys = ("bad_tag", "unsigned", "replay", "stale_term", "malformed")
    return " / ".join(str(rejected.get(k, 0)) for k in keys)


def format_summary_table(summary: Mapping) -> str:
    """A readable, fixed-width table of a mission summary (summary.json as a dict).

    On simulated time (``summary["transport"] == "inproc"``) a message is received at the
    instant it is sent unless the netem link delays it, so a zero guidance latency is shown
    as ``n/a (simulated time)`` (summary.json keeps the numbers) and a non-zero one is marked
    as the simulated link delay.
    """
    lat = summary.get("guidance_latency_ms") or {}
    msgs = summary.get("messages") or {}
    loop = summary.get("loop_ms") or {}
    transport = summary.get("transport_latency_ms") or {}
    rows = [
        ("scenario", f"{summary.get('scenario')} (seed {summary.get('seed')})"),
        ("agents", _fmt(summary.get("n_agents"))),
        ("duration", _fmt(summary.get("duration_s"), " s", 1)),
        ("formation RMS", _fmt(summary.get("formation_rms_m"), " m")),
        ("min separation", _fmt(summary.get("min_separation_m"), " m")),
        ("collision violations", _collision_cell(summary)),
        ("guidance latency p50/p95/p99", _latency_cell(summary, lat)),
        ("guidance age p95", _fmt(summary.get("guidance_age_ms_p95"), " ms", 0)),
        (
            "messages sent/recv/malformed",
            f"{msgs.get('sent', '-')} / {msgs.get('received', '-')} / {msgs.get('malformed', '-')}",
        ),
        ("rejected tag/unsigned/replay/term/other", _rejected_cell(summary.get("rejected"))),
        ("perimeter IoU", _fmt(summary.get("perimeter_iou"), "", 3)),
        ("path length / perimeter", _fmt(summary.get("path_length_norm"), "", 2)),
        ("leader loop p50/p95", " / ".join(_fmt(loop.get(k), " ms") for k in ("p50", "p95"))),
    ]
    if transport:
        rows.append(
            (
                "zenoh latency p50/p95/p99",
                " / ".join(_fmt(transport.get(k), " ms", 3) for k in ("p50", "p95", "p99")),
            )
        )
    if summary.get("transport_lost") is not None:
        rows.append(("zenoh queue drops (all receivers)", _fmt(summary["transport_lost"])))
    if summary.get("guidance_loss_max") is not None:
        rows.append(
            ("worst follower guidance loss", _fmt(100 * summary["guidance_loss_max"], " %"))
        )
    for h in summary.get("handovers") or []:
        rows.append(
            (
                f"handover at {h.get('t_s', 0):.1f} s",
                f"{h.get('old')} -> {h.get('new')}, gap {_fmt(h.get('gap_s'), ' s')}",
            )
        )
    kill = summary.get("kill")
    if kill:
        rows.append(
            (
                "leader killed",
                f"agent {kill.get('agent')} at {kill.get('t_s', 0):.1f} s; new leader "
                f"{kill.get('new_leader')}, guidance at every follower within "
                f"{_fmt(kill.get('replaced_within_s'), ' s')}",
            )
        )
    width = max(len(k) for k, _ in rows)
    lines = [f"{k.ljust(width)}  {v}" for k, v in rows]
    bar = "-" * max(len(line) for line in lines)
    return "\n".join([bar, *lines, bar])


def guidance_loss(truth_records: list[dict], margin_s: float = 1.0) -> dict[int, float]:
    """Fraction of the leaders' guidance each follower never received.

    A guidance message counts for a follower when it was sent while that follower was in the
    mission (between its first and last truth record, ``margin_s`` inside) and the follower
    was not its sender.
    """
    span: dict[int, list[float]] = {}
    sent: list[tuple[int, int, int, float]] = []
    got: dict[int, set[tuple[int, int, int]]] = defaultdict(set)
    for rec in truth_records:
        i = rec.get("id")
        if i is None:
            continue
        t = float(rec.get("t_s", 0.0))
        lo_hi = span.setdefault(i, [t, t])
        lo_hi[0], lo_hi[1] = min(lo_hi[0], t), max(lo_hi[1], t)
        for s in rec.get("sent_guidance", []):
            sent.append((i, int(s["term"]), int(s["seq"]), float(s["t_s"])))
        for g in rec.get("guidance_rx", []):
            got[i].add((int(g[2]), int(g[3]), int(g[4])))
    out = {}
    for i, (lo, hi) in span.items():
        expected = {
            (s, term, seq)
            for s, term, seq, t in sent
            if s != i and lo + margin_s <= t <= hi - margin_s
        }
        if expected:
            out[i] = 1.0 - len(expected & got[i]) / len(expected)
    return out


def percentiles(values: list[float]) -> dict[str, float | None]:
    """p50/p95/p99 (and the count ``n``) of ``values``; None figures when there are none."""
    if not values:
        return {"p50": None, "p95": None, "p99": None, "n": 0}
    import numpy as np

    arr = np.asarray(values, dtype=float)
    p50, p95, p99 = np.percentile(arr, [50, 95, 99])
    return {"p50": float(p50), "p95": float(p95), "p99": float(p99), "n": int(arr.size)}
