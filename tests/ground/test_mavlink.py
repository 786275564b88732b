"""The MAVLink face of the picture, driven by a pymavlink client acting as QGroundControl."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest
import shapely
from pymavlink.dialects.v20 import common as mav

import codec
from ground.mavlink import MODE_MAP, MavlinkGateway, sysid_of
from ground.picture import TeamPicture
from pipeline.geodesy import GeoOrigin, wgs84_to_enu

ORIGIN = GeoOrigin(38.7012, 27.9104, 240.0)
FP = ((-150.0, -150.0), (150.0, -150.0), (150.0, 150.0), (-150.0, 150.0))


def _state(i, t_ms, x, y, mode=codec.Mode.NOMINAL, gnss=codec.GnssStatus.NOMINAL):
    return codec.State(
        sender=i, seq=t_ms // 200, ts_ms=t_ms, term=1, leader=0,
        role=codec.Role(1 if i == 0 else 0),
        mode=mode, pose=codec.Pose(x, y, 80.0 + 4 * i, 0.3), vx_mps=6.0, vy_mps=2.0, vz_mps=-0.5,
        health=0.9, gnss=gnss, battery_frac=0.75, pos_sigma_m=0.7,
    )  # fmt: skip


def _fire(radius_m, n=300):
    a = np.linspace(0, 2 * math.pi, n, endpoint=False)
    r = radius_m * (1 + 0.15 * np.cos(5 * a))
    return tuple(zip((r * np.cos(a)).tolist(), (r * np.sin(a)).tolist(), strict=True))


def _guidance(t_ms, seq, radius_m):
    return codec.Guidance(
        sender=0, seq=seq, ts_ms=t_ms, term=1, gsd_m=0.2, eps_m=0.3,
        pose=codec.Pose(0.0, -100.0, 80.0, 0.0), v_mps=8.0,
        polylines=(codec.Polyline(_fire(radius_m), True),), footprint=FP,
    )  # fmt: skip


class Gcs:
    """A ground control station: sysid 255, component 190, pymavlink's common dialect."""

    def __init__(self, gateway, picture):
        self.gw, self.pic = gateway, picture
        self.mav = mav.MAVLink(None, srcSystem=255, srcComponent=mav.MAV_COMP_ID_MISSIONPLANNER)
        self.rx = mav.MAVLink(None, srcSystem=0, srcComponent=0)

    def send(self, msg, now_s=2.0):
        return self.parse(self.gw.receive(msg.pack(self.mav), self.pic, now_s))

    def parse(self, frames):
        out = []
        for f in frames:
            out += self.rx.parse_buffer(f) or []
        return out

    def tick(self, now_s):
        return self.parse(self.gw.tick(self.pic, now_s))


@pytest.fixture
def team():
    pic = TeamPicture(map_cell_m=1.0)
    truth = {0: (0.0, -100.0), 1: (-15.0, -110.0), 2: (15.0, -110.0)}
    for i, (x, y) in truth.items():
        pic.offer(f"state/{i}", i, codec.encode(_state(i, 1000, x, y)), 1.0)
    pic.offer("guidance", 0, codec.encode(_guidance(1000, 1, 60.0)), 1.0)
    gw = MavlinkGateway(ORIGIN)
    return Gcs(gw, pic), truth


def test_every_uav_is_its_own_system_and_within_a_metre_of_the_truth(team):
    gcs, truth = team
    gcs.send(gcs.mav.heartbeat_encode(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0))
    msgs = gcs.tick(1.2)
    beats = {m.get_srcSystem(): m for m in msgs if m.get_type() == "HEARTBEAT"}
    assert sorted(beats) == [sysid_of(i) for i in sorted(truth)]
    base, custom, status = MODE_MAP["NOMINAL"]
    assert all((b.type, b.base_mode, b.custom_mode, b.system_status) == (
        mav.MAV_TYPE_QUADROTOR, base, custom, status) for b in beats.values())  # fmt: skip
    for m in msgs:
        if m.get_type() == "GLOBAL_POSITION_INT":
            i = m.get_srcSystem() - 1
            enu = wgs84_to_enu(ORIGIN, np.array([[m.lon / 1e7, m.lat / 1e7, m.alt / 1000]]))[0]
            assert math.dist(enu[:2], truth[i]) < 1.0 and abs(enu[2] - (80 + 4 * i)) < 1.0
            assert m.relative_alt == (80 + 4 * i) * 1000
            assert (m.vx, m.vy, m.vz) == (200, 600, 50)  # north, east, down in cm/s
    kinds = {m.get_type() for m in msgs}
    assert {"ATTITUDE", "SYS_STATUS", "GPS_RAW_INT", "MISSION_CURRENT"} <= kinds
    gps = next(m for m in msgs if m.get_type() == "GPS_RAW_INT")
    assert gps.fix_type == mav.GPS_FIX_TYPE_3D_FIX and gps.eph == 65535  # no HDOP known
    assert gps.h_acc == 700  # the beacon's 1-sigma, mm


