"""Hosts benchmark: the same missions on one host and over network-namespace "hosts".

Two missions per placement in the same session (router + N agent processes, calm scenario):
one of ``--duration`` seconds for formation and guidance latency, one with the leader killed
at ``--kill-at`` for the handover gap. Over hosts, each host has its own router and the
routers are joined router to router (``swarm.hosts``). Needs root. Asserts nothing.

Run: ``python -m bench.hosts_bench [--hosts 3] [--agents 4] [--duration 20] [--json]``.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

from bench._cli import description


def _run(out: Path, **kw) -> dict:
    from swarm.launcher import SwarmLauncher, SwarmOptions

    summary = SwarmLauncher(SwarmOptions(scenario="calm", out_dir=str(out), **kw)).run()
    return summary


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m bench.hosts_bench", description=description(__doc__)
    )
    p.add_argument("--hosts", type=int, default=3, help="namespaced hosts (default: 3)")
    p.add_argument("--agents", type=int, default=4, help="team size (default: 4)")
    p.add_argument("--duration", type=float, default=20.0, help="mission length, s (default: 20)")
    p.add_argument("--kill-at", type=float, default=8.0, help="leader kill, s (default: 8)")
    p.add_argument("--json", action="store_true", help="print one JSON document")
    return p


def main(argv=None) -> int:
    from swarm.hosts import available

    p = build_parser()
    args = p.parse_args(argv)
    why = available()
    if why is not None:
        print(f"# bench.hosts_bench: skipped ({why})")
        return 0
    rows = []
    with tempfile.TemporaryDirectory(prefix="emberline-hosts-") as tmp:
        for hosts in (None, args.hosts):
            label = "1 host" if hosts is None else f"{hosts} hosts"
            print(f"[hosts] {label} ...", file=sys.stderr, flush=True)
            calm = _run(Path(tmp) / f"{label}-calm", n_agents=args.agents, hosts=hosts,
                        duration_s=args.duration)  # fmt: skip
            kill = _run(Path(tmp) / f"{label}-kill", n_agents=args.agents, hosts=hosts,
                        duration_s=args.kill_at + 5.0, kill_leader_at_s=args.kill_at)  # fmt: skip
            lat = calm.get("guidance_latency_ms") or {}
            gaps = [h["gap_s"] for h in kill.get("handovers", [])]
            rows.append(
                {
                    "placement": label,
                    "formation_rms_m": calm.get("formation_rms_m"),
                    "guidance_latency_p50_ms": lat.get("p50"),
                    "guidance_latency_p99_ms": lat.get("p99"),
                    "handover_gap_s": gaps[0] if gaps else None,
                }
            )
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    print("| placement | formation RMS | guidance latency p50 / p99 | handover gap |")
    print("|---|---|---|---|")
    for r in rows:

        def f(v, fmt):
            return "-" if v is None else format(v, fmt)

        print(
            f"| {r['placement']} | {f(r['formation_rms_m'], '.2f')} m | "
            f"{f(r['guidance_latency_p50_ms'], '.1f')} / {f(r['guidance_latency_p99_ms'], '.1f')}"
            f" ms | {f(r['handover_gap_s'], '.2f')} s |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
