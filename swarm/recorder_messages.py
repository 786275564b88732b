"""The recording's Foxglove messages, built from what a mission already has (sans-I/O).

Pure functions: a truth record, a decoded guidance or a ring of ENU points in, protobuf
messages of Foxglove's well-known schemas (``foxglove_schemas_protobuf``) out. Nothing here
writes a file or reads a clock; ``swarm.recorder`` writes what these return.

Frames: agents fly in the local ENU frame ``enu`` (x east, y north, z up, metres, yaw
counter-clockwise from east); each agent's body frame is ``agent<i>``. WGS84 comes from the
mission origin through the project's one geodesy library (``pipeline.geodesy``).
"""

from __future__ import annotations

import json
import math

import numpy as np
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.GeoJSON_pb2 import GeoJSON
from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive
from foxglove_schemas_protobuf.LocationFix_pb2 import LocationFix
from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.Point3_pb2 import Point3
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame
from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from foxglove_schemas_protobuf.Vector3_pb2 import Vector3
from google.protobuf.timestamp_pb2 import Timestamp

from ground.recording import ENU_FRAME
from pipeline.geodesy import GeoOrigin, enu_to_wgs84
from swarm.status import formation_error_m

__all__ = [
    "FIGURES_SCHEMA",
    "agent_frame",
    "agent_messages",
    "event_log",
    "figures_json",
    "fix_row",
    "location_fixes",
    "perimeter_geojson",
    "perimeter_scene",
    "stamp",
    "transforms",
]

#: Events logged as warnings (faults, on purpose or not); the rest are INFO.
_WARNING_KINDS = frozenset(
    {"killed", "exited", "crashed", "sigstop", "router_killed", "follower_killed", "partition"}
)


def agent_frame(agent_id: int) -> str:
    return f"agent{int(agent_id)}"


def stamp(ns: int) -> Timestamp:
    seconds, nanos = divmod(int(ns), 1_000_000_000)
    return Timestamp(seconds=seconds, nanos=nanos)


def _yaw_quaternion(yaw_rad: float) -> Quaternion:
    return Quaternion(x=0.0, y=0.0, z=math.sin(yaw_rad / 2.0), w=math.cos(yaw_rad / 2.0))


def location_fixes(origin: GeoOrigin, rows: list[tuple]) -> list[tuple[int, LocationFix]]:
    """``(ns, LocationFix)`` for ``rows`` of ``(ns, agent id, x, y, z, sigma_m or None)``, the
    true positions converted to WGS84 in one vectorised call (the recorder batches them)."""
    if not rows:
        return []
    enu = np.array([r[2:5] for r in rows], dtype=np.float64)
    llh = enu_to_wgs84(origin, enu)
    out = []
    for (ns, agent, _, _, _, sigma), (lon, lat, h) in zip(rows, llh.tolist(), strict=True):
        var = float(sigma) ** 2 if sigma is not None else 0.0
        fix = LocationFix(
            timestamp=stamp(ns),
            frame_id=agent_frame(agent),
            latitude=lat,
            longitude=lon,
            altitude=h,
            position_covariance=[var, 0.0, 0.0, 0.0, var, 0.0, 0.0, 0.0, var],
            # DIAGONAL_KNOWN (2) when the nav filter gave a sigma, else UNKNOWN (0)
            position_covariance_type=2 if sigma is not None else 0,
        )
        out.append((ns, fix))
    return out


def fix_row(rec: dict, ns: int) -> tuple:
    """What :func:`location_fixes` needs of one truth record."""
    return (ns, int(rec["id"]), float(rec["x"]), float(rec["y"]), float(rec["z"]),
            rec.get("pos_sigma_m"))  # fmt: skip


def agent_messages(rec: dict, ns: int) -> tuple[PoseInFrame, FrameTransform]:
    """``(PoseInFrame, FrameTransform)`` of one truth record (its true pose, in ENU)."""
    x, y, z, yaw = float(rec["x"]), float(rec["y"]), float(rec["z"]), float(rec.get("yaw", 0.0))
    ts = stamp(ns)
    q = _yaw_quaternion(yaw)
    pose = PoseInFrame(
        timestamp=ts,
        frame_id=ENU_FRAME,
        pose=Pose(position=Vector3(x=x, y=y, z=z), orientation=q),
    )
    tf = FrameTransform(
        timestamp=ts,
        parent_frame_id=ENU_FRAME,
        child_frame_id=agent_frame(rec["id"]),
        translation=Vector3(x=x, y=y, z=z),
        rotation=q,
    )
    return pose, tf


