"""The team on MAVLink 2 for QGroundControl, MAVProxy and Mission Planner (sans-I/O core).

One MAVLink system per UAV (sysid = agent id + 1, component 1) on one link, built and parsed
with pymavlink's ``common`` dialect. :meth:`MavlinkGateway.tick` returns what is due (the
periodic telemetry), :meth:`MavlinkGateway.receive` what a GCS's bytes ask for; the caller
moves the bytes (``ground.links``). The gateway is **read-only**: it commands nothing, and
every command it does not serve is answered ``MAV_RESULT_UNSUPPORTED``.

Per UAV:

* ``HEARTBEAT`` at 1 Hz (``MAV_TYPE_QUADROTOR``; base mode, custom mode and system status
  from the mission mode, ``MODE_MAP``), only while its beacons are fresh;
* ``GLOBAL_POSITION_INT`` and ``ATTITUDE`` at each new beacon (WGS84 from the mission origin;
  velocity north/east/down; heading);
* ``SYS_STATUS`` (battery, GNSS health) and ``GPS_RAW_INT`` (fix type from the GNSS status)
  at 1 Hz;
* ``STATUSTEXT`` on role and mode changes and handovers ("leader 0 -> 2, term 3");
* ``MISSION_CURRENT`` at 1 Hz with ``fence_id`` (a MAVLink 2 extension field that
  pymavlink's bundled ``common`` predates, so it is packed here): it changes when the fence
  changed by more than ``fence_tolerance_m``, so a GCS knows to fetch it again.

Answered: ``MAV_CMD_REQUEST_MESSAGE`` for ``AUTOPILOT_VERSION`` (capabilities MAVLINK2,
MISSION_INT, MISSION_FENCE) and for the telemetry above, ``MAV_CMD_REQUEST_AUTOPILOT_
CAPABILITIES``; ``PARAM_REQUEST_LIST`` / ``PARAM_REQUEST_READ`` (a small read-only set;
``PARAM_SET`` is echoed back unchanged); and the mission protocol's download of the fence
(``MISSION_REQUEST_LIST`` → ``MISSION_COUNT``, ``MISSION_REQUEST_INT`` → ``MISSION_ITEM_INT``
``MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION``, ``MISSION_ACK`` from the GCS ends it). Each
transfer serves a snapshot taken at its ``MISSION_REQUEST_LIST``, so a perimeter that changes
mid-download never mixes two versions; a request for a sequence number beyond it gets
``MAV_MISSION_INVALID_SEQUENCE``; repeated requests are answered again. Mission and rally
lists are empty. Every fire-map polygon is one inclusion polygon, decimated to at most
``max_fence_vertices`` vertices, simple and of at least 3.

Optional MAVLink 2 signing (``signing_key``): outgoing frames are signed and incoming ones
must be, with that 32-byte key; anything else is counted and dropped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import common as mav

from ground import mavlink_telemetry as tm
from ground.fence import FenceKeeper, FenceSnapshot
from ground.mavlink_telemetry import COMPONENT, MODE_MAP
from ground.picture import TeamPicture
from pipeline.geodesy import GeoOrigin

__all__ = ["MODE_MAP", "FenceSnapshot", "MavlinkGateway", "sysid_of"]

#: a UAV whose newest beacon is older than this is silent (no heartbeat): the GCS sees it lost
BEACON_FRESH_S = 3.0
#: a fence transfer nobody asked anything of for this long is forgotten
TRANSFER_TIMEOUT_S = 10.0
#: the fence follows the fire map at most this often, s
FENCE_REFRESH_S = 2.0


def sysid_of(agent_id: int) -> int:
    return agent_id + 1


class _Sink:
    """What pymavlink's ``send`` writes to: collects the frames."""

    def __init__(self) -> None:
        self.frames: list[bytes] = []

    def write(self, data: bytes) -> None:
        self.frames.append(bytes(data))


@dataclass
class _Transfer:
    snapshot: FenceSnapshot
    last_s: float


@dataclass
class _Vehicle:
    mav: mav.MAVLink
    sink: _Sink
    next_slow_s: float = 0.0
    last_beacon_t: float | None = None
    transfers: dict[tuple[int, int], _Transfer] = field(default_factory=dict)


