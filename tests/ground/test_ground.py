"""The ground bridge: which guidance is shown, and the whole bridge on a real Zenoh session with
every output at once (MAVLink to a GCS socket, CoT over UDP, a refusing TAK server, GeoJSON,
KML and the web map)."""

from __future__ import annotations

import json
import math
import re
import socket
import threading
import time
import urllib.request
import uuid

import pytest

import codec
from ground.picture import TeamPicture
from ground.tracker import is_newer_guidance
from pipeline.geodesy import GeoOrigin

ORIGIN = GeoOrigin(38.7012, 27.9104, 240.0)
TIMEOUT_S = 20.0


def _guidance(term=1, seq=1, ts_ms=1000, points=((0.0, 0.0), (50.0, 0.0), (50.0, 50.0))):
    return codec.Guidance(
        sender=0,
        seq=seq,
        ts_ms=ts_ms,
        term=term,
        gsd_m=0.25,
        eps_m=0.45,
        pose=codec.Pose(0.0, 0.0, 80.0, 0.0),
        v_mps=10.0,
        polylines=(codec.Polyline(points, True),),
        footprint=((-60.0, -60.0), (60.0, -60.0), (60.0, 60.0), (-60.0, 60.0)),
    )


def _shown(picture: TeamPicture, *msgs) -> list:
    """Offer each message; the (term, seq) shown after each one."""
    out = []
    for m in msgs:
        picture.offer("guidance", m.sender, codec.encode(m), 1.0)
        out.append((picture.guidance.term, picture.guidance.seq))
    return out


def test_a_reordered_or_duplicated_older_guidance_does_not_replace_the_newer_one():
    picture = TeamPicture()
    newer, older = _guidance(seq=5, ts_ms=3000), _guidance(seq=4, ts_ms=2500)
    assert _shown(picture, newer, older, newer) == [(1, 5), (1, 5), (1, 5)]
    assert picture.counts["guidance"] == 3 and picture.counts["older"] == 2


def test_within_a_term_newer_means_later_timestamp_then_later_seq_across_the_wraps():
    picture = TeamPicture()
    msgs = [
        _guidance(seq=65535, ts_ms=2**32 - 100),
        _guidance(seq=0, ts_ms=50),  # both wrapped: newer
        _guidance(seq=65534, ts_ms=2**32 - 200),  # from before the wrap: older
        _guidance(seq=1, ts_ms=50),  # same timestamp, later seq
    ]
    assert _shown(picture, *msgs) == [(1, 65535), (1, 0), (1, 0), (1, 1)]


def test_a_higher_term_wins_even_with_an_older_timestamp_and_a_lower_one_never_does():
    assert is_newer_guidance(_guidance(term=3, ts_ms=10), _guidance(term=2, ts_ms=9000))
    assert not is_newer_guidance(_guidance(term=1, ts_ms=9000), _guidance(term=2, ts_ms=10))
    assert is_newer_guidance(_guidance(), None)
    assert not is_newer_guidance(_guidance(), _guidance())


def _udp_socket() -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(0.2)
    return sock


def _closed_tcp_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _until(predicate, what: str):
    deadline = time.monotonic() + TIMEOUT_S
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"{what} within {TIMEOUT_S} s")


