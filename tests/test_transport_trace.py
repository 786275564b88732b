"""bench.transport_trace's pure parts on a capture written here: a guidance frame is found by its
attachment and payload, told from a beacon by decoding, and split into the leader's side, the
router and publish → router out."""

from __future__ import annotations

import struct

import pytest

import codec
from bench import transport_trace as tt

ROUTER, LEADER_PORT, FOLLOWER_PORTS = 7447, 50001, (50002, 50003)


def _guidance(seq: int) -> bytes:
    msg = codec.Guidance(
        sender=0,
        seq=seq,
        ts_ms=1000 + seq,
        term=1,
        gsd_m=0.15,
        eps_m=0.45,
        pose=codec.Pose(10.0, 20.0, 80.0, 0.5),
        v_mps=12.0,
        polylines=(codec.Polyline(((12.0, 25.0), (40.0, 31.5), (55.2, 10.1)), True),),
    )
    return codec.encode(msg)


def _frame(publish_ns: int, seq: int, payload: bytes) -> bytes:
    # some framing before, our attachment, the payload's length as a varint, the payload
    assert len(payload) < 128
    return b"\x12\x34" + struct.pack("<BqI", 0, publish_ns, seq) + bytes([len(payload)]) + payload


def _packet(t_s: float, sport: int, dport: int, payload: bytes) -> bytes:
    tcp = struct.pack(">HHIIBBHHH", sport, dport, 0, 0, 5 << 4, 0x18, 65535, 0, 0) + payload
    ip = struct.pack(
        ">BBHHHBBH4s4s", 0x45, 0, 20 + len(tcp), 0, 0, 64, 6, 0, b"\x7f\0\0\1", b"\x7f\0\0\1"
    )
    frame = b"\0" * 12 + b"\x08\x00" + ip + tcp  # Ethernet header, as on lo
    sec, usec = int(t_s), round((t_s - int(t_s)) * 1e6)
    return struct.pack("<IIII", sec, usec, len(frame), len(frame)) + frame


def _pcap(packets: list[bytes]) -> bytes:
    return struct.pack("<IHHiIII", 0xA1B2C3D4, 2, 4, 0, 0, 65535, 1) + b"".join(packets)


def test_a_guidance_is_split_into_the_leader_the_router_and_the_rest(tmp_path):
    t0 = 1_700_000_000.0
    publish_ns = int(t0 * 1e9)
    beacon = b"\x00" * codec.STATE_BYTES  # not a guidance: it does not decode as one
    packets = [
        _packet(t0 + 0.0002, LEADER_PORT, ROUTER, _frame(publish_ns, 0, _guidance(0))),
        _packet(t0 + 0.0003, LEADER_PORT, ROUTER, _frame(publish_ns + 100_000, 0, beacon)),
        _packet(t0 + 0.0007, ROUTER, FOLLOWER_PORTS[0], _frame(publish_ns, 0, _guidance(0))),
        _packet(t0 + 0.0012, ROUTER, FOLLOWER_PORTS[1], _frame(publish_ns, 0, _guidance(0))),
    ]
    path = tmp_path / "lo.pcap"
    path.write_bytes(_pcap(packets))
    assert len(list(tt.read_pcap(path))) == 4
    sightings = list(tt.guidance_sightings(tt.read_pcap(path), 0, tt._is_guidance))
    assert [(ns, sport, dport) for ns, _, sport, dport in sightings] == [
        (publish_ns, LEADER_PORT, ROUTER),
        (publish_ns, ROUTER, FOLLOWER_PORTS[0]),
        (publish_ns, ROUTER, FOLLOWER_PORTS[1]),
    ]
    parts = tt.split_latency(sightings, ROUTER)
    assert parts["leader"] == pytest.approx([0.2], abs=1e-3)
    assert sorted(parts["router"]) == pytest.approx([0.5, 1.0], abs=1e-3)
    assert sorted(parts["publish_to_router_out"]) == pytest.approx([0.7, 1.2], abs=1e-3)


def test_a_capture_of_another_link_type_is_a_named_error(tmp_path):
    path = tmp_path / "odd.pcap"
    path.write_bytes(struct.pack("<IHHiIII", 0xA1B2C3D4, 2, 4, 0, 0, 65535, 9999))
    with pytest.raises(ValueError, match="link type 9999"):
        list(tt.read_pcap(path))
