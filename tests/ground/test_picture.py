"""The ground's team picture from radio payloads: beacons, guidance, events, bad input."""

from __future__ import annotations

import json
import math

import pytest

import codec
from ground.picture import MissionClock, TeamPicture

FP = ((0.0, 0.0), (100.0, 0.0), (100.0, 100.0), (0.0, 100.0))


def state(sender=1, ts_ms=1000, role=codec.Role.FOLLOWER, mode=codec.Mode.NOMINAL, yaw=0.0, x=10.0):
    return codec.State(
        sender=sender, seq=ts_ms // 100, ts_ms=ts_ms, term=1, leader=0, role=role, mode=mode,
        pose=codec.Pose(x, 20.0, 80.0, yaw), vx_mps=0.0, vy_mps=8.0, vz_mps=0.0, health=0.9,
        gnss=codec.GnssStatus.NOMINAL, battery_frac=0.7, pos_sigma_m=0.8,
    )  # fmt: skip


def guidance(sender=0, term=1, seq=1, ts_ms=1000, footprint=FP):
    cut = ((40.0, 40.0), (60.0, 40.0), (60.0, 60.0), (40.0, 60.0))
    return codec.Guidance(
        sender=sender, seq=seq, ts_ms=ts_ms, term=term, gsd_m=0.2, eps_m=0.5,
        pose=codec.Pose(50.0, -20.0, 90.0, 0.0), v_mps=10.0,
        polylines=(codec.Polyline(cut, True),), footprint=footprint, confidence=0.8,
    )  # fmt: skip


def offer(pic, msg, now_s=1.0, key=None):
    k = "guidance" if isinstance(msg, codec.Guidance) else f"state/{msg.sender}"
    return pic.offer(k, msg.sender, codec.encode(msg, key=key), now_s)


def test_beacons_make_uavs_with_headings_in_degrees_from_north():
    pic = TeamPicture()
    offer(pic, state(yaw=math.pi / 2))  # ENU yaw 90 deg CCW from east: north
    (uav,) = pic.snapshot(1.5)["uavs"]
    assert uav["id"] == 1 and uav["role"] == "follower" and uav["mode"] == "NOMINAL"
    assert uav["heading_deg"] == pytest.approx(0.0) and uav["course_deg"] == pytest.approx(0.0)
    assert uav["beacon_age_s"] == pytest.approx(0.5)


def test_an_older_beacon_never_replaces_a_newer_one():
    pic = TeamPicture()
    offer(pic, state(ts_ms=2000, x=30.0))
    offer(pic, state(ts_ms=1500, x=99.0))
    assert pic.uavs[1].state.pose.x_m == 30.0


def test_role_and_mode_changes_and_a_handover_are_events():
    pic = TeamPicture()
    offer(pic, state(ts_ms=1000))
    events = offer(pic, state(ts_ms=1200, role=codec.Role.LEADER, mode=codec.Mode.HANDOVER))
    assert [e["kind"] for e in events] == ["role", "mode"]
    assert events[0]["text"] == "UAV 1 role follower -> leader"
    offer(pic, guidance(sender=0, term=1, ts_ms=1000))
    (handover,) = offer(pic, guidance(sender=1, term=2, ts_ms=1300))
    assert handover["text"] == "leader 0 -> 1, term 2"
    assert pic.leader == 1


def test_guidance_with_a_footprint_is_a_fire_map_view_and_the_current_view():
    pic = TeamPicture(map_cell_m=0.5)
    offer(pic, guidance())
    snap = pic.snapshot(2.0)
    assert snap["map"]["burned_area_m2"] == pytest.approx(400, rel=0.05)
    assert snap["view"]["footprint"] == [list(p) for p in FP]
    assert snap["guidance_age_s"] == pytest.approx(1.0)
    assert not snap["stale"]
    assert pic.snapshot(10.0)["stale"]  # > 5 s without guidance
    json.dumps(snap)  # what /api/state serves


def test_garbage_a_wrong_key_and_a_mislabelled_payload_are_counted_never_raised():
    pic = TeamPicture(key=b"swarm secret")
    assert pic.offer("guidance", 0, b"\x00garbage", 1.0) == []
    offer(pic, guidance(), key=b"another secret")
    offer(pic, guidance())  # unsigned, where the swarm signs
    pic.offer("guidance", 1, codec.encode(state(), key=b"swarm secret"), 1.0)  # a State as guidance
    assert pic.counts["malformed"] == 2 and pic.counts["unauthenticated"] == 2
    offer(pic, guidance(), key=b"swarm secret")
    assert pic.counts["guidance"] == 1 and pic.guidance is not None


def test_the_mission_clock_takes_the_fastest_delivery_as_its_offset():
    clock = MissionClock()
    assert clock.now_s(100.0) is None
    clock.observe(ts_s=10.0, wall_s=1010.5)
    clock.observe(ts_s=11.0, wall_s=1011.1)
    assert clock.now_s(1020.0) == pytest.approx(19.9)


def test_one_agent_whose_clock_runs_ahead_is_outvoted():
    clock = MissionClock()
    for sender in (1, 2, 3):
        clock.observe(ts_s=10.0, wall_s=1010.01, sender=sender)
    clock.observe(ts_s=18.0, wall_s=1010.02, sender=4)  # 8 s ahead
    assert clock.now_s(1010.02) == pytest.approx(10.01, abs=0.02)


def test_a_view_far_from_the_others_is_refused_and_counted_not_grown_into():
    pic = TeamPicture()
    offer(pic, guidance())
    far = tuple((x + 80_000.0, y) for x, y in FP)
    g = codec.Guidance(
        sender=0, seq=2, ts_ms=1100, term=1, gsd_m=0.2, eps_m=0.5,
        pose=codec.Pose(80_050.0, 0.0, 90.0, 0.0), v_mps=10.0, polylines=(), footprint=far,
    )  # fmt: skip
    offer(pic, g)
    assert pic.counts["views_out_of_range"] == 1 and pic.firemap.burned.size < 4096 * 4096


def test_events_keep_counting_past_the_ones_kept():
    pic = TeamPicture(max_events=5)
    for k in range(12):
        mode = codec.Mode.AVOID if k % 2 else codec.Mode.NOMINAL
        offer(pic, state(ts_ms=1000 + 100 * k, mode=mode))
    assert len(pic.events) == 5 and pic.events_total == 12  # joined + 11 mode changes
