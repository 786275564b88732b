"""How fast the team re-forms behind a new leader after the old one is killed, silently (no
liveliness event: the lease must expire) and, as the baseline, with the liveliness event.

In-process missions on simulated time (``swarm.inproc``, the real sim and pipeline), one per
seed and kind of kill, the kill after the formation has settled. From the new leader's first
guidance heard by a follower, the formation error of every follower (true position against its
slot behind the new leader's true track, ``swarm.figures.formation_error_series``) is taken in
1 s windows. Printed per kill: the lease gap (kill to that first guidance), the formation RMS
5-10 s after it, and the re-form time (from the first guidance until the 1 s RMS stays under
2 m), median and worst over seeds. Asserts nothing.

    python -m bench.reform_bench [--seeds 5] [--first-seed 0] [--kill-at 25] [--after 15]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from bench._cli import write_report

GOAL_RMS_M = 2.0
GOAL_WITHIN_S = 5.0


def _first_new_guidance_s(truth: list[dict], kill_t_s: float, killed: int) -> float | None:
    times = [
        g[0]
        for r in truth
        if r["id"] != killed
        for g in r.get("guidance_rx", [])
        if g[0] > kill_t_s and g[2] != killed
    ]
    return min(times) if times else None


def _reform_figures(truth: list[dict], kill: dict, formation: str, spacing_m: float) -> dict:
    from swarm.figures import formation_error_series
    from swarm.tracks import tracks_by_agent

    t_first = _first_new_guidance_s(truth, kill["t_s"], kill["agent"])
    if t_first is None:
        return {"gap_s": None}
    t, err, _ids = formation_error_series(tracks_by_agent(truth), formation, spacing_m)
    after = t >= t_first
    t, err = t[after] - t_first, err[after]
    window = (t >= GOAL_WITHIN_S) & (t < 2 * GOAL_WITHIN_S)
    rms_late = float(np.sqrt(np.mean(err[window] ** 2))) if window.any() else None
    # the 1 s windows' RMS; re-formed from the start of the first window after which all stay
    edges = np.arange(0.0, float(t.max()) if len(t) else 0.0, 1.0)
    rms = [
        float(np.sqrt(np.mean(err[(t >= a) & (t < a + 1.0)] ** 2)))
        if ((t >= a) & (t < a + 1.0)).any()
        else np.nan
        for a in edges
    ]
    reform_s = None
    for k in range(len(rms)):
        if all(not (v >= GOAL_RMS_M) for v in rms[k:]):
            reform_s = float(edges[k])
            break
    return {
        "gap_s": round(t_first - kill["t_s"], 3),
        "rms_5_10_s_m": rms_late,
        "reform_s": reform_s,
        "rms_1s_m": [None if np.isnan(v) else round(v, 3) for v in rms],
    }


def run_once(seed: int, silent: bool, args) -> dict:
    from swarm.inproc import MissionConfig, run_mission

    cfg = MissionConfig(
        n_agents=args.agents,
        scenario=args.scenario,
        seed=seed,
        duration_s=args.kill_at + args.after,
        kill_leader_at_s=args.kill_at,
        liveliness=not silent,
    )
    res = run_mission(cfg, return_result=True)
    kill = res.summary.get("kill") or {}
    kill = {"t_s": args.kill_at, "agent": kill.get("agent", 0)}
    fig = _reform_figures(res.truth, kill, cfg.formation, 15.0)
    return {"seed": seed, "silent": silent, **fig}


def _stat(values) -> str:
    v = [x for x in values if x is not None]
    if not v:
        return "-"
    missing = len(values) - len(v)
    text = f"{np.median(v):.2f} / {max(v):.2f}"
    return text + (f" ({missing} never)" if missing else "")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m bench.reform_bench",
        description="How fast the team re-forms behind a new leader after a silent kill (the "
        "lease must expire), against a kill with a liveliness event, over seeds.",
    )
    p.add_argument("--seeds", type=int, default=5, help="seeds per kind of kill (default: 5)")
    p.add_argument(
        "--first-seed",
        type=int,
        default=0,
        help="the first seed: seeds FIRST..FIRST+SEEDS-1 (default: 0; e.g. 5 for held-out seeds)",
    )
    p.add_argument("--agents", type=int, default=4, help="team size (default: 4)")
    p.add_argument("--scenario", default="wind-driven", help="scenario (default: wind-driven)")
    p.add_argument("--kill-at", type=float, default=25.0, help="kill time, s (default: 25)")
    p.add_argument(
        "--after", type=float, default=15.0, help="mission seconds after the kill (default: 15)"
    )
    p.add_argument("--out", default="runs/bench/reform", help="output directory")
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    rows = []
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    for k, seed in enumerate(seeds):
        for silent in (True, False):
            print(
                f"\r[{2 * k + (not silent) + 1}/{2 * args.seeds}] seed {seed}, "
                f"{'silent' if silent else 'liveliness'} kill",
                end="",
                file=sys.stderr,
                flush=True,
            )
            rows.append(run_once(seed, silent, args))
    print(file=sys.stderr)
    lines = [
        f"Re-forming after a leader kill at {args.kill_at:g} s, {args.agents} agents, "
        f"{args.scenario}, seeds {seeds[0]}-{seeds[-1]} (median / worst)",
        "",
        "| kill | lease gap (s) | formation RMS 5-10 s after the first guidance (m) | "
        "re-formed under 2 m after (s) | goal: RMS < 2 m within 5 s |",
        "|---|---|---|---|---|",
    ]
    for silent in (True, False):
        rs = [r for r in rows if r["silent"] == silent]
        worst = [r.get("rms_5_10_s_m") for r in rs]
        met = all(v is not None and v < GOAL_RMS_M for v in worst)
        lines.append(
            f"| {'silent' if silent else 'liveliness'} | {_stat([r['gap_s'] for r in rs])} | "
            f"{_stat(worst)} | {_stat([r.get('reform_s') for r in rs])} | "
            f"{'met' if met else 'NOT met'} |"
        )
    write_report(args.out, "reform_bench", "\n".join(lines), {"args": vars(args), "rows": rows})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
