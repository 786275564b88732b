"""Ground-bridge benchmark: CPU, latency out to MAVLink and CoT, and a fence download.

* ``core``: the bridge's sans-I/O work in this process (``TeamPicture`` + MAVLink gateway +
  CoT + GeoJSON/KML + the web map's snapshot) for ``--uavs`` UAVs beaconing at ``--beacon-hz``
  and a leader at 2 Hz, over ``--duration`` s of traffic: CPU seconds per second of traffic.
* ``process``: a real ``emberline ground`` process (MAVLink to a socket here, CoT over UDP to a
  socket here, GeoJSON, KML and the web map on) fed over a real Zenoh router by this process
  at the same rates; its CPU (psutil) over the run; the latency from a beacon's publish to its
  ``GLOBAL_POSITION_INT`` at the GCS socket, and from a guidance's publish to the first CoT
  view event that carries it (CoT goes out once a second, so this is at most ~1 s by design).
* ``fence``: a 64-vertex fence downloaded over UDP through the mission protocol
  (REQUEST_LIST, 64 REQUEST_INT / ITEM_INT, ACK) from the bridge process, against a bare
  pymavlink responder thread on loopback serving the same 64 items, in the same run.

Run: ``python -m bench.ground_bench [--json] [--uavs 16] [--beacon-hz 5] [--duration S]``.
Prints figures (median and p95/p99 where they are distributions), asserts nothing.
"""

from __future__ import annotations

import argparse
import json
import math
import select
import socket
import subprocess
import sys
import tempfile
import threading
import time
import uuid

import numpy as np

import codec

FP = ((-300.0, -300.0), (300.0, -300.0), (300.0, 300.0), (-300.0, 300.0))


def _fire(t_s: float, n: int = 64) -> tuple[tuple[float, float], ...]:
    r = 120.0 + 0.5 * t_s
    a = np.linspace(0, 2 * math.pi, n, endpoint=False)
    rr = r * (1 + 0.12 * np.cos(3 * a))
    return tuple(zip((rr * np.cos(a)).tolist(), (rr * np.sin(a)).tolist(), strict=True))


def _state(i: int, t_s: float, n: int) -> bytes:
    a = 0.05 * t_s + 2 * math.pi * i / n
    return codec.encode(
        codec.State(
            sender=i, seq=int(t_s * 10) % 65536, ts_ms=round(t_s * 1000), term=1, leader=0,
            role=codec.Role(1 if i == 0 else 0), mode=codec.Mode.NOMINAL,
            pose=codec.Pose(200 * math.cos(a), 200 * math.sin(a), 80.0 + 4 * i, a + math.pi / 2),
            vx_mps=-10 * math.sin(a), vy_mps=10 * math.cos(a), vz_mps=0.0, health=0.9,
            gnss=codec.GnssStatus.NOMINAL, battery_frac=0.8, pos_sigma_m=0.6,
        )
    )  # fmt: skip


def _guidance(t_s: float, seq: int) -> bytes:
    return codec.encode(
        codec.Guidance(
            sender=0, seq=seq % 65536, ts_ms=round(t_s * 1000), term=1, gsd_m=0.2, eps_m=0.5,
            pose=codec.Pose(0.0, -200.0, 80.0, 0.0), v_mps=10.0,
            polylines=(codec.Polyline(_fire(t_s), True),), footprint=FP, confidence=0.9,
        )
    )  # fmt: skip


def _traffic(n_uavs: int, beacon_hz: float, duration_s: float):
    """(t_s, key, sender, payload) in time order: beacons of every UAV, guidance at 2 Hz."""
    out = []
    for k in range(int(duration_s * beacon_hz)):
        t = k / beacon_hz
        out += [(t, f"state/{i}", i, _state(i, t, n_uavs)) for i in range(n_uavs)]
    out += [(k / 2.0, "guidance", 0, _guidance(k / 2.0, k)) for k in range(int(duration_s * 2))]
    return sorted(out, key=lambda e: e[0])


def bench_core(n_uavs: int, beacon_hz: float, duration_s: float) -> dict:
    from ground.cot import picture_events
    from ground.gis import geojson_text, picture_geojson, picture_kml
    from ground.mavlink import MavlinkGateway
    from ground.picture import TeamPicture
    from pipeline.geodesy import GeoOrigin

    origin = GeoOrigin(38.7, 27.9, 240.0)
    traffic = _traffic(n_uavs, beacon_hz, duration_s)
    pic, gw = TeamPicture(), MavlinkGateway(origin)
    c0, tick, next_slow = time.process_time(), 0.05, 0.0
    t_next = 0.0
    for t, key, sender, payload in traffic:
        pic.offer(key, sender, payload, t)
        while t >= t_next:  # the bridge's 50 ms loop
            gw.tick(pic, t_next)
            if t_next >= next_slow:  # once a second: CoT, files, the web map
                next_slow += 1.0
                picture_events(pic, origin, t_next)
                fc = picture_geojson(pic, origin, t_next)
                geojson_text(fc)
                picture_kml(fc)
                json.dumps(pic.snapshot(t_next))
            t_next += tick
    cpu_s = time.process_time() - c0
    return {"uavs": n_uavs, "beacon_hz": beacon_hz, "traffic_s": duration_s,
            "cpu_s_per_s": round(cpu_s / duration_s, 4)}  # fmt: skip