def transforms(items: list[FrameTransform]) -> FrameTransforms:
    return FrameTransforms(transforms=items)


_NUMBER = {"type": ["number", "null"]}
_TEXT = {"type": ["string", "null"]}
#: The figures' JSON Schema: Foxglove's Plot panel offers its numeric fields by name.
FIGURES_SCHEMA = json.dumps(
    {
        "type": "object",
        "properties": {
            **{k: _NUMBER for k in ("t_s", "formation_error_m", "guidance_age_s", "loop_ms")},
            **{k: _NUMBER for k in ("nav_err_m", "health", "battery")},
            "role": _TEXT,
            "mode": _TEXT,
        },
    },
    separators=(",", ":"),
).encode()


def figures_json(rec: dict) -> bytes:
    """The plottable figures of one truth record: formation error (to its formation target),
    guidance age, the leader's loop time (worst of the record's frames), nav error."""
    form = formation_error_m(rec)  # the status line's figure, the one implementation
    loops = rec.get("loop_ms") or []
    age = rec.get("guidance_age_s")
    out = {
        "t_s": rec.get("t_s"),
        "formation_error_m": None if form is None else round(form, 3),
        "guidance_age_s": None if age is None else round(age, 3),
        "loop_ms": round(max(loops), 3) if loops else None,
        "nav_err_m": round(float(rec.get("nav_err_m", 0.0)), 3),
        "health": rec.get("health"),
        "battery": rec.get("battery"),
        "role": rec.get("role"),
        "mode": rec.get("mode"),
    }
    return json.dumps(out, separators=(",", ":")).encode()


def perimeter_geojson(
    rings_m: list, closed: list[bool], origin: GeoOrigin, properties: dict
) -> GeoJSON:
    """A FeatureCollection in WGS84 (RFC 7946 lon, lat): one LineString or Polygon a ring."""
    features = []
    for ring, is_closed in zip(rings_m, closed, strict=True):
        pts = np.asarray(ring, dtype=np.float64).reshape(-1, 2)
        if len(pts) < 2:
            continue
        ll = enu_to_wgs84(origin, pts)[:, :2].round(7).tolist()
        if is_closed and len(ll) >= 3:
            geom = {"type": "Polygon", "coordinates": [[*ll, ll[0]]]}
        else:
            geom = {"type": "LineString", "coordinates": ll}
        features.append({"type": "Feature", "geometry": geom, "properties": properties})
    fc = {"type": "FeatureCollection", "features": features}
    return GeoJSON(geojson=json.dumps(fc, separators=(",", ":")))


def perimeter_scene(
    rings_m: list, closed: list[bool], ns: int, entity_id: str, rgba: tuple, z_m: float = 0.0
) -> SceneUpdate:
    """One SceneEntity in ``enu`` whose line strips are the rings (closed ones looped)."""
    lines = []
    for ring, is_closed in zip(rings_m, closed, strict=True):
        pts = np.asarray(ring, dtype=np.float64).reshape(-1, 2)
        if len(pts) < 2:
            continue
        lines.append(
            LinePrimitive(
                type=LinePrimitive.LINE_LOOP if is_closed else LinePrimitive.LINE_STRIP,
                pose=Pose(position=Vector3(), orientation=Quaternion(w=1.0)),
                thickness=2.0,
                scale_invariant=True,
                points=[Point3(x=float(px), y=float(py), z=z_m) for px, py in pts],
                color=Color(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3]),
            )
        )
    entity = SceneEntity(
        timestamp=stamp(ns), frame_id=ENU_FRAME, id=entity_id, frame_locked=False, lines=lines
    )
    return SceneUpdate(entities=[entity])


def event_log(event: dict, ns: int) -> Log:
    """A mission event as a Foxglove log line: ``agent 2: mode NOMINAL -> AVOID``."""
    kind = str(event.get("kind", "event"))
    who = event.get("agent")
    rest = {k: v for k, v in event.items() if k not in ("t_s", "agent", "kind")}
    detail = ""
    if "old" in rest and "new" in rest:
        detail = f"{rest.pop('old')} -> {rest.pop('new')}"
    extra = " ".join(f"{k}={v}" for k, v in rest.items())
    text = " ".join(p for p in (kind, detail, extra) if p)
    return Log(
        timestamp=stamp(ns),
        level=Log.WARNING if kind in _WARNING_KINDS else Log.INFO,
        message=text if who is None else f"agent {who}: {text}",
        name="emberline" if who is None else agent_frame(who),
    )