def test_the_connect_handshake_autopilot_version_params_and_unsupported_commands(team):
    gcs, _ = team
    req = gcs.mav.command_long_encode(
        sysid_of(1), 1, mav.MAV_CMD_REQUEST_MESSAGE, 0,
        mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0,
    )  # fmt: skip
    got = gcs.send(req)
    ack = next(m for m in got if m.get_type() == "COMMAND_ACK")
    ver = next(m for m in got if m.get_type() == "AUTOPILOT_VERSION")
    assert ack.result == mav.MAV_RESULT_ACCEPTED and ver.get_srcSystem() == sysid_of(1)
    for cap in (
        mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2,
        mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT,
        mav.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE,
    ):
        assert ver.capabilities & cap
    params = [m for m in gcs.send(gcs.mav.param_request_list_encode(sysid_of(1), 1))
              if m.get_type() == "PARAM_VALUE"]  # fmt: skip
    assert len(params) == params[0].param_count and [p.param_index for p in params] == [0, 1, 2, 3]
    arm = gcs.mav.command_long_encode(sysid_of(2), 1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0,
                                      1, 0, 0, 0, 0, 0, 0)  # fmt: skip
    (ack,) = gcs.send(arm)
    assert ack.result == mav.MAV_RESULT_UNSUPPORTED and ack.get_srcSystem() == sysid_of(2)


def _download_fence(gcs, sysid, drop=None, now_s=2.0):
    """QGC's fence download; ``drop`` names one item request whose answer is lost (retried)."""
    (count,) = gcs.send(
        gcs.mav.mission_request_list_encode(sysid, 1, mav.MAV_MISSION_TYPE_FENCE), now_s
    )
    items = []
    for seq in range(count.count):
        req = gcs.mav.mission_request_int_encode(sysid, 1, seq, mav.MAV_MISSION_TYPE_FENCE)
        got = gcs.send(req, now_s)
        if seq == drop:
            got = gcs.send(req, now_s)  # the first answer was lost: ask again
        (item,) = got
        assert item.seq == seq and item.mission_type == mav.MAV_MISSION_TYPE_FENCE
        items.append(item)
    gcs.send(
        gcs.mav.mission_ack_encode(sysid, 1, mav.MAV_MISSION_ACCEPTED, mav.MAV_MISSION_TYPE_FENCE)
    )
    return items


def _fence_id(msgs):
    cur = next(m for m in msgs if m.get_type() == "MISSION_CURRENT")
    payload = bytes(cur.get_msgbuf()[10 : 10 + cur.get_header().mlen]).ljust(18, b"\0")
    return struct.unpack_from("<I", payload, 10)[0]


def test_the_fence_download_is_the_perimeter_within_tolerance_even_with_a_lost_answer(team):
    gcs, _ = team
    items = _download_fence(gcs, sysid_of(0), drop=5)
    assert 3 <= len(items) <= 64
    assert all(it.command == mav.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION for it in items)
    assert all(it.param1 == len(items) and it.frame == mav.MAV_FRAME_GLOBAL_INT for it in items)
    ll = np.array([[it.y / 1e7, it.x / 1e7] for it in items])
    fence = shapely.Polygon(wgs84_to_enu(ORIGIN, ll)[:, :2])
    fire = shapely.Polygon(_fire(60.0))
    assert fence.is_valid and fence.hausdorff_distance(fire) < 4.0
    # a request beyond the fence is refused by name
    (nak,) = gcs.send(
        gcs.mav.mission_request_int_encode(sysid_of(0), 1, 999, mav.MAV_MISSION_TYPE_FENCE)
    )
    assert nak.get_type() == "MISSION_ACK" and nak.type == mav.MAV_MISSION_INVALID_SEQUENCE


