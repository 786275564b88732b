"""Transport benchmark: guidance latency (publish → arrival) and CPU per agent process, for
N = 4, 16, 32 agent processes on loopback, against a raw Zenoh baseline from the same run.

* ``baseline``: a bare Zenoh publisher (this process) and N - 1 bare subscriber processes in client
  mode through the same kind of router, with the guidance QoS (express, INTERACTIVE_HIGH,
  DROP), a 9-byte timestamp attachment and a blocking-receive thread — the floor under which
  no adapter can go on this machine.
* ``idle bus``: the same with ZenohBus at both ends and an agent process's receive loop (no
  arrival wakes it: it drains the bus every 100 ms, the pump threads stamp the arrivals) but
  no runtime: the adapter's own cost over the raw floor.
* ``swarm``: ``emberline swarm`` missions (router + N real agent processes: sim, perception,
  codec, ZenohBus) for ``--duration`` seconds each. Latency is the ZenohBus figure (publish
  wall time in the attachment, arrival stamped by the receiving process's pump thread);
  the mission report's figure (arrival − message ``ts_ms``, millisecond-quantised,
  including the leader's step time) is printed beside it. CPU per agent process is
  ``psutil`` user+system time over the mission's wall time.

Run: ``python -m bench.transport_bench [--json] [--agents 4,16,32] [--duration S]``. Prints
figures, asserts nothing.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np

from bench._cli import description

KEY = "emberline/bench/guidance"


def _pcts(values) -> dict:
    if not len(values):
        return {"n": 0, "p50_ms": None, "p95_ms": None, "p99_ms": None}
    p50, p95, p99 = np.percentile(np.asarray(values, dtype=float), [50, 95, 99])
    return {"n": len(values), "p50_ms": float(p50), "p95_ms": float(p95), "p99_ms": float(p99)}


# -- raw Zenoh baseline -------------------------------------------------------------------


def _raw_subscriber(endpoint: str, count: int) -> int:
    """Child process: receive ``count`` samples, print their latencies (ms) as JSON."""
    import zenoh

    from transport.zenoh_config import zenoh_config

    lat: list[float] = []
    with zenoh.open(zenoh_config(mode="client", connect=[endpoint])) as session:
        sub = session.declare_subscriber(KEY, zenoh.handlers.RingChannel(4096))
        handler = sub.handler
        done = threading.Event()

        def pump() -> None:
            while len(lat) < count:
                try:
                    sample = handler.recv()
                except Exception:
                    break
                now = time.time_ns()
                sent = int.from_bytes(sample.attachment.to_bytes()[1:], "little", signed=True)
                lat.append((now - sent) / 1e6)
            done.set()

        threading.Thread(target=pump, daemon=True).start()
        print("ready", flush=True)
        # The parent closes our stdin once it has published everything (plus a grace period).
        sys.stdin.readline()
        sub.undeclare()
        done.wait(1.0)
    print(json.dumps(lat), flush=True)
    return 0


def _bus_subscriber(endpoint: str, agent_id: int) -> int:
    """Child process: an idle agent loop on a ZenohBus (no runtime); print its latencies."""
    from transport.zenoh_bus import ZenohBus
    from transport.zenoh_config import RADIO_SUBSCRIPTIONS

    stop = threading.Event()
    bus = ZenohBus(
        agent_id,
        "bench",
        connect=[endpoint],
        mode="client",
        subscriptions=RADIO_SUBSCRIPTIONS,
        wake_on=(),  # as an agent process: everything waits for the next 10 Hz step
    )
    try:
        threading.Thread(target=lambda: (sys.stdin.readline(), stop.set()), daemon=True).start()
        print("ready", flush=True)
        lat: list[float] = []
        while not stop.is_set():
            bus.wait(0.1)
            bus.receive(time.monotonic())
            lat += bus.take_guidance_latencies_ms()
    finally:
        bus.close()
    print(json.dumps(lat), flush=True)
    return 0


def measure_baseline(
    n_subscribers: int = 3, rate_hz: float = 50.0, duration_s: float = 10.0, kind: str = "raw"
) -> dict:
    """One publisher, ``n_subscribers`` processes; ``kind`` "raw" (bare Zenoh) or "bus" (an
    idle ZenohBus agent loop, to separate the adapter's cost from the agents' load)."""
    import psutil
    import zenoh

    from transport.router import free_tcp_endpoint
    from transport.zenoh_config import encode_attachment, zenoh_config

    endpoint = free_tcp_endpoint()
    count = int(rate_hz * duration_s)
    router = subprocess.Popen(
        [sys.executable, "-m", "emberline", "router", "--listen", endpoint],
        stdout=subprocess.PIPE,
        start_new_session=True,
    )
    subs = []
    try:
        router.stdout.readline()
        for k in range(n_subscribers):
            subs.append(
                subprocess.Popen(
                    [
                        sys.executable,
                        "-m",
                        "bench.transport_bench",
                        "--raw-sub" if kind == "raw" else "--bus-sub",
                        endpoint,
                        str(count if kind == "raw" else k + 1),
                    ],
                    stdin=subprocess.PIPE,
                    stdout=subprocess.PIPE,
                    start_new_session=True,
                )
            )
        for s in subs:
            s.stdout.readline()  # "ready"
        procs = [psutil.Process(s.pid) for s in subs]
        with zenoh.open(zenoh_config(mode="client", connect=[endpoint])) as session:
            pub = session.declare_publisher(
                KEY,
                express=True,
                priority=zenoh.Priority.INTERACTIVE_HIGH,
                congestion_control=zenoh.CongestionControl.DROP,
            )
            time.sleep(0.5)  # let the subscriptions reach the router before timing starts
            cpu0 = [sum(p.cpu_times()[:2]) for p in procs]
            t0 = time.monotonic()
            if kind == "bus":
                from transport.zenoh_bus import ZenohBus

                bus = ZenohBus(0, "bench", connect=[endpoint], mode="client")
            for k in range(count):
                if kind == "bus":
                    bus.publish("guidance", b"\x00" * 120)
                else:
                    pub.put(b"\x00" * 120, attachment=encode_attachment(0, time.time_ns()))
                delay = t0 + (k + 1) / rate_hz - time.monotonic()
                if delay > 0:
                    time.sleep(delay)  # pacing the publisher, not waiting for a result
            wall = time.monotonic() - t0
            cpu1 = [sum(p.cpu_times()[:2]) for p in procs]
            time.sleep(1.0)  # grace for the last samples in flight
            lat: list[float] = []
            for s in subs:
                out, _ = s.communicate(timeout=30)
                lat += json.loads(out.decode().strip().splitlines()[-1])
            pub.undeclare()
            if kind == "bus":
                bus.close()
    finally:
        for p in [*subs, router]:
            if p.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(p.pid, 15)
                with contextlib.suppress(subprocess.TimeoutExpired):
                    p.wait(10)
    cpu = [100.0 * (b - a) / wall for a, b in zip(cpu0, cpu1, strict=True)]
    return {
        "kind": kind,
        "subscribers": n_subscribers,
        "rate_hz": rate_hz,
        "sent": count,
        "received": len(lat),
        "latency": _pcts(lat),
        "cpu_pct_per_subscriber": float(np.mean(cpu)),
    }


# -- real swarm ---------------------------------------------------------------------------


def measure_swarm(n_agents: int, duration_s: float, scenario: str, mode: str = "client") -> dict:
    import psutil

    from swarm.launcher import SwarmLauncher, SwarmOptions

    out = tempfile.mkdtemp(prefix=f"transport-bench-{n_agents}-")
    launcher = SwarmLauncher(
        SwarmOptions(
            n_agents=n_agents,
            scenario=scenario,
            duration_s=duration_s,
            out_dir=out,
            zenoh_mode=mode,
        )
    )
    try:
        t_start = time.monotonic()
        launcher.start()
        startup_s = time.monotonic() - t_start
        procs = {i: psutil.Process(c.pid) for i, c in launcher.agents.items()}
        router = psutil.Process(launcher.router.pid)
        cpu0 = {i: sum(p.cpu_times()[:2]) for i, p in procs.items()}
        r0 = sum(router.cpu_times()[:2])
        t0 = time.monotonic()
        launcher.watch()
        wall = time.monotonic() - t0
        cpu = {i: 100.0 * (sum(p.cpu_times()[:2]) - cpu0[i]) / wall for i, p in procs.items()}
        router_cpu = 100.0 * (sum(router.cpu_times()[:2]) - r0) / wall
    finally:
        launcher.stop()
    summary = launcher.finish()
    followers = [v for i, v in cpu.items() if i != 0]
    return {
        "n_agents": n_agents,
        "zenoh_mode": mode,
        "duration_s": duration_s,
        "startup_s": round(startup_s, 2),
        "latency": _pcts(launcher.transport_latency_ms),
        "report_guidance_latency_ms": summary.get("guidance_latency_ms"),
        "guidance_loss_max": summary.get("guidance_loss_max"),
        "guidance_age_ms_p95": summary.get("guidance_age_ms_p95"),
        "cpu_pct_leader": cpu.get(0),
        "cpu_pct_follower_mean": float(np.mean(followers)) if followers else None,
        "cpu_pct_follower_max": float(np.max(followers)) if followers else None,
        "cpu_pct_router": router_cpu,
        # the whole team's CPU, in cores (psutil user+system of every agent process, summed)
        "team_cpu_cores": round(sum(cpu.values()) / 100.0, 3),
        "load_avg_1min": round(os.getloadavg()[0], 2),
        "loop_ms": summary.get("loop_ms"),
        "out_dir": out,
    }


def _fmt(v, d=3):
    return "-" if v is None else f"{v:.{d}f}"


def _baseline_line(b: dict) -> str:
    lat = b["latency"]
    name = "raw zenoh" if b["kind"] == "raw" else "idle bus "
    return (
        f"{name}  {b['subscribers']:2d} subscriber processes, {b['rate_hz']:.0f} Hz:"
        f" p50 {_fmt(lat['p50_ms'])} ms  p95 {_fmt(lat['p95_ms'])} ms"
        f"  p99 {_fmt(lat['p99_ms'])} ms (n={lat['n']} of {b['sent'] * b['subscribers']})"
        f" | CPU per subscriber {_fmt(b['cpu_pct_per_subscriber'], 1)} %"
    )


def _swarm_line(r: dict) -> str:
    lat, rep = r["latency"], r["report_guidance_latency_ms"] or {}
    return " | ".join(
        [
            f"swarm N={r['n_agents']:2d} {r['zenoh_mode']:6s}: zenoh guidance"
            f" p50 {_fmt(lat['p50_ms'])} ms"
            f"  p95 {_fmt(lat['p95_ms'])} ms  p99 {_fmt(lat['p99_ms'])} ms (n={lat['n']})",
            f"report p50/p99 {_fmt(rep.get('p50'), 2)}/{_fmt(rep.get('p99'), 2)} ms",
            f"loss max {_fmt(r['guidance_loss_max'], 4)}",
            f"CPU leader {_fmt(r['cpu_pct_leader'], 1)} %"
            f"  follower mean {_fmt(r['cpu_pct_follower_mean'], 1)} %"
            f"  max {_fmt(r['cpu_pct_follower_max'], 1)} %"
            f"  router {_fmt(r['cpu_pct_router'], 1)} %",
            f"team {_fmt(r['team_cpu_cores'], 2)} cores"
            f" (+ router {_fmt(r['team_cpu_cores'] + r['cpu_pct_router'] / 100.0, 2)})",
            f"startup {r['startup_s']} s, load {r['load_avg_1min']}",
        ]
    )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m bench.transport_bench", description=description(__doc__)
    )
    parser.add_argument("--json", action="store_true", help="print one JSON document")
    parser.add_argument(
        "--agents", default="4,16,32", help="comma-separated team sizes (default: 4,16,32)"
    )
    parser.add_argument(
        "--duration", type=float, default=20.0, help="seconds per swarm run (default: 20)"
    )
    parser.add_argument(
        "--scenario", default="wind-driven", help="sim scenario (default: wind-driven)"
    )
    parser.add_argument(
        "--mode",
        default="client",
        help="agents' Zenoh mode: client (via the router), peer (direct links), or both",
    )
    parser.add_argument("--raw-sub", nargs=2, metavar=("ENDPOINT", "COUNT"), help=argparse.SUPPRESS)
    parser.add_argument("--bus-sub", nargs=2, metavar=("ENDPOINT", "ID"), help=argparse.SUPPRESS)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args, _unknown = parser.parse_known_args(argv)
    if args.raw_sub:
        return _raw_subscriber(args.raw_sub[0], int(args.raw_sub[1]))
    if args.bus_sub:
        return _bus_subscriber(args.bus_sub[0], int(args.bus_sub[1]))
    result: dict = {"baseline": [], "swarm": []}
    modes = ["client", "peer"] if args.mode == "both" else [args.mode]
    for n in [int(x) for x in args.agents.split(",") if x.strip()]:
        # The same fan-out (one publisher, N - 1 bare subscriber processes) right before the
        # swarm run, so both see the same machine load.
        for kind in ("raw", "bus"):
            base = measure_baseline(max(1, n - 1), rate_hz=20.0, duration_s=10.0, kind=kind)
            result["baseline"].append(base)
            if not args.json:
                print(_baseline_line(base), flush=True)
        for mode in modes:
            r = measure_swarm(n, args.duration, args.scenario, mode)
            result["swarm"].append(r)
            if not args.json:
                print(_swarm_line(r), flush=True)
    if args.json:
        print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
