"""MAVLink 2 telemetry of one UAV (pymavlink ``common``): the messages and the mode mapping.

Each builder takes the UAV's pymavlink ``MAVLink`` object (its system id and sequence) and a
UAV entry of ``TeamPicture.snapshot``; positions go to WGS84 through ``pipeline.geodesy``.

Altitude: ``relative_alt`` is exact (above the mission origin's ground). ``alt`` carries the
height above the WGS84 ellipsoid, the frame of the mission origin: MAVLink defines it as MSL,
and the two differ by the geoid undulation at the site (tens of metres in places), which this
bridge does not model (no geoid grid ships with it). A GCS showing "AMSL" shows that height.
"""

from __future__ import annotations

import math
import struct

import numpy as np
from pymavlink.dialects.v20 import common as mav

from pipeline.geodesy import enu_to_wgs84

__all__ = [
    "CAPABILITIES",
    "COMPONENT",
    "GPS_FIX",
    "MODE_MAP",
    "MissionCurrent",
    "attitude",
    "autopilot_version",
    "gps_raw",
    "heartbeat",
    "mission_current",
    "position",
    "sys_status",
]

COMPONENT = mav.MAV_COMP_ID_AUTOPILOT1
_BASE = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mav.MAV_MODE_FLAG_SAFETY_ARMED
_GUIDED = mav.MAV_MODE_FLAG_GUIDED_ENABLED | mav.MAV_MODE_FLAG_AUTO_ENABLED
#: mission mode -> (base_mode, custom_mode, system_status); custom_mode = the mode number
MODE_MAP = {
    "NOMINAL": (_BASE | _GUIDED, 0, mav.MAV_STATE_ACTIVE),
    "DEGRADED": (_BASE | _GUIDED, 1, mav.MAV_STATE_ACTIVE),
    "HANDOVER": (_BASE | _GUIDED, 2, mav.MAV_STATE_ACTIVE),
    "AVOID": (_BASE | mav.MAV_MODE_FLAG_GUIDED_ENABLED, 3, mav.MAV_STATE_ACTIVE),
    "SAFE_HOLD": (_BASE, 4, mav.MAV_STATE_CRITICAL),
}
GPS_FIX = {
    "nominal": mav.GPS_FIX_TYPE_3D_FIX,
    "degraded": mav.GPS_FIX_TYPE_2D_FIX,
    "lost": mav.GPS_FIX_TYPE_NO_FIX,
}
CAPABILITIES = (
    mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | mav.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
)
_GPS = mav.MAV_SYS_STATUS_SENSOR_GPS
_MISSION_CURRENT_EXT = struct.Struct("<HHBBIII")  # seq total state mode | mission fence rally


class MissionCurrent(mav.MAVLink_mission_current_message):
    """MISSION_CURRENT with MAVLink 2's extension fields mission_id, fence_id, rally_points_id
    (the wire message is the same id and CRC extra; extensions append to the payload)."""

    def __init__(self, seq, total, state, mode, mission_id, fence_id, rally_id) -> None:
        super().__init__(seq, total, state, mode)
        self._ext = (mission_id, fence_id, rally_id)

    def pack(self, mav_obj, force_mavlink1: bool = False) -> bytes:
        payload = _MISSION_CURRENT_EXT.pack(
            self.seq, self.total, self.mission_state, self.mission_mode, *self._ext
        )
        return self._pack(mav_obj, self.crc_extra, payload, force_mavlink1)


def heartbeat(m, uav):
    base, custom, status = MODE_MAP.get(uav["mode"], MODE_MAP["NOMINAL"])
    return m.heartbeat_encode(
        mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_GENERIC, base, custom, status
    )


def _latlon(origin, uav) -> tuple[float, float, float]:
    """WGS84 of the UAV entry, converted once per entry (position and GPS_RAW_INT share it)."""
    cached = uav.get("_wgs84")
    if cached is None:
        lon, lat, h = enu_to_wgs84(origin, np.array([[uav["x_m"], uav["y_m"], uav["z_m"]]]))[0]
        cached = uav["_wgs84"] = (float(lat), float(lon), float(h))
    return cached


def position(m, origin, uav, t_s: float):
    lat, lon, h = _latlon(origin, uav)
    hdg = round(uav["heading_deg"] * 100) % 36000
    return m.global_position_int_encode(
        _boot_ms(t_s), round(lat * 1e7), round(lon * 1e7), round(h * 1000),
        round(uav["z_m"] * 1000), round(uav["vy_mps"] * 100), round(uav["vx_mps"] * 100),
        round(-uav["vz_mps"] * 100), hdg,
    )  # fmt: skip


def attitude(m, uav, t_s: float):
    yaw = math.radians(uav["heading_deg"])
    yaw = (yaw + math.pi) % (2 * math.pi) - math.pi
    return m.attitude_encode(_boot_ms(t_s), 0.0, 0.0, yaw, 0.0, 0.0, 0.0)


def sys_status(m, uav):
    gps_ok = uav["gnss"] == "nominal"
    return m.sys_status_encode(
        _GPS, _GPS, _GPS if gps_ok else 0, 0, 0xFFFF, -1, round(100 * uav["battery"]),
        0, 0, 0, 0, 0, 0,
    )  # fmt: skip


def gps_raw(m, origin, uav, t_s: float):
    """GPS_RAW_INT: no HDOP is known (``eph`` unknown); the navigation's 1-sigma goes in
    ``h_acc`` (mm) and the ellipsoidal height in ``alt_ellipsoid`` as well as ``alt``."""
    lat, lon, h = _latlon(origin, uav)
    h_acc_mm = min(2**32 - 1, round(uav["pos_sigma_m"] * 1000))
    cog = round(uav["course_deg"] * 100) % 36000
    return m.gps_raw_int_encode(
        round(t_s * 1e6), GPS_FIX[uav["gnss"]], round(lat * 1e7), round(lon * 1e7),
        round(h * 1000), 65535, 65535, round(uav["speed_mps"] * 100), cog, 255,
        round(h * 1000), h_acc_mm,
    )  # fmt: skip


def mission_current(fence_id: int):
    return MissionCurrent(0, 0, mav.MISSION_STATE_NO_MISSION, 0, 0, fence_id, 0)


def autopilot_version(m, sysid: int):
    return m.autopilot_version_encode(
        CAPABILITIES, 0, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, sysid
    )


def _boot_ms(t_s: float) -> int:
    return max(0, round(t_s * 1000)) % (1 << 32)
