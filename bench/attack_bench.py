"""Attack benchmark: a team under an attacker, with and without the routers' rate caps.

Each run is an ``emberline swarm``-style mission of real processes (router + N agents, frames
signed, plain TCP: anyone can reach the router) with ``python -m swarm.attacker`` started at
``--attack-at`` seconds of mission time: it listens 2 s, sends forged guidance (made-up key,
and unsigned) with a higher term, replays, flipped bits, then floods ``guidance`` and the
leader's beacons at ``--flood-hz`` for ``--flood-s``. Two runs, in the same session: the
router's default per-link caps, and ``--no-rate-limit`` (the baseline).

Printed per run: what the attacker sent, the agents' ``rejected`` counts, handovers, formation
RMS, and the followers' guidance latency (receive − message time stamp) before the attack and
during the flood: median, p95, p99 and the number of guidance received. Asserts nothing.

Run: ``python -m bench.attack_bench [--agents 4] [--flood-s 6] [--json]``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from bench._cli import description

LISTEN_S = 2.0
#: forged (2 × count × gap), replays (count × gap), flips (2 × count × gap) at the defaults
PRELUDE_S = 5 * 20 * 0.05


def _percentiles(values) -> dict:
    v = np.asarray(values, dtype=float)
    if len(v) == 0:
        return {"n": 0}
    p50, p95, p99 = np.percentile(v, [50, 95, 99])
    return {"n": len(v), "p50_ms": float(p50), "p95_ms": float(p95), "p99_ms": float(p99)}


def run_once(args, *, caps: bool, out_dir: Path) -> dict:
    from swarm.launcher import SwarmLauncher, SwarmOptions

    out_dir.mkdir(parents=True, exist_ok=True)
    key = out_dir / "swarm.key"
    key.write_text("8899aabbccddeeff0011223344556677\n")
    flood_from = args.attack_at + LISTEN_S + PRELUDE_S
    duration = flood_from + args.flood_s + 3.0
    launcher = SwarmLauncher(
        SwarmOptions(
            n_agents=args.agents,
            scenario="calm",
            duration_s=duration,
            out_dir=str(out_dir),
            key_file=str(key),
            router_args=() if caps else ("--no-rate-limit",),
        )
    )
    launcher.start()
    time.sleep(max(0.0, launcher.epoch_unix_s + args.attack_at - time.time()))
    argv = ["--connect", launcher.endpoint, "--swarm", launcher.swarm, "--as", "0"]
    argv += ["--listen-s", str(LISTEN_S), "--flood-hz", str(args.flood_hz)]
    argv += ["--flood-s", str(args.flood_s)]
    attacker = subprocess.Popen(
        [sys.executable, "-m", "swarm.attacker", *argv], stdout=subprocess.PIPE, text=True
    )
    try:
        summary = launcher.run()
        report = json.loads(attacker.communicate(timeout=120)[0].strip().splitlines()[-1])
    finally:
        if attacker.poll() is None:
            attacker.kill()
    quiet, flood = [], []
    for r in launcher.truth_records():
        if r["id"] == 0:
            continue
        for g in r.get("guidance_rx", []):
            latency_ms = (g[0] - g[1]) * 1000.0
            if 2.0 <= g[0] < args.attack_at:
                quiet.append(latency_ms)
            elif flood_from + 0.5 <= g[0] < flood_from + args.flood_s:
                flood.append(latency_ms)
    return {
        "router_caps": caps,
        "attacker": report,
        "rejected": summary.get("rejected"),
        "handovers": len(summary.get("handovers", [])),
        "formation_rms_m": summary.get("formation_rms_m"),
        "latency_quiet": _percentiles(quiet),
        "latency_flood": _percentiles(flood),
    }


def _row(r: dict) -> str:
    def cell(p):
        if not p.get("n"):
            return "no guidance"
        return f"{p['p50_ms']:.1f} / {p['p95_ms']:.1f} / {p['p99_ms']:.1f} ms (n={p['n']})"

    rej = r["rejected"] or {}
    return (
        f"| {'caps on' if r['router_caps'] else 'no caps'} | {cell(r['latency_quiet'])} | "
        f"{cell(r['latency_flood'])} | {r['formation_rms_m']:.2f} m | {r['handovers']} | "
        f"{rej.get('bad_tag')} / {rej.get('unsigned')} / {rej.get('replay')} / "
        f"{rej.get('stale_term')} / {rej.get('malformed')} | "
        f"{r['attacker'].get('flood_hz', 0):.0f} |"
    )


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m bench.attack_bench", description=description(__doc__)
    )
    p.add_argument("--agents", type=int, default=4, help="team size (default: 4)")
    p.add_argument("--attack-at", type=float, default=8.0, help="attacker start, s (default: 8)")
    p.add_argument("--flood-hz", type=float, default=5000.0, help="flood rate (default: 5000)")
    p.add_argument("--flood-s", type=float, default=6.0, help="flood length, s (default: 6)")
    p.add_argument("--json", action="store_true", help="print one JSON document")
    return p


def main(argv=None) -> int:
    p = build_parser()
    args = p.parse_args(argv)
    results = []
    with tempfile.TemporaryDirectory(prefix="emberline-attack-") as tmp:
        for caps in (True, False):
            print(
                f"[attack] router caps {'on' if caps else 'off'} ...", file=sys.stderr, flush=True
            )
            results.append(
                run_once(args, caps=caps, out_dir=Path(tmp) / ("caps" if caps else "open"))
            )
    if args.json:
        print(json.dumps(results, indent=2))
        return 0
    print(
        "| router | guidance latency before p50/p95/p99 | during the flood | formation RMS | "
        "handovers | rejected tag/unsigned/replay/term/other | flood Hz |"
    )
    print("|---|---|---|---|---|---|---|")
    for r in results:
        print(_row(r))
    return 0


if __name__ == "__main__":
    sys.exit(main())
