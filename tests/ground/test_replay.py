"""``emberline ground --replay``: a recording's radio frames drive the bridge's outputs as if
live (GeoJSON here, MAVLink to a UDP socket), and bad input is one named line."""

from __future__ import annotations

import json
import socket

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink2

import codec
from emberline.cli import OneLineErrorParser
from ground.bridge import BridgeOptions
from ground.cli import register
from ground.replay import load, radio_frames, run_replay
from pipeline.geodesy import GeoOrigin, enu_to_wgs84
from swarm.recorder import MissionRecorder

ORIGIN = GeoOrigin(38.7012, 27.9104, 240.0)
FIRE = ((30.0, 30.0), (90.0, 25.0), (100.0, 70.0), (40.0, 80.0))
FP = ((0.0, 0.0), (120.0, 0.0), (120.0, 100.0), (0.0, 100.0))


def _state(i, t_ms, x, y):
    return codec.State(
        sender=i, seq=t_ms // 200, ts_ms=t_ms, term=1, leader=0,
        role=codec.Role(1 if i == 0 else 0), mode=codec.Mode.NOMINAL,
        pose=codec.Pose(x, y, 80.0 + 4 * i, 0.3), vx_mps=5.0, vy_mps=0.0, vz_mps=0.0,
        health=0.9, gnss=codec.GnssStatus.NOMINAL, battery_frac=0.8, pos_sigma_m=0.6,
    )  # fmt: skip


def _guidance(t_ms, seq):
    return codec.Guidance(
        sender=0, seq=seq, ts_ms=t_ms, term=1, gsd_m=0.2, eps_m=0.5,
        pose=codec.Pose(10.0, -15.0, 80.0, 0.0), v_mps=8.0,
        polylines=(codec.Polyline(FIRE, True),), footprint=FP, confidence=0.9,
    )  # fmt: skip


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """A 2 s sortie of two UAVs (beacons at 5 Hz, agent 1 flying east at 5 m/s, guidance at
    2 Hz), written by the flight recorder with the swarm's own metadata."""
    path = tmp_path_factory.mktemp("rec") / "mission.mcap"
    mission = {"mode": "processes", "scenario": "calm", "seed": 0, "swarm": "demo"}
    rec = MissionRecorder(path, mission, ORIGIN, base_ns=1_700_000_000 * 10**9)
    for k in range(11):
        t_ms = 200 * k
        for i in (0, 1):
            x = -20.0 + 5.0 * t_ms / 1000.0 if i == 1 else 10.0
            rec.radio(f"state/{i}", i, codec.encode(_state(i, t_ms, x, -15.0)), t_ms / 1000.0)
        if k % 5 == 0:
            rec.radio("guidance", 0, codec.encode(_guidance(t_ms, k)), t_ms / 1000.0)
    rec.finish({})
    return path


def test_frames_come_back_in_time_order_with_key_and_sender(recording):
    frames = radio_frames(load(recording))
    assert len(frames) == 11 * 2 + 3
    assert [f[0] for f in frames] == sorted(f[0] for f in frames)
    assert {(f[1], f[2]) for f in frames} == {("state/0", 0), ("state/1", 1), ("guidance", 0)}
    assert isinstance(codec.decode(frames[0][3]), codec.State | codec.Guidance)


def test_replay_writes_the_geojson_and_sends_mavlink_as_live(recording, tmp_path):
    out = tmp_path / "replay.geojson"
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs.bind(("127.0.0.1", 0))
    gcs.settimeout(0.0)
    port = gcs.getsockname()[1]
    opts = BridgeOptions(
        connect=(), origin=ORIGIN, geojson=str(out), mavlink=(f"udpout:127.0.0.1:{port}",)
    )
    try:
        assert run_replay(opts, load(recording), speed=20.0) == 0
        datagrams = []
        while True:
            try:
                datagrams.append(gcs.recv(65536))
            except BlockingIOError:
                break
    finally:
        gcs.close()
    assert opts.counts["replayed"] == 25
    assert opts.counts["picture"]["guidance"] == 3 and opts.counts["picture"]["state"] == 22
    fc = json.loads(out.read_text())
    uavs = {f["properties"]["id"]: f for f in fc["features"] if f["properties"]["kind"] == "uav"}
    assert set(uavs) == {0, 1}
    # agent 1's last beacon: x = -20 + 5 * 2 s = -10 m east of the origin, 15 m south
    lon, lat, _ = enu_to_wgs84(ORIGIN, np.array([[-10.0, -15.0, 84.0]]))[0]
    assert uavs[1]["geometry"]["coordinates"][:2] == pytest.approx([lon, lat], abs=1e-6)
    assert any(f["properties"]["kind"] == "fire_map" for f in fc["features"])
    mav = mavlink2.MAVLink(None)
    msgs = [m for d in datagrams for m in (mav.parse_buffer(d) or [])]
    assert {m.get_srcSystem() for m in msgs if m.get_type() == "GLOBAL_POSITION_INT"} == {1, 2}


def test_a_replay_stopped_early_writes_the_instant_it_reached(recording, tmp_path):
    """Stopped at 0.5 s of a 2 s sortie, the last GeoJSON is of t = 0.5 s, not of the end."""
    out = tmp_path / "early.geojson"
    opts = BridgeOptions(connect=(), origin=ORIGIN, geojson=str(out), duration_s=0.5)
    assert run_replay(opts, load(recording), speed=1.0) == 0
    assert 0 < opts.counts["replayed"] < 25
    fc = json.loads(out.read_text())
    ages = [f["properties"]["beacon_age_s"] for f in fc["features"]
            if f["properties"]["kind"] == "uav"]  # fmt: skip
    assert ages and max(ages) < 0.5, ages  # beacons at 5 Hz, offered as the sortie flew


def _ground(argv) -> int:
    """``emberline ground ARGV`` with only this command registered."""
    parser = OneLineErrorParser(prog="emberline")
    register(parser.add_subparsers())
    args = parser.parse_args(["ground", *argv])
    return args.func(args)


def test_bad_replay_input_is_one_named_line(recording, tmp_path, capsys):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not a recording")
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(recording.read_bytes()[:30])  # the magic and part of the header
    silent = tmp_path / "silent.mcap"
    MissionRecorder(silent, {"mode": "processes"}, ORIGIN).finish({})
    cases = [
        (["--replay", str(recording), "--connect", "tcp/127.0.0.1:7447"], "drop --connect"),
        (["--replay", str(tmp_path / "missing.mcap")], "missing.mcap: no such file"),
        (["--replay", str(junk)], "junk.mcap: not an MCAP file (no MCAP magic"),
        (["--replay", str(empty)], "empty.mcap: not an MCAP file (an empty file)"),
        (["--replay", str(cut)], "cut.mcap: cut short before its first record (30 bytes)"),
        (["--replay", str(silent)], "silent.mcap: no radio frames recorded"),
        (["--connect", "tcp/127.0.0.1:7447", "--speed", "4"], "--speed applies to --replay"),
        ([], "--connect ENDPOINT (a router) or --replay"),
    ]
    for argv, what in cases:
        assert _ground(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and what in err[0], err
