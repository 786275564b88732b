"""The ground bridge: a Guidance rendered as GeoJSON, the newest-guidance tracker, and the
bridge on a real Zenoh session."""

from __future__ import annotations

import pytest

import codec
from ground.geojson import guidance_to_geojson
from ground.tracker import GuidanceTracker, is_newer_guidance
from pipeline.geodesy import GeoOrigin

ORIGIN = GeoOrigin(38.7012, 27.9104, 240.0)


def test_guidance_becomes_polygons_lines_and_a_leader_point():
    msg = codec.Guidance(
        sender=0,
        seq=7,
        ts_ms=1500,
        term=2,
        gsd_m=0.15,
        eps_m=0.45,
        pose=codec.Pose(10.0, 20.0, 80.0, 0.5),
        v_mps=12.0,
        polylines=(
            codec.Polyline(((0.0, 0.0), (100.0, 0.0), (100.0, 100.0)), True),
            codec.Polyline(((0.0, 0.0), (0.0, 50.0)), False),
        ),
    )
    fc = guidance_to_geojson(msg, ORIGIN)
    assert fc["type"] == "FeatureCollection"
    poly, line, point = fc["features"]
    ring = poly["geometry"]["coordinates"][0]
    assert poly["geometry"]["type"] == "Polygon" and ring[0] == ring[-1] and len(ring) == 4
    assert ring[0] == pytest.approx([ORIGIN.lon_deg, ORIGIN.lat_deg], abs=1e-8)
    assert line["geometry"]["type"] == "LineString"
    assert point["geometry"]["type"] == "Point"
    assert point["properties"]["term"] == 2 and point["properties"]["kind"] == "leader"
    assert point["geometry"]["coordinates"][2] == pytest.approx(ORIGIN.alt_m + 80.0, abs=0.01)


def test_the_bridge_writes_the_perimeter_it_hears_on_zenoh(tmp_path):
    import json
    import threading
    import time
    import uuid

    import zenoh

    from ground.bridge import run_ground
    from transport.router import free_tcp_endpoint
    from transport.zenoh_bus import ZenohBus
    from transport.zenoh_config import zenoh_config

    endpoint = free_tcp_endpoint()
    swarm = "g" + uuid.uuid4().hex[:8]
    out = tmp_path / "perimeter.geojson"
    stop = threading.Event()
    msg = codec.Guidance(
        sender=0,
        seq=1,
        ts_ms=0,
        term=1,
        gsd_m=0.15,
        eps_m=0.45,
        pose=codec.Pose(0.0, 0.0, 80.0, 0.0),
        v_mps=10.0,
        polylines=(codec.Polyline(((0.0, 0.0), (50.0, 0.0), (50.0, 50.0)), True),),
    )
    with zenoh.open(zenoh_config(mode="router", listen=[endpoint])):
        bridge = threading.Thread(
            target=run_ground,
            kwargs={
                "connect": [endpoint],
                "swarm": swarm,
                "origin": ORIGIN,
                "out_path": str(out),
                "stop": stop,
            },
        )
        bridge.start()
        leader = ZenohBus(0, swarm, connect=[endpoint], mode="client")
        try:
            deadline = time.monotonic() + 10
            while not out.exists():
                assert time.monotonic() < deadline, "no GeoJSON written"
                leader.publish("guidance", codec.encode(msg))
                leader.publish("guidance", b"\x00garbage")
                time.sleep(0.05)
        finally:
            stop.set()
            bridge.join(10)
            leader.close()
    assert not bridge.is_alive()
    fc = json.loads(out.read_text())
    assert fc["features"][0]["geometry"]["type"] == "Polygon"
    assert fc["features"][0]["properties"]["term"] == 1


def _guidance(term=1, seq=1, ts_ms=1000, points=((0.0, 0.0), (50.0, 0.0), (50.0, 50.0))):
    return codec.Guidance(
        sender=0,
        seq=seq,
        ts_ms=ts_ms,
        term=term,
        gsd_m=0.15,
        eps_m=0.45,
        pose=codec.Pose(0.0, 0.0, 80.0, 0.0),
        v_mps=10.0,
        polylines=(codec.Polyline(points, True),),
    )


def _shown(tracker: GuidanceTracker, *msgs) -> list:
    """Offer each message; the (term, seq) shown after each one."""
    out = []
    for m in msgs:
        tracker.offer(codec.encode(m))
        out.append((tracker.best.term, tracker.best.seq))
    return out


def test_a_reordered_or_duplicated_older_guidance_does_not_replace_the_newer_one():
    tracker = GuidanceTracker(ORIGIN)
    newer, older = _guidance(seq=5, ts_ms=3000), _guidance(seq=4, ts_ms=2500)
    assert _shown(tracker, newer, older, newer) == [(1, 5), (1, 5), (1, 5)]
    assert tracker.counts == {"guidance": 3, "malformed": 0, "written": 1}


def test_within_a_term_newer_means_later_timestamp_then_later_seq_across_the_wraps():
    tracker = GuidanceTracker(ORIGIN)
    msgs = [
        _guidance(seq=65535, ts_ms=2**32 - 100),
        _guidance(seq=0, ts_ms=50),  # both wrapped: newer
        _guidance(seq=65534, ts_ms=2**32 - 200),  # from before the wrap: older
        _guidance(seq=1, ts_ms=50),  # same timestamp, later seq
    ]
    assert _shown(tracker, *msgs) == [(1, 65535), (1, 0), (1, 0), (1, 1)]


def test_a_higher_term_wins_even_with_an_older_timestamp_and_a_lower_one_never_does():
    assert is_newer_guidance(_guidance(term=3, ts_ms=10), _guidance(term=2, ts_ms=9000))
    assert not is_newer_guidance(_guidance(term=1, ts_ms=9000), _guidance(term=2, ts_ms=10))
    assert is_newer_guidance(_guidance(), None)
    assert not is_newer_guidance(_guidance(), _guidance())


def test_a_one_vertex_perimeter_is_a_point_not_a_linestring():
    fc = guidance_to_geojson(_guidance(points=((10.0, 20.0),)), ORIGIN)
    perimeter, leader = fc["features"]
    assert perimeter["geometry"]["type"] == "Point"
    assert perimeter["properties"]["kind"] == "perimeter"
    assert len(perimeter["geometry"]["coordinates"]) == 2
    assert leader["properties"]["kind"] == "leader"
