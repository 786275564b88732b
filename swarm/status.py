"""The launcher's live status line, closing table and transport figures: pure functions of
truth records.

Inputs are the latest ``truth/<id>`` record per agent (dicts as the runtime publishes them:
``role``, ``mode``, ``guidance_age_s``, ``x``, ``y``, ``target``...), so the same functions
serve the process launcher and anything replaying a run.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Mapping, Sequence

__all__ = [
    "format_status",
    "format_summary_table",
    "formation_error_m",
    "guidance_loss",
    "percentiles",
]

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


def format_status(
    t_s: float,
    duration_s: float | None,
    latest: Mapping[int, Mapping],
    n_agents: int,
    dead: Sequence[int] = (),
) -> str:
    """One line: mission time, each agent's role/mode, worst guidance age and formation error.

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
    clock = f"t={t_s:6.1f}s" + (f"/{duration_s:.0f}s" if duration_s else "")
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
        role = _ROLE.get(str(rec.get("role")), "?")
        mode = _MODE.get(str(rec.get("mode")), str(rec.get("mode", "?"))[:3])
        cells.append(f"{i}:{role}/{mode}")
        if rec.get("role") == "follower" and rec.get("guidance_age_s") is not None:
            ages.append(float(rec["guidance_age_s"]))
        err = formation_error_m(rec)
        if err is not None:
            errors.append(err)
    age = f"age {max(ages):5.2f}s" if ages else "age   -  "
    form = f"form {max(errors):5.1f}m" if errors else "form   -  "
    return f"{clock}  {' '.join(cells)}  {age}  {form}"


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
        ("collision violations", _fmt(summary.get("collision_violations"))),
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