class MavlinkGateway:
    """The MAVLink face of a :class:`~ground.picture.TeamPicture` (see the module doc).

    Parameters
    ----------
    origin : the mission's ENU origin.
    signing_key : 32 bytes to sign with (and to require on what arrives), or None.
    max_fence_vertices : most vertices per fence polygon.
    fence_tolerance_m : a fence change smaller than this keeps its ``fence_id``.
    """

    def __init__(
        self,
        origin: GeoOrigin,
        *,
        signing_key: bytes | None = None,
        max_fence_vertices: int = 64,
        fence_tolerance_m: float = 2.0,
    ) -> None:
        if signing_key is not None and len(signing_key) != 32:
            raise ValueError("a MAVLink 2 signing key is 32 bytes")
        self.origin = origin
        self.signing_key = signing_key
        self.vehicles: dict[int, _Vehicle] = {}
        self.parser = mav.MAVLink(None, srcSystem=0, srcComponent=0)
        self.parser.robust_parsing = True
        if signing_key is not None:
            self.parser.signing.secret_key = signing_key
            self.parser.signing.allow_unsigned_callback = lambda _mav, _msg_id: False
        self._fences = FenceKeeper(origin, max_fence_vertices, fence_tolerance_m)
        self._fence_revision = -1
        self._next_fence_s = -math.inf
        self._events_sent = 0
        self.gcs_seen = False
        self.counts = {
            "sent": 0,
            "received": 0,
            "bad": 0,
            "unsupported": 0,
            "fence_items_served": 0,
            "fence_transfers": 0,
            "invalid_sequence": 0,
        }

    # -- output -------------------------------------------------------------------------------

    def tick(self, picture: TeamPicture, now_s: float) -> list[bytes]:
        """The telemetry due at mission time ``now_s``."""
        self._refresh_fence(picture, now_s)
        out: list[bytes] = []
        # the picture keeps its newest events; its running total says how many are new
        fresh = min(picture.events_total - self._events_sent, len(picture.events))
        new_events = list(picture.events)[len(picture.events) - fresh :] if fresh > 0 else []
        self._events_sent = picture.events_total
        snap = {u["id"]: u for u in picture.uav_entries(now_s, trail_s=0.0)}
        for agent_id, track in picture.uavs.items():
            veh = self._vehicle(agent_id)
            uav = snap[agent_id]
            fresh = now_s - track.t_s <= BEACON_FRESH_S
            if track.t_s != veh.last_beacon_t:
                veh.last_beacon_t = track.t_s
                self._send(veh, tm.position(veh.mav, self.origin, uav, track.t_s))
                self._send(veh, tm.attitude(veh.mav, uav, track.t_s))
            if now_s >= veh.next_slow_s and fresh:
                veh.next_slow_s = now_s + 1.0
                self._send(veh, tm.heartbeat(veh.mav, uav))
                self._send(veh, tm.sys_status(veh.mav, uav))
                self._send(veh, tm.gps_raw(veh.mav, self.origin, uav, track.t_s))
                self._send(veh, tm.mission_current(self.fence_id))
            for e in new_events:
                if e.get("agent") == agent_id or e["kind"] == "handover":
                    text = e["text"][:50].encode()
                    sev = (
                        mav.MAV_SEVERITY_NOTICE
                        if e["kind"] == "handover"
                        else mav.MAV_SEVERITY_INFO
                    )
                    if e["kind"] != "handover" or agent_id == e.get("new"):
                        self._send(veh, veh.mav.statustext_encode(sev, text))
            out += self._drain(veh)
        return out

    # -- input --------------------------------------------------------------------------------

    def receive(self, data: bytes, picture: TeamPicture, now_s: float) -> list[bytes]:
        """A GCS's datagram; the answers to send back. Garbage is counted, never raised."""
        self._refresh_fence(picture, now_s)
        try:
            msgs = self.parser.parse_buffer(bytes(data)) or []
        except Exception:  # a signature failure or a framing error the parser raises
            self.counts["bad"] += 1
            msgs = []
        if self.parser.buf_len():
            # a datagram holds whole frames: a partial one left over is garbage, and must
            # not swallow the start of the next datagram
            self.counts["bad"] += 1
            self.parser.buf, self.parser.buf_index = bytearray(), 0
            self.parser.expected_length = mav.HEADER_LEN_V1 + 2
        out: list[bytes] = []
        for msg in msgs:
            if msg.get_type() == "BAD_DATA":
                self.counts["bad"] += 1
                continue
            self.counts["received"] += 1
            if msg.get_type() == "HEARTBEAT":
                self.gcs_seen = True
                continue
            target = getattr(msg, "target_system", None)
            for agent_id in list(picture.uavs):
                if target not in (0, None, sysid_of(agent_id)):
                    continue
                veh = self._vehicle(agent_id)
                try:
                    self._answer(veh, agent_id, msg, picture, now_s)
                except (ValueError, TypeError, OverflowError, KeyError):
                    self.counts["bad"] += 1  # a field no GCS should send (NaN, out of range)
                out += self._drain(veh)
        return out

    def _answer(self, veh: _Vehicle, agent_id: int, msg, picture, now_s: float) -> None:
        kind = msg.get_type()
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        if kind in ("COMMAND_LONG", "COMMAND_INT"):
            self._command(veh, agent_id, msg, picture, now_s)
        elif kind == "PARAM_REQUEST_LIST":
            params = self._params(agent_id, picture)
            for i, (name, value) in enumerate(params):
                self._send(veh, veh.mav.param_value_encode(name.encode(), value,
                                                           mav.MAV_PARAM_TYPE_REAL32,
                                                           len(params), i))  # fmt: skip
        elif kind in ("PARAM_REQUEST_READ", "PARAM_SET"):
            params = self._params(agent_id, picture)
            name = _param_name(msg)
            index = getattr(msg, "param_index", -1)
            for i, (pname, value) in enumerate(params):
                if pname == name or (kind == "PARAM_REQUEST_READ" and name == "" and i == index):
                    self._send(veh, veh.mav.param_value_encode(pname.encode(), value,
                                                               mav.MAV_PARAM_TYPE_REAL32,
                                                               len(params), i))  # fmt: skip
        elif kind == "MISSION_REQUEST_LIST":
            mtype = getattr(msg, "mission_type", 0)
            if mtype == mav.MAV_MISSION_TYPE_FENCE:
                snap = self._fences.fence or FenceSnapshot((), 0)
                veh.transfers[src] = _Transfer(snap, now_s)
                self.counts["fence_transfers"] += 1
                count = len(snap.items)
            else:
                count = 0  # no mission, no rally points: the bridge flies nothing
            self._send(veh, veh.mav.mission_count_encode(*src, count, mtype))
        elif kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            self._fence_item(veh, src, msg, now_s)
        elif kind == "MISSION_ACK":
            veh.transfers.pop(src, None)
        elif kind in ("MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_CLEAR_ALL"):
            # an upload or a clear: the bridge is read-only
            mtype = getattr(msg, "mission_type", 0)
            self._send(veh, veh.mav.mission_ack_encode(*src, mav.MAV_MISSION_DENIED, mtype))
            self.counts["unsupported"] += 1

    def _command(self, veh, agent_id, msg, picture, now_s) -> None:
        cmd = msg.command
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        asked = int(msg.param1) if math.isfinite(msg.param1) and 0 <= msg.param1 < 2**24 else -1
        reply = None
        if cmd == mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES or (
            cmd == mav.MAV_CMD_REQUEST_MESSAGE and asked == mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION
        ):
            reply = tm.autopilot_version(veh.mav, sysid_of(agent_id))
        elif cmd == mav.MAV_CMD_REQUEST_MESSAGE:
            uavs = {u["id"]: u for u in picture.uav_entries(now_s, trail_s=0.0)}
            uav, t = uavs.get(agent_id), picture.uavs[agent_id].t_s
            reply = {
                mav.MAVLINK_MSG_ID_HEARTBEAT: lambda: tm.heartbeat(veh.mav, uav),
                mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: lambda: tm.position(
                    veh.mav, self.origin, uav, t
                ),
                mav.MAVLINK_MSG_ID_ATTITUDE: lambda: tm.attitude(veh.mav, uav, t),
                mav.MAVLINK_MSG_ID_SYS_STATUS: lambda: tm.sys_status(veh.mav, uav),
                mav.MAVLINK_MSG_ID_GPS_RAW_INT: lambda: tm.gps_raw(veh.mav, self.origin, uav, t),
                mav.MAVLINK_MSG_ID_MISSION_CURRENT: lambda: tm.mission_current(self.fence_id),
            }.get(asked, lambda: None)()
        result = mav.MAV_RESULT_ACCEPTED if reply is not None else mav.MAV_RESULT_UNSUPPORTED
        if reply is None:
            self.counts["unsupported"] += 1
        self._send(veh, veh.mav.command_ack_encode(cmd, result, 0, 0, *src))
        if reply is not None:
            self._send(veh, reply)

    def _fence_item(self, veh: _Vehicle, src, msg, now_s: float) -> None:
        mtype = getattr(msg, "mission_type", 0)
        transfer = veh.transfers.get(src)
        if transfer is not None and now_s - transfer.last_s > TRANSFER_TIMEOUT_S:
            veh.transfers.pop(src)
            transfer = None
        items = transfer.snapshot.items if transfer and mtype == mav.MAV_MISSION_TYPE_FENCE else []
        if not 0 <= msg.seq < len(items):
            self.counts["invalid_sequence"] += 1
            self._send(
                veh, veh.mav.mission_ack_encode(*src, mav.MAV_MISSION_INVALID_SEQUENCE, mtype)
            )
            return
        transfer.last_s = now_s
        n, lat, lon = items[msg.seq]
        self._send(
            veh,
            veh.mav.mission_item_int_encode(
                *src,
                msg.seq,
                mav.MAV_FRAME_GLOBAL_INT,
                mav.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                0,
                1,
                float(n),
                0.0,
                0.0,
                0.0,
                round(lat * 1e7),
                round(lon * 1e7),
                0.0,
                mtype,
            ),
        )
        self.counts["fence_items_served"] += 1

    # -- the fence ------------------------------------------------------------------------------

    @property
    def fence(self) -> FenceSnapshot | None:
        return self._fences.fence

    @property
    def fence_id(self) -> int:
        return self._fences.fence_id

    def _refresh_fence(self, picture: TeamPicture, now_s: float) -> None:
        # at most every FENCE_REFRESH_S: decimating the map's polygons is the gateway's
        # costliest step, and a GCS fetches a fence far less often than the map changes
        if picture.map_revision != self._fence_revision and now_s >= self._next_fence_s:
            self._fence_revision = picture.map_revision
            self._next_fence_s = now_s + FENCE_REFRESH_S
            self._fences.update(picture.firemap)

    # -- message builders ---------------------------------------------------------------------

    def _vehicle(self, agent_id: int) -> _Vehicle:
        veh = self.vehicles.get(agent_id)
        if veh is None:
            sink = _Sink()
            m = mav.MAVLink(sink, srcSystem=sysid_of(agent_id), srcComponent=COMPONENT)
            if self.signing_key is not None:
                m.signing.secret_key = self.signing_key
                m.signing.link_id = 0
                m.signing.timestamp = _signing_timestamp()
                m.signing.sign_outgoing = True
            veh = self.vehicles[agent_id] = _Vehicle(m, sink)
        return veh

    def _send(self, veh: _Vehicle, msg) -> None:
        veh.mav.send(msg)
        self.counts["sent"] += 1

    @staticmethod
    def _drain(veh: _Vehicle) -> list[bytes]:
        out, veh.sink.frames = veh.sink.frames, []
        return out

    @staticmethod
    def _params(agent_id: int, picture: TeamPicture) -> list[tuple[str, float]]:
        st = picture.uavs[agent_id].state
        return [
            ("SYSID_THISMAV", float(sysid_of(agent_id))),
            ("EMB_AGENT_ID", float(agent_id)),
            ("EMB_ROLE", float(int(st.role))),
            ("EMB_TERM", float(int(st.term))),
        ]


def _param_name(msg) -> str:
    raw = msg.param_id
    if isinstance(raw, bytes):
        raw = raw.decode(errors="replace")
    return raw.rstrip("\x00")


def _signing_timestamp() -> int:
    import time

    # MAVLink 2 signing: 10 µs units since 2015-01-01 00:00:00 UTC
    return int((time.time() - 1420070400) * 1e5)