def test_a_transfer_serves_its_snapshot_and_fence_id_changes_when_the_fire_grows(team):
    gcs, _ = team
    before = _fence_id(gcs.tick(1.2))
    sysid = sysid_of(0)
    (count,) = gcs.send(gcs.mav.mission_request_list_encode(sysid, 1, mav.MAV_MISSION_TYPE_FENCE))
    # the fire grows mid-download: the transfer keeps serving what it counted
    gcs.pic.offer("guidance", 0, codec.encode(_guidance(2000, 2, 90.0)), 2.0)
    items = []
    for seq in range(count.count):
        (item,) = gcs.send(
            gcs.mav.mission_request_int_encode(sysid, 1, seq, mav.MAV_MISSION_TYPE_FENCE)
        )
        items.append(item)
    ll = np.array([[it.y / 1e7, it.x / 1e7] for it in items])
    radius = np.hypot(*wgs84_to_enu(ORIGIN, ll)[:, :2].T)
    assert radius.max() < 75.0  # the 60 m fire, not the 90 m one
    # the fence follows the map at most every FENCE_REFRESH_S (2 s after the first, at 1.2 s)
    assert _fence_id(gcs.tick(2.5)) == before
    after = _fence_id(gcs.tick(3.5))
    assert after != before
    grown = _download_fence(gcs, sysid, now_s=3.6)
    ll = np.array([[it.y / 1e7, it.x / 1e7] for it in grown])
    assert np.hypot(*wgs84_to_enu(ORIGIN, ll)[:, :2].T).max() > 90.0


def test_garbage_and_unknown_messages_are_counted_never_raised(team):
    gcs, _ = team
    assert gcs.gw.receive(b"\xfd\x09garbage\x00\xff" * 3, gcs.pic, 2.0) == []
    assert gcs.gw.counts["bad"] >= 1
    odd = gcs.mav.manual_control_encode(sysid_of(0), 0, 0, 0, 0, 0)
    assert gcs.send(odd) == []
    assert gcs.gw.receive(b"", gcs.pic, 2.0) == []


def test_signed_links_sign_what_they_send_and_refuse_unsigned_requests(team):
    _, _ = team
    key = bytes(range(32))
    pic = team[0].pic
    gw = MavlinkGateway(ORIGIN, signing_key=key)
    frames = gw.tick(pic, 1.2)
    assert frames and all(f[2] & mav.MAVLINK_IFLAG_SIGNED for f in frames)
    unsigned = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    req = unsigned.param_request_list_encode(sysid_of(0), 1).pack(unsigned)
    assert gw.receive(req, pic, 2.0) == [] and gw.counts["bad"] == 1
    signer = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    signer.signing.secret_key, signer.signing.sign_outgoing = key, True
    signer.signing.link_id, signer.signing.timestamp = 1, frames and 10**11
    got = gw.receive(signer.param_request_list_encode(sysid_of(0), 1).pack(signer), pic, 2.0)
    assert len(got) == 4


def test_mode_changes_and_handovers_arrive_as_statustext(team):
    gcs, _ = team
    gcs.tick(1.2)
    gcs.pic.offer("state/2", 2, codec.encode(_state(2, 1500, 15.0, -110.0, codec.Mode.AVOID)), 1.5)
    hand = codec.Guidance(
        sender=1, seq=9, ts_ms=1600, term=2, gsd_m=0.2, eps_m=0.3,
        pose=codec.Pose(-15.0, -110.0, 84.0, 0.0), v_mps=8.0, polylines=(),
    )  # fmt: skip
    gcs.pic.offer("guidance", 1, codec.encode(hand), 1.6)
    texts = {(m.get_srcSystem(), m.text) for m in gcs.tick(1.7) if m.get_type() == "STATUSTEXT"}
    assert (sysid_of(2), "UAV 2 mode NOMINAL -> AVOID") in texts
    assert (sysid_of(1), "leader 0 -> 1, term 2") in texts


def test_statustext_goes_on_past_the_events_the_picture_keeps_and_nan_is_counted(team):
    gcs, _ = team
    gcs.tick(1.2)
    texts = 0
    for k in range(260):  # more mode changes than the picture's 200 kept events
        mode = codec.Mode.AVOID if k % 2 else codec.Mode.NOMINAL
        gcs.pic.offer("state/2", 2, codec.encode(_state(2, 1500 + 10 * k, 15.0, -110.0, mode)), 1.5)
        texts += sum(m.get_type() == "STATUSTEXT" for m in gcs.tick(1.5 + 0.01 * k))
    assert texts == 259  # every change: the first beacon repeats the fixture's NOMINAL
    nan = gcs.mav.command_long_encode(sysid_of(0), 1, mav.MAV_CMD_REQUEST_MESSAGE, 0,
                                      float("nan"), 0, 0, 0, 0, 0, 0)  # fmt: skip
    params = gcs.mav.param_request_list_encode(sysid_of(0), 1)
    got = gcs.parse(gcs.gw.receive(nan.pack(gcs.mav) + params.pack(gcs.mav), gcs.pic, 2.0))
    assert [m.result for m in got if m.get_type() == "COMMAND_ACK"] == [mav.MAV_RESULT_UNSUPPORTED]
    assert sum(m.get_type() == "PARAM_VALUE" for m in got) == 4  # the next message still served