def _udp() -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    s.settimeout(0.05)
    return s


def _download(sock: socket.socket, peer, sysid: int, timeout_s: float = 5.0) -> float | None:
    """One fence download as QGC does it; its wall time, or None if it did not complete."""
    from pymavlink.dialects.v20 import common as mav

    tx = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    rx = mav.MAVLink(None, srcSystem=0, srcComponent=0)

    def ask(msg, want: str):
        end = time.perf_counter() + timeout_s
        sock.sendto(msg.pack(tx), peer)
        while time.perf_counter() < end:
            try:
                data, _ = sock.recvfrom(65535)
            except TimeoutError:
                sock.sendto(msg.pack(tx), peer)  # lost: ask again
                continue
            for m in rx.parse_buffer(data) or []:
                if m.get_type() == want and m.get_srcSystem() == sysid:
                    return m
        return None

    t0 = time.perf_counter()
    count = ask(
        tx.mission_request_list_encode(sysid, 1, mav.MAV_MISSION_TYPE_FENCE), "MISSION_COUNT"
    )
    if count is None or count.count == 0:
        return None
    for seq in range(count.count):
        req = tx.mission_request_int_encode(sysid, 1, seq, mav.MAV_MISSION_TYPE_FENCE)
        if ask(req, "MISSION_ITEM_INT") is None:
            return None
    sock.sendto(tx.mission_ack_encode(sysid, 1, 0, mav.MAV_MISSION_TYPE_FENCE).pack(tx), peer)
    return time.perf_counter() - t0


def _bare_responder(sock: socket.socket, stop: threading.Event, n_items: int) -> None:
    """A bare pymavlink vehicle serving ``n_items`` fence items (the baseline)."""
    from pymavlink.dialects.v20 import common as mav

    me = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    rx = mav.MAVLink(None, srcSystem=0, srcComponent=0)
    while not stop.is_set():
        try:
            data, peer = sock.recvfrom(65535)
        except TimeoutError:
            continue
        for m in rx.parse_buffer(data) or []:
            if m.get_type() == "MISSION_REQUEST_LIST":
                out = me.mission_count_encode(255, 190, n_items, m.mission_type)
            elif m.get_type() == "MISSION_REQUEST_INT":
                lat, lon = 387000000 + m.seq, 279000000
                out = me.mission_item_int_encode(
                    255, 190, m.seq, 5, 5001, 0, 1, n_items, 0, 0, 0, lat, lon, 0, m.mission_type
                )
            else:
                continue
            sock.sendto(out.pack(me), peer)


