"""The abstract's claims, one by one, with a verdict computed from the tables.

Two means are told apart only when their 95 % intervals do not overlap ("lower", "higher");
otherwise they are "indistinguishable" at the seeds run. With one seed there is no interval:
the means are compared as they are and the verdict says so. Every threshold is a constant
here and is printed in the claims table; no verdict is typed by hand.
"""

from __future__ import annotations

from trials.evaluate import embedded
from trials.evaluate.tables import Table, fmt

__all__ = ["CLAIMS", "build_claims", "compare"]

PROPOSED = "proposed (fusion + tangent)"
NAIVE = "naive follow-edge"
#: Feasibility at speed: endurance at least this long, min.
MIN_ENDURANCE_MIN = 20.0
#: ... compute at most this share of the battery power.
MAX_COMPUTE_SHARE = 0.10
#: ... formation RMS at most this multiple of its value at the slowest speed,
MAX_RMS_RATIO = 1.5
#: ... and the followers' perimeter IoU at least this,
MIN_IOU = 0.9
#: ... and the leader really flies at least this share of the commanded speed.
MIN_SPEED_SHARE = 0.9

CLAIMS: tuple[tuple[str, str], ...] = (
    (
        "path_jitter",
        "shorter average path length and less boundary jitter than a pure edge-tracking baseline",
    ),
    ("coverage", "coverage kept (intersection-merge)"),
    ("loop_latency", "a loop under the paper's target on an embedded SoC"),
    (
        "speed",
        "the paper's forward speeds feasible on standard micro platforms, from battery "
        "and compute use",
    ),
)


def compare(a: float | None, a_ci: float | None, b: float | None, b_ci: float | None) -> str:
    """ "lower" / "higher" when a's interval lies wholly below / above b's, else
    "indistinguishable"; "n/a" when a mean is missing."""
    if a is None or b is None:
        return "n/a"
    lo_a, hi_a = a - (a_ci or 0.0), a + (a_ci or 0.0)
    lo_b, hi_b = b - (b_ci or 0.0), b + (b_ci or 0.0)
    if hi_a < lo_b:
        return "lower"
    if lo_a > hi_b:
        return "higher"
    return "indistinguishable"


def _row(table: Table, column: str, value) -> dict | None:
    return next((s for s in table.stats if s.get(column) == value), None)


def _pm(s: dict, m: str) -> str:
    ci = s.get(f"{m}_ci")
    return fmt(s.get(m)) if ci is None else f"{fmt(s.get(m))} ± {fmt(ci)}"


def _one_seed(*rows) -> bool:
    return any(r.get("n", 0) < 2 for r in rows)


def _path_jitter(t: dict[str, Table]) -> tuple[str, str, str]:
    ours, naive = (
        _row(t["baselines"], "baseline", PROPOSED),
        _row(t["baselines"], "baseline", NAIVE),
    )
    crit = "proposed lower than naive follow-edge on path per UAV and on heading jitter"
    if ours is None or naive is None:
        return "not measured", "the baselines table lacks a row", crit
    ms = ("path_per_uav_m", "heading_jitter_deg", "sd_std_m")
    res = {m: compare(ours[m], ours[f"{m}_ci"], naive[m], naive[f"{m}_ci"]) for m in ms}
    ev = "; ".join(f"{m}: {_pm(ours, m)} vs {_pm(naive, m)} ({res[m]})" for m in ms)
    path, jit = res["path_per_uav_m"], res["heading_jitter_deg"]
    if "n/a" in (path, jit):
        return "not measured: a baseline has no finished cell", ev, crit
    if path == "lower" and jit == "lower":
        verdict = "holds"
    elif path == "higher" and jit == "higher":
        verdict = "does not hold: longer paths and more jitter than the baseline"
    elif "lower" in (path, jit):
        good, other = ("jitter", path) if jit == "lower" else ("path length", jit)
        bad = "path length" if good == "jitter" else "jitter"
        worse = f"; {bad} is higher" if other == "higher" else f"; {bad} not shown"
        verdict = f"holds only for {good}{worse}"
    elif "higher" in (path, jit):
        verdict = f"does not hold: {'path length' if path == 'higher' else 'jitter'} is higher"
    else:
        means = [
            f"{what} {less if ours[m] < naive[m] else more}"
            for m, what, less, more in (
                ("path_per_uav_m", "path", "shorter", "longer"),
                ("heading_jitter_deg", "jitter", "lower", "higher"),
            )
        ]
        verdict = f"not shown: the intervals overlap (means: {', '.join(means)} than the baseline)"
    if _one_seed(ours, naive):
        verdict += " (one seed: no interval)"
    return verdict, ev, crit


def _coverage(t: dict[str, Table]) -> tuple[str, str, str]:
    ours, naive = (
        _row(t["baselines"], "baseline", PROPOSED),
        _row(t["baselines"], "baseline", NAIVE),
    )
    crit = "proposed coverage IoU and perimeter IoU not lower than the naive baseline's"
    if ours is None or naive is None:
        return "not measured", "the baselines table lacks a row", crit
    ms = ("coverage_iou", "perimeter_iou")
    res = {m: compare(ours[m], ours[f"{m}_ci"], naive[m], naive[f"{m}_ci"]) for m in ms}
    ev = "; ".join(f"{m}: {_pm(ours, m)} vs {_pm(naive, m)} ({res[m]})" for m in ms)
    if "n/a" in res.values():
        return "not measured: a baseline has no coverage figure", ev, crit
    lost = [m for m in ms if res[m] == "lower"]
    verdict = "holds" if not lost else f"does not hold: {', '.join(lost)} lower"
    if _one_seed(ours, naive):
        verdict += " (one seed: no interval)"
    return verdict, ev, crit


