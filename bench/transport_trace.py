"""Where a guidance message's publish → receive time goes: a packet capture on loopback splits it
into the leader's side, the router and the followers' side, for one ``emberline swarm`` mission.

The mission's own figure is publish → receive (the publish wall time in the Zenoh attachment, the
arrival stamped by the receiving process's pump thread). ``tcpdump`` on ``lo`` sees each
guidance twice more: when the leader's session writes it to the router, and when the router
writes it to each follower. The attachment carries the publish time, so each capture is matched
to its message without any clock but this host's:

* **leader** — publish → on the wire to the router (the leader's Zenoh transmit thread);
* **router** — router in → router out, once per follower;
* **publish → router out** — both; what is left of the mission's figure is the followers' side
  (their receive thread, the pump thread and the GIL).

Needs ``tcpdump`` and the right to capture (root, or CAP_NET_RAW): without them it says so in
one line and measures nothing. Guidance is told from the other frames the leader sends by
decoding it (``codec.decode``). Prints figures, asserts nothing.

Run: ``sudo python -m bench.transport_trace [--agents 4] [--duration 30] [--out DIR]``.
"""

from __future__ import annotations

import argparse
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from bench._cli import description, write_report

#: Bytes kept of each packet: a guidance frame and its Zenoh framing fit.
SNAPLEN_BYTES = 2048
#: Zenoh's attachment of ours: sender id (uint8), publish time (int64 ns), counter (uint32).
_ATTACHMENT = struct.Struct("<BqI")
_PCAP_HEADER = struct.Struct("<IHHiIII")
_PCAP_RECORD = struct.Struct("<IIII")
#: link-layer header bytes before IPv4, per pcap link type (Ethernet, Linux SLL, Linux SLL2)
_LINK_HEADER_BYTES = {1: 14, 113: 16, 276: 20}


def read_pcap(path: str | Path) -> Iterator[tuple[float, int, int, bytes]]:
    """``(capture time s, source port, destination port, TCP payload)`` of every IPv4 TCP
    packet with a payload in a classic pcap file."""
    data = Path(path).read_bytes()
    if len(data) < _PCAP_HEADER.size:
        return
    magic, _, _, _, _, _, link = _PCAP_HEADER.unpack_from(data)
    frac = 1e-9 if magic == 0xA1B23C4D else 1e-6
    skip = _LINK_HEADER_BYTES.get(link)
    if skip is None:
        raise ValueError(f"{path}: pcap link type {link} is not one this reader knows")
    off = _PCAP_HEADER.size
    while off + _PCAP_RECORD.size <= len(data):
        sec, sub, incl, _ = _PCAP_RECORD.unpack_from(data, off)
        off += _PCAP_RECORD.size
        ip = data[off + skip : off + incl]
        off += incl
        if len(ip) < 20 or ip[0] >> 4 != 4 or ip[9] != 6:  # IPv4, TCP
            continue
        tcp = ip[(ip[0] & 15) * 4 :]
        if len(tcp) < 20:
            continue
        sport, dport = struct.unpack_from(">HH", tcp)
        payload = tcp[(tcp[12] >> 4) * 4 :]
        if payload:
            yield sec + sub * frac, sport, dport, payload


def _varint(buf: bytes, i: int) -> tuple[int | None, int]:
    value = shift = 0
    while i < len(buf):
        byte = buf[i]
        value |= (byte & 0x7F) << shift
        i += 1
        if not byte & 0x80:
            return value, i
        shift += 7
    return None, i


def guidance_sightings(packets, sender: int, is_guidance) -> Iterator[tuple[int, float, int, int]]:
    """``(publish ns, capture time s, source port, destination port)`` of every guidance frame
    from ``sender`` found in ``packets``: our attachment (its publish time within 2 s before the
    capture), then the payload's length and bytes, which ``is_guidance`` must accept."""
    head = bytes([sender])
    for t_s, sport, dport, payload in packets:
        lo_ns, hi_ns = int((t_s - 2.0) * 1e9), int((t_s + 0.05) * 1e9)
        i = payload.find(head)
        while 0 <= i <= len(payload) - _ATTACHMENT.size:
            _, ns, _ = _ATTACHMENT.unpack_from(payload, i)
            end = i + _ATTACHMENT.size
            if lo_ns <= ns <= hi_ns:
                n, start = _varint(payload, end)
                if n is not None and start + n <= len(payload):
                    if is_guidance(payload[start : start + n]):
                        yield ns, t_s, sport, dport
                    i = payload.find(head, start + n)
                    continue
            i = payload.find(head, i + 1)