def bench_process(n_uavs: int, beacon_hz: float, duration_s: float, repeats: int) -> dict:
    import psutil
    import zenoh
    from pymavlink.dialects.v20 import common as mav

    from transport.router import free_tcp_endpoint
    from transport.zenoh_bus import ZenohBus
    from transport.zenoh_config import zenoh_config

    endpoint, swarm = free_tcp_endpoint(), "b" + uuid.uuid4().hex[:6]
    gcs, tak = _udp(), _udp()
    tmp = tempfile.mkdtemp(prefix="ground-bench-")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        http = f"127.0.0.1:{s.getsockname()[1]}"
    cmd = [sys.executable, "-m", "emberline", "ground", "--connect", endpoint, "--swarm", swarm,
           "--origin", "38.7,27.9,240", "--mavlink", f"udpout:127.0.0.1:{gcs.getsockname()[1]}",
           "--tak", f"udp://127.0.0.1:{tak.getsockname()[1]}", "--geojson", f"{tmp}/f.geojson",
           "--kml", f"{tmp}/f.kml", "--http", http, "--quiet"]  # fmt: skip
    with zenoh.open(zenoh_config(mode="router", listen=[endpoint])):
        proc = subprocess.Popen(cmd, stderr=subprocess.DEVNULL)
        buses = {i: ZenohBus(i, swarm, connect=[endpoint], mode="client") for i in range(n_uavs)}
        rx = mav.MAVLink(None, srcSystem=255, srcComponent=190)
        sent_state: dict[tuple[int, int], float] = {}
        sent_guid: dict[int, float] = {}
        pos_lat, cot_lat, bridge_addr = [], [], None
        try:
            time.sleep(2.0)  # the bridge's start-up (imports, Zenoh session)
            ps = psutil.Process(proc.pid)
            cpu0 = sum(ps.cpu_times()[:2])
            t0 = time.perf_counter()
            k_beacon = k_guid = 0
            while (now := time.perf_counter() - t0) < duration_s:
                while k_beacon / beacon_hz <= now:
                    t = k_beacon / beacon_hz
                    for i, bus in buses.items():
                        bus.publish(f"state/{i}", _state(i, t, n_uavs))
                        sent_state[(i + 1, round(t * 1000))] = time.perf_counter()
                    k_beacon += 1
                while k_guid / 2.0 <= now:
                    buses[0].publish("guidance", _guidance(k_guid / 2.0, k_guid))
                    sent_guid[k_guid] = time.perf_counter()
                    k_guid += 1
                for sock in select.select([gcs, tak], [], [], 0.005)[0]:
                    while True:  # drain: every datagram stamped when it is read
                        try:
                            data, addr = sock.recvfrom(65535, socket.MSG_DONTWAIT)
                        except (BlockingIOError, TimeoutError):
                            break
                        arrived = time.perf_counter()
                        if sock is gcs:
                            bridge_addr = addr
                            for m in rx.parse_buffer(data) or []:
                                if m.get_type() == "GLOBAL_POSITION_INT":
                                    sent = sent_state.get((m.get_srcSystem(), m.time_boot_ms))
                                    if sent is not None:
                                        pos_lat.append(1000 * (arrived - sent))
                        elif b"Leader view" in data:
                            seq = int(data.split(b"seq ")[1].split(b",")[0])
                            if seq in sent_guid:
                                cot_lat.append(1000 * (arrived - sent_guid.pop(seq)))
            wall = time.perf_counter() - t0
            cpu = sum(ps.cpu_times()[:2]) - cpu0
            fence = []
            for _ in range(repeats):
                if bridge_addr is not None:
                    d = _download(gcs, bridge_addr, 1)
                    if d is not None:
                        fence.append(1000 * d)
        finally:
            for bus in buses.values():
                bus.close()
            proc.terminate()
            proc.wait(10)
    stop = threading.Event()
    vehicle = _udp()
    responder = threading.Thread(target=_bare_responder, args=(vehicle, stop, 64), daemon=True)
    responder.start()
    bare = [1000 * d for _ in range(repeats)
            if (d := _download(gcs, vehicle.getsockname(), 1)) is not None]  # fmt: skip
    stop.set()
    responder.join(2)
    return {
        "uavs": n_uavs,
        "beacon_hz": beacon_hz,
        "bridge_cpu_percent_of_a_core": round(100 * cpu / wall, 1),
        "beacon_to_mavlink_ms": _pcts(pos_lat),
        "guidance_to_cot_ms": _pcts(cot_lat),
        "fence_download_64_ms": _pcts(fence),
        "bare_pymavlink_download_64_ms": _pcts(bare),
    }


def _pcts(values) -> dict:
    if not values:
        return {"n": 0}
    p50, p95, p99 = np.percentile(np.asarray(values, dtype=float), [50, 95, 99])
    return {"n": len(values), "p50": round(p50, 2), "p95": round(p95, 2), "p99": round(p99, 2)}


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="python -m bench.ground_bench",
        description="Measure the ground bridge: CPU at N UAVs, beacon/guidance to MAVLink and "
        "CoT latency, and a 64-vertex fence download against bare pymavlink. Prints figures; "
        "asserts nothing.",
    )
    ap.add_argument("--uavs", type=int, default=16, help="UAVs beaconing (default: 16)")
    ap.add_argument("--beacon-hz", type=float, default=5.0, help="beacon rate, Hz (default: 5)")
    ap.add_argument("--duration", type=float, default=20.0, help="traffic per run, s (default: 20)")
    ap.add_argument("--repeats", type=int, default=7, help="fence downloads each (default: 7)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    return ap


def main(argv: list[str] | None = None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    core = bench_core(args.uavs, args.beacon_hz, args.duration)
    proc = bench_process(args.uavs, args.beacon_hz, args.duration, args.repeats)
    if args.json:
        print(json.dumps({"core": core, "process": proc}, indent=2))
        return 0
    print(f"core (in-process, sans-I/O): {core['cpu_s_per_s']:.3f} CPU s per s of traffic "
          f"({args.uavs} UAVs at {args.beacon_hz:g} Hz, guidance at 2 Hz)")  # fmt: skip
    print(f"bridge process: {proc['bridge_cpu_percent_of_a_core']} % of a core")
    for name in ("beacon_to_mavlink_ms", "guidance_to_cot_ms", "fence_download_64_ms",
                 "bare_pymavlink_download_64_ms"):  # fmt: skip
        p = proc[name]
        line = "no samples" if not p["n"] else (
            f"p50 {p['p50']:.1f} / p95 {p['p95']:.1f} / p99 {p['p99']:.1f} ms (n={p['n']})"
        )  # fmt: skip
        print(f"  {name:<32} {line}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
