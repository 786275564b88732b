"""Chaos benchmark: what a skew between the agents' mission clocks does to the team.

Missions of real processes (router + N agents, calm scenario) in the same session, one per
``--skew`` value: agent 0 on the true clock, odd ids that far ahead, the other even ids that
far behind. Truth records are put back on the true clock by each agent, so formation error is
compared at true instants; the guidance latency printed is what the followers perceive
(receive time on their clock − the leader's stamp on its clock): it moves by the skew.

Each skew is flown twice in the same session: with the agents' clock-offset estimation
(``agents.clock``, the default) and, as the baseline, with peers' stamps taken as they are
(``agent --clock-window 0``).

Printed per skew and estimator: formation RMS and p95, handovers, the perceived guidance
latency p50 and p99 per follower, guidance age p95, rejected stale frames. Asserts nothing.

Run: ``python -m bench.chaos_bench [--skew 0,0.5] [--agents 4] [--duration 20] [--json]``.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

from bench._cli import description


def run_once(skew_s: float, args, out_dir: Path, *, estimate: bool = True) -> dict:
    from swarm.children import agent_clock_skew_s
    from swarm.launcher import SwarmLauncher, SwarmOptions

    launcher = SwarmLauncher(
        SwarmOptions(
            n_agents=args.agents,
            scenario="calm",
            duration_s=args.duration,
            out_dir=str(out_dir),
            clock_skew_s=skew_s,
            agent_args=() if estimate else ("--clock-window", "0"),
        )
    )
    summary = launcher.run()
    per_follower = {}
    for i in range(1, args.agents):
        lat = [
            (g[0] - g[1]) * 1000.0
            for r in launcher.truth_records()
            if r["id"] == i and r["t_s"] >= 2.0
            for g in r.get("guidance_rx", [])
        ]
        if lat:
            p50, p99 = np.percentile(lat, [50, 99])
            per_follower[i] = {
                "skew_s": agent_clock_skew_s(skew_s, i),
                "perceived_latency_p50_ms": float(p50),
                "perceived_latency_p99_ms": float(p99),
            }
    return {
        "skew_s": skew_s,
        "clock_estimate": estimate,
        "formation_rms_m": summary.get("formation_rms_m"),
        "formation_p95_m": summary.get("formation_p95_m"),
        "handovers": len(summary.get("handovers", [])),
        "guidance_age_ms_p95": summary.get("guidance_age_ms_p95"),
        "stale": (summary.get("messages") or {}).get("stale"),
        "followers": per_follower,
    }


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m bench.chaos_bench", description=description(__doc__)
    )
    p.add_argument("--skew", default="0,0.5", help="comma-separated skews, s (default: 0,0.5)")
    p.add_argument("--agents", type=int, default=4, help="team size (default: 4)")
    p.add_argument("--duration", type=float, default=20.0, help="mission length, s (default: 20)")
    p.add_argument("--json", action="store_true", help="print one JSON document")
    return p


def main(argv=None) -> int:
    p = build_parser()
    args = p.parse_args(argv)
    skews = [float(v) for v in args.skew.split(",") if v.strip()]
    results = []
    with tempfile.TemporaryDirectory(prefix="emberline-chaos-") as tmp:
        for k, skew in enumerate(skews):
            for estimate in (True, False):
                what = "estimated offsets" if estimate else "stamps as they are"
                print(f"[chaos] clock skew {skew:+.3f} s, {what} ...", file=sys.stderr, flush=True)
                out = Path(tmp) / f"skew{k}-{int(estimate)}"
                results.append(run_once(skew, args, out, estimate=estimate))
    if args.json:
        print(json.dumps(results, indent=2))
        return 0
    print(
        "| skew | peers' clocks | formation RMS / p95 | handovers | guidance age p95 | "
        "follower: skew, perceived latency p50 / p99 |"
    )
    print("|---|---|---|---|---|---|")
    for r in results:
        f = "; ".join(
            f"{i}: {v['skew_s']:+.2f} s, {v['perceived_latency_p50_ms']:.0f} / "
            f"{v['perceived_latency_p99_ms']:.0f} ms"
            for i, v in r["followers"].items()
        )
        print(
            f"| {r['skew_s']:+.2f} s | {'estimated' if r['clock_estimate'] else 'as stamped'} | "
            f"{r['formation_rms_m']:.2f} / {r['formation_p95_m']:.2f} m | "
            f"{r['handovers']} | {r['guidance_age_ms_p95']:.0f} ms | {f} |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