def _latency(t: dict[str, Table]) -> tuple[str, str, str]:
    rows = t["budget"].stats
    target = embedded.PAPER_LOOP_MS
    crit = f"per-frame p95 scaled to the SoC below {fmt(target)} ms"
    if len(rows) < 3 or rows[1]["frame_ms_p95"] is None:
        return "not measured", "no per-frame timing", crit
    host, central, high = rows
    ev = (
        f"frame p50/p95 {fmt(host['frame_ms_p50'])}/{fmt(host['frame_ms_p95'])} ms here; "
        f"x{fmt(central['factor'])}: {fmt(central['frame_ms_p50'])}/"
        f"{fmt(central['frame_ms_p95'])} ms; x{fmt(high['factor'])}: "
        f"{fmt(high['frame_ms_p95'])} ms p95"
    )
    if high["frame_ms_p95"] < target:
        verdict = "holds"
    elif central["frame_ms_p95"] < target:
        verdict = "holds only if the central scaling factor is right"
    elif central["frame_ms_p50"] < target:
        verdict = "holds only at the median"
    else:
        verdict = "does not hold"
    return verdict, ev, crit


def _speed_failures(v, p, s, base) -> list[str]:
    """Which of the feasibility criteria speed ``v`` misses (empty: it meets them all)."""
    rms, iou, flown = s.get("formation_rms_m"), s.get("perimeter_iou"), s.get("leader_speed_mps")
    share = p.get("compute_share_pct")
    checks = (
        (
            "endurance",
            p.get("endurance_min") is not None and p["endurance_min"] >= MIN_ENDURANCE_MIN,
        ),
        ("compute share", share is not None and share <= 100.0 * MAX_COMPUTE_SHARE),
        ("formation RMS", rms is not None and bool(base) and rms <= MAX_RMS_RATIO * base),
        ("perimeter IoU", iou is not None and iou >= MIN_IOU),
        ("flown speed", flown is not None and flown >= MIN_SPEED_SHARE * v),
    )
    return [name for name, good in checks if not good]


def _speed(t: dict[str, Table]) -> tuple[str, str, str]:
    crit = (
        f"at each speed: endurance >= {fmt(MIN_ENDURANCE_MIN)} min, compute <= "
        f"{fmt(100 * MAX_COMPUTE_SHARE)} % of battery power, formation RMS <= "
        f"{fmt(MAX_RMS_RATIO)}x its slowest-speed value, perimeter IoU >= {fmt(MIN_IOU)}, "
        f"leader's median speed >= {fmt(MIN_SPEED_SHARE)}x the commanded one"
    )
    ingress = sorted(t["ingress"].stats, key=lambda s: s["speed_mps"])
    pw = {s["speed_mps"]: s for s in t["power"].stats}
    if not ingress:
        return "not measured", "no ingress missions", crit
    base = ingress[0].get("formation_rms_m")
    missed, parts = [], []
    for s in ingress:
        v, p = s["speed_mps"], pw.get(s["speed_mps"], {})
        missed.append((v, _speed_failures(v, p, s, base)))
        parts.append(
            f"{fmt(v)} m/s: flown {fmt(s.get('leader_speed_mps'))} m/s, "
            f"{fmt(p.get('endurance_min'))} min, compute "
            f"{fmt(p.get('compute_share_pct'))} %, RMS "
            f"{fmt(s.get('formation_rms_m'))} m, IoU {fmt(s.get('perimeter_iou'))}"
        )
    needed = ("formation_rms_m", "perimeter_iou", "leader_speed_mps")
    if any(s.get(m) is None for s in ingress for m in needed):
        verdict = "not measured: a speed lacks formation RMS, IoU or flown speed"
        return verdict, "; ".join(parts), crit
    passing = [v for v, m in missed if not m]
    first_bad = next(((v, m) for v, m in missed if m), None)
    if first_bad is None:
        verdict = "holds"
    else:
        why = f"at {fmt(first_bad[0])} m/s: {', '.join(first_bad[1])} short"
        if passing and all(not m for _v, m in missed[: len(passing)]):
            verdict = f"holds only up to {fmt(passing[-1])} m/s ({why})"
        elif passing:
            verdict = f"holds only at {', '.join(fmt(v) for v in passing)} m/s ({why})"
        else:
            verdict = f"does not hold ({why})"
    return verdict, "; ".join(parts), crit


_CHECKS = {
    "path_jitter": _path_jitter,
    "coverage": _coverage,
    "loop_latency": _latency,
    "speed": _speed,
}
_EVIDENCE = {
    "path_jitter": ("baselines", "baselines"),
    "coverage": ("baselines", "baselines"),
    "loop_latency": ("budget", "budget"),
    "speed": ("ingress, power", "power"),
}


def build_claims(tables: dict[str, Table]) -> Table:
    table = Table(
        "claims",
        "The abstract's claims",
        ["claim", "verdict", "criterion", "evidence", "tables", "figure"],
    )
    for name, text in CLAIMS:
        verdict, evidence, criterion = _CHECKS[name](tables)
        tabs, fig = _EVIDENCE[name]
        table.add(
            {
                "claim": text,
                "verdict": verdict,
                "criterion": criterion,
                "evidence": evidence,
                "tables": tabs,
                "figure": f"{fig}.png",
            }
        )
    return table