@pytest.mark.slow
def test_the_bridge_drives_every_output_from_one_subscription_and_never_publishes(tmp_path):
    zenoh = pytest.importorskip("zenoh")
    from pymavlink.dialects.v20 import common as mav

    from ground.bridge import BridgeOptions, run_bridge
    from transport.router import free_tcp_endpoint
    from transport.zenoh_bus import ZenohBus
    from transport.zenoh_config import zenoh_config

    endpoint = free_tcp_endpoint()
    swarm = "g" + uuid.uuid4().hex[:8]
    gcs, tak = _udp_socket(), _udp_socket()
    geo, kml = tmp_path / "fire.geojson", tmp_path / "fire.kml"
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        http_port = s.getsockname()[1]
    opts = BridgeOptions(
        connect=[endpoint], origin=ORIGIN, swarm=swarm,
        mavlink=[f"udpout:127.0.0.1:{gcs.getsockname()[1]}"],
        tak=[f"udp://127.0.0.1:{tak.getsockname()[1]}", f"tcp://127.0.0.1:{_closed_tcp_port()}"],
        geojson=str(geo), kml=str(kml), http=f"127.0.0.1:{http_port}", duration_s=60.0,
    )  # fmt: skip
    stop = threading.Event()
    with zenoh.open(zenoh_config(mode="router", listen=[endpoint])) as router:
        heard_from_bridge = []
        spy = router.declare_subscriber(
            f"emberline/{swarm}/**", lambda s: heard_from_bridge.append(s)
        )
        bridge = threading.Thread(target=run_bridge, args=(opts, stop), daemon=True)
        bridge.start()
        leader = ZenohBus(0, swarm, connect=[endpoint], mode="client", delivery="reliable")
        follower = ZenohBus(1, swarm, connect=[endpoint], mode="client", delivery="reliable")
        try:
            t0 = time.time()

            def publish_round() -> None:
                t_ms = round((time.time() - t0) * 1000) + 1000
                leader.publish("guidance", codec.encode(_guidance(seq=t_ms % 65536, ts_ms=t_ms)))
                st = codec.State(
                    sender=1, seq=t_ms % 65536, ts_ms=t_ms, term=1, leader=0,
                    role=codec.Role.FOLLOWER, mode=codec.Mode.NOMINAL,
                    pose=codec.Pose(-20.0, -30.0, 84.0, 0.0), vx_mps=8.0, vy_mps=0.0,
                    vz_mps=0.0, health=0.9, gnss=codec.GnssStatus.NOMINAL, battery_frac=0.8,
                    pos_sigma_m=0.5,
                )  # fmt: skip
                follower.publish("state/1", codec.encode(st))
                leader.publish("guidance", b"\x00garbage")

            def state_with_a_uav():
                publish_round()
                try:
                    with urllib.request.urlopen(
                        f"http://127.0.0.1:{http_port}/api/state", timeout=2
                    ) as r:
                        snap = json.load(r)
                except OSError:
                    return None
                return snap if snap.get("uavs") and snap["map"]["rings"] else None

            snap = _until(state_with_a_uav, "the web map's /api/state shows the UAV and the fire")
            assert snap["uavs"][0]["id"] == 1 and snap["leader"] == 0
            with urllib.request.urlopen(f"http://127.0.0.1:{http_port}/", timeout=2) as r:
                page = r.read().decode()
            assert "<svg" in page and "EventSource" in page
            # self-contained: nothing loaded from elsewhere (no tiles, CDN or web font)
            assert not re.findall(r"(?:src|href)\s*=\s*[\"']?\s*(?:https?:)?//", page)
            assert "@import" not in page and "url(" not in page

            def geojson_written():
                publish_round()
                if not (geo.exists() and kml.exists()):
                    return None
                features = json.loads(geo.read_text())["features"]
                kinds = {f["properties"]["kind"] for f in features}
                return features if {"fire_map", "uav"} <= kinds else None

            features = _until(geojson_written, "the GeoJSON and KML files")
            kinds = {f["properties"]["kind"] for f in features}
            assert {"fire_map", "perimeter", "leader_view", "footprint", "uav"} <= kinds
            # the GCS socket hears UAV 1 (sysid 2) and is answered when it asks
            rx = mav.MAVLink(None, srcSystem=255, srcComponent=190)

            def heartbeat_from_sysid_2():
                publish_round()
                try:
                    data, bridge_addr = gcs.recvfrom(65535)
                except TimeoutError:
                    return None
                msgs = rx.parse_buffer(data) or []
                return bridge_addr if any(m.get_type() == "HEARTBEAT" and m.get_srcSystem() == 2
                                          for m in msgs) else None  # fmt: skip

            bridge_addr = _until(heartbeat_from_sysid_2, "a MAVLink heartbeat of UAV 1")
            gcs.sendto(rx.param_request_list_encode(2, 1).pack(rx), bridge_addr)

            def param_values():
                try:
                    data, _ = gcs.recvfrom(65535)
                except TimeoutError:
                    return None
                return [m for m in rx.parse_buffer(data) or [] if m.get_type() == "PARAM_VALUE"]

            assert _until(param_values, "PARAM_VALUE answers")[0].get_srcSystem() == 2
            # CoT over UDP: the UAV as a friendly rotary-wing UAV

            def cot_uav():
                publish_round()
                try:
                    data = tak.recv(65535)
                except TimeoutError:
                    return None
                return data if b'type="a-f-A-M-H-Q"' in data else None

            assert b"EMBER-1" in _until(cot_uav, "a CoT event for UAV 1")
        finally:
            stop.set()
            bridge.join(15)
            leader.close()
            follower.close()
            spy.undeclare()
    assert not bridge.is_alive()
    counts = opts.counts
    assert counts["picture"]["malformed"] >= 1  # the garbage, counted, never raised
    refused = next(v for k, v in counts["outputs"].items() if k.startswith("tcp://"))
    assert refused["connect_failures"] >= 1 and refused["sent"] == 0  # and the others went on
    assert not counts["outputs"]["errors"]
    # the bridge never publishes: everything the router saw came from the two agents
    assert all(s.attachment is not None and s.attachment.to_bytes()[0] in (0, 1)
               for s in heard_from_bridge)  # fmt: skip
    gcs.close()
    tak.close()
    assert math.isfinite(counts["picture"]["guidance"])