def split_latency(sightings, router_port: int) -> dict[str, list[float]]:
    """The three segments, ms: leader (publish → to the router), router (in → out, per
    follower) and publish → router out, from :func:`guidance_sightings`."""
    up: dict[int, float] = {}
    down: dict[int, list[float]] = {}
    for ns, t_s, sport, dport in sightings:
        if dport == router_port:
            up.setdefault(ns, t_s)
        elif sport == router_port:
            down.setdefault(ns, []).append(t_s)
    leader = [(up[ns] * 1e9 - ns) / 1e6 for ns in up]
    router = [(t - up[ns]) * 1e3 for ns, ts in down.items() if ns in up for t in ts]
    to_out = [(t * 1e9 - ns) / 1e6 for ns, ts in down.items() if ns in up for t in ts]
    return {"leader": leader, "router": router, "publish_to_router_out": to_out}


def _percentiles(values) -> dict:
    if not len(values):
        return {"n": 0, "p50_ms": None, "p95_ms": None, "p99_ms": None}
    p50, p95, p99 = np.percentile(np.asarray(values, dtype=float), [50, 95, 99])
    return {"n": len(values), "p50_ms": float(p50), "p95_ms": float(p95), "p99_ms": float(p99)}


def _is_guidance(payload: bytes) -> bool:
    import codec

    try:
        return isinstance(codec.decode(payload), codec.Guidance)
    except codec.CodecError:
        return False


def cannot_capture() -> str | None:
    """Why a capture cannot run here (None: it can)."""
    if shutil.which("tcpdump") is None:
        return "tcpdump is not installed (Debian: apt-get install tcpdump)"
    if os.geteuid() != 0:
        return "capturing on lo needs root (or CAP_NET_RAW for tcpdump): run it with sudo"
    return None


def trace(n_agents: int, duration_s: float, scenario: str, out_dir: Path) -> dict:
    """Fly one mission with ``tcpdump`` on ``lo`` and split its guidance latency."""
    from swarm.launcher import SwarmLauncher, SwarmOptions

    pcap = out_dir / "lo.pcap"
    cap = subprocess.Popen(
        ["tcpdump", "-i", "lo", "-n", "-s", str(SNAPLEN_BYTES), "-w", str(pcap), "tcp"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    launcher = SwarmLauncher(
        SwarmOptions(
            n_agents=n_agents,
            scenario=scenario,
            duration_s=duration_s,
            out_dir=str(out_dir / "mission"),
            record=False,
        )
    )
    try:
        time.sleep(1.0)  # tcpdump's socket is open before the first frame
        launcher.start()
        router_port = int(launcher.endpoint.rsplit(":", 1)[1])
        launcher.watch()
    finally:
        launcher.stop()
        cap.terminate()
        cap.wait(timeout=10)
    summary = launcher.finish()
    sightings = guidance_sightings(read_pcap(pcap), 0, _is_guidance)
    parts = split_latency(sightings, router_port)
    return {
        "n_agents": n_agents,
        "duration_s": duration_s,
        "scenario": scenario,
        "load_avg_1min": round(os.getloadavg()[0], 2),
        "mission_publish_to_receive": summary.get("transport_latency_ms"),
        **{name: _percentiles(values) for name, values in parts.items()},
    }


def _row(name: str, p: dict) -> str:
    def f(v):
        return "-" if v is None else f"{v:.3f}"

    return f"| {name} | {p.get('n', '-')} | {f(p.get('p50_ms'))} | {f(p.get('p95_ms'))} | " + (
        f"{f(p.get('p99_ms'))} |"
    )


def report(result: dict) -> str:
    m = result["mission_publish_to_receive"] or {}
    mission = {"n": m.get("n"), "p50_ms": m.get("p50"), "p95_ms": m.get("p95")}
    mission["p99_ms"] = m.get("p99")
    return "\n".join(
        [
            f"# Guidance latency, split: {result['n_agents']} agent processes, "
            f"{result['duration_s']:g} s, {result['scenario']} (load {result['load_avg_1min']})",
            "",
            "| segment | n | p50 ms | p95 ms | p99 ms |",
            "|---|---|---|---|---|",
            _row("leader: publish → on the wire to the router", result["leader"]),
            _row("router: in → out (per follower)", result["router"]),
            _row("publish → router out", result["publish_to_router_out"]),
            _row("mission: publish → receive (pump thread)", mission),
        ]
    )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m bench.transport_trace", description=description(__doc__)
    )
    parser.add_argument("--agents", type=int, default=4, help="agent processes (default: 4)")
    parser.add_argument(
        "--duration", type=float, default=30.0, help="mission length, s (default: 30)"
    )
    parser.add_argument(
        "--scenario", default="wind-driven", help="sim scenario (default: wind-driven)"
    )
    parser.add_argument(
        "--out", default=None, help="where the capture and the report go (default: a temp dir)"
    )
    return parser


def main(argv=None) -> int:
    args, _unknown = build_parser().parse_known_args(argv)
    why = cannot_capture()
    if why is not None:
        print(f"bench.transport_trace: not run: {why}")
        return 0
    out = Path(args.out or tempfile.mkdtemp(prefix="transport-trace-"))
    out.mkdir(parents=True, exist_ok=True)
    result = trace(args.agents, args.duration, args.scenario, out)
    write_report(out, "transport_trace", report(result), result)
    print(f"capture and report: {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
