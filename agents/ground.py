"""Ground-station bridge: the latest perimeter from the swarm's guidance as GeoJSON in WGS84.

``emberline ground --connect ENDPOINT --swarm NAME --origin LAT,LON,ALT --out FILE.geojson``
subscribes to ``guidance``, decodes it with the codec, keeps the newest guidance of the
highest leadership term (within a term: the newest timestamp, then sequence number, both
compared modulo their wrap, so a reordered or duplicated older message never replaces a newer
one), and rewrites FILE atomically whenever it changes. Agents work in
a local ENU frame in metres; this is the one place that converts to WGS84, from the
mission origin, with the exact ENU → ECEF → geodetic transform (no flat-earth shortcut).
"""

from __future__ import annotations

import json
import math
import os
import signal
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from pipeline.geodesy import GeoOrigin
from pipeline.geodesy import enu_to_wgs84 as enu_points_to_wgs84

__all__ = [
    "GroundError",
    "GuidanceTracker",
    "Origin",
    "enu_to_wgs84",
    "guidance_to_geojson",
    "is_newer_guidance",
    "parse_origin",
    "run_ground",
    "wgs84_to_enu",
]

# WGS84 ellipsoid.
_A_M = 6378137.0
_F = 1.0 / 298.257223563
_E2 = _F * (2.0 - _F)
#: Id the bridge uses on the bus (it never publishes radio keys).
GROUND_ID = 254


class GroundError(ValueError):
    """Bad ground-station input (the message names it)."""


@dataclass(frozen=True)
class Origin:
    """The mission's ENU origin: WGS84 latitude/longitude (degrees) and ellipsoidal height (m)."""

    lat_deg: float
    lon_deg: float
    alt_m: float = 0.0


def parse_origin(text: str) -> Origin:
    """``"LAT,LON[,ALT]"`` → :class:`Origin`; GroundError names the bad part."""
    parts = [p.strip() for p in text.split(",")]
    if len(parts) not in (2, 3):
        raise GroundError(f"--origin must be LAT,LON,ALT, got {text!r}")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise GroundError(f"--origin must be three numbers LAT,LON,ALT, got {text!r}") from None
    lat, lon = values[0], values[1]
    alt = values[2] if len(values) == 3 else 0.0
    if not -90.0 <= lat <= 90.0:
        raise GroundError(f"--origin latitude {lat} is outside [-90, 90]")
    if not -180.0 <= lon <= 180.0:
        raise GroundError(f"--origin longitude {lon} is outside [-180, 180]")
    if not math.isfinite(alt):
        raise GroundError(f"--origin altitude {alt} is not finite")
    return Origin(lat, lon, alt)


def _geodetic_to_ecef(lat_rad: float, lon_rad: float, h_m: float) -> tuple[float, float, float]:
    n = _A_M / math.sqrt(1.0 - _E2 * math.sin(lat_rad) ** 2)
    x = (n + h_m) * math.cos(lat_rad) * math.cos(lon_rad)
    y = (n + h_m) * math.cos(lat_rad) * math.sin(lon_rad)
    z = (n * (1.0 - _E2) + h_m) * math.sin(lat_rad)
    return x, y, z


def enu_to_wgs84(e_m: float, n_m: float, u_m: float, origin: Origin) -> tuple[float, float, float]:
    """Local ENU metres about ``origin`` → (latitude deg, longitude deg, ellipsoidal height m).

    Exact for any offset (the ECEF route of :func:`pipeline.geodesy.enu_to_wgs84`).
    """
    geo = GeoOrigin(origin.lat_deg, origin.lon_deg, origin.alt_m)
    lon, lat, h = enu_points_to_wgs84(geo, [[e_m, n_m, u_m]])[0]
    return float(lat), float(lon), float(h)


def wgs84_to_enu(
    lat_deg: float, lon_deg: float, h_m: float, origin: Origin
) -> tuple[float, float, float]:
    """The inverse of :func:`enu_to_wgs84` (for tests and tools)."""
    lat0, lon0 = math.radians(origin.lat_deg), math.radians(origin.lon_deg)
    x0, y0, z0 = _geodetic_to_ecef(lat0, lon0, origin.alt_m)
    x, y, z = _geodetic_to_ecef(math.radians(lat_deg), math.radians(lon_deg), h_m)
    dx, dy, dz = x - x0, y - y0, z - z0
    sl, cl = math.sin(lat0), math.cos(lat0)
    so, co = math.sin(lon0), math.cos(lon0)
    e = -so * dx + co * dy
    n = -sl * co * dx - sl * so * dy + cl * dz
    u = cl * co * dx + cl * so * dy + sl * dz
    return e, n, u


def _lonlat(x_m: float, y_m: float, origin: Origin) -> list[float]:
    lat, lon, _ = enu_to_wgs84(x_m, y_m, 0.0, origin)
    return [round(lon, 8), round(lat, 8)]  # GeoJSON order; 1e-8 deg ~ 1 mm


def guidance_to_geojson(guidance, origin: Origin) -> dict:
    """A GeoJSON FeatureCollection of one ``codec.Guidance``: its polylines (closed ones as
    Polygons on the ground plane) and the leader's position as a Point."""
    props = {
        "sender": guidance.sender,
        "term": guidance.term,
        "seq": guidance.seq,
        "ts_ms": guidance.ts_ms,
        "eps_m": guidance.eps_m,
        "gsd_m": guidance.gsd_m,
    }
    features = []
    for k, line in enumerate(guidance.polylines):
        coords = [_lonlat(x, y, origin) for x, y in line.points]
        if not coords:
            continue
        if len(coords) == 1:
            # a LineString needs two positions: a perimeter shrunk to one vertex is a Point
            geometry = {"type": "Point", "coordinates": coords[0]}
        elif line.closed and len(coords) >= 3:
            geometry = {"type": "Polygon", "coordinates": [[*coords, coords[0]]]}
        else:
            geometry = {"type": "LineString", "coordinates": coords}
        features.append(
            {
                "type": "Feature",
                "geometry": geometry,
                "properties": {**props, "index": k, "kind": "perimeter"},
            }
        )
    pose = guidance.pose
    lat, lon, h = enu_to_wgs84(pose.x_m, pose.y_m, pose.z_m, origin)
    features.append(
        {
            "type": "Feature",
            "geometry": {
                "type": "Point",
                "coordinates": [round(lon, 8), round(lat, 8), round(h, 2)],
            },
            "properties": {
                **props,
                "kind": "leader",
                "yaw_rad": pose.yaw_rad,
                "v_mps": guidance.v_mps,
            },
        }
    )
    return {"type": "FeatureCollection", "features": features}


def is_newer_guidance(msg, best) -> bool:
    """True when guidance ``msg`` should replace ``best`` (the one shown now, or None).

    A higher leadership term wins, a lower one never does; within a term the later ``ts_ms``
    wins, then the later ``seq`` (uint32 / uint16 serial arithmetic, so the wraps are handled).
    The same (term, ts_ms, seq) again is a duplicate: not newer.
    """
    from agents.replay import seq_delta, ts_delta_ms

    if best is None or msg.term > best.term:
        return True
    if msg.term < best.term:
        return False  # a stale leader's guidance
    d_ts = ts_delta_ms(msg.ts_ms, best.ts_ms)
    if d_ts != 0:
        return d_ts > 0
    return seq_delta(msg.seq, best.seq) > 0


class GuidanceTracker:
    """Sans-I/O core of the bridge: guidance payloads in, the GeoJSON to write (or None) out.

    Parameters
    ----------
    origin : Origin
        The mission's ENU origin.
    key : codec key or None
        The swarm's authentication key (as for ``codec.decode``); a frame that fails it, or any
        undecodable payload, is counted as malformed.

    Attributes
    ----------
    counts : dict
        ``guidance`` (decoded), ``malformed``, ``written`` (newer guidance turned into GeoJSON).
    best : codec.Guidance or None
        The guidance shown now.
    """

    def __init__(self, origin: Origin, key=None) -> None:
        self.origin = origin
        self.key = key
        self.best = None
        self.counts = {"guidance": 0, "malformed": 0, "written": 0}

    def offer(self, payload: bytes) -> dict | None:
        """One received ``guidance`` payload; the FeatureCollection to write when it is newer."""
        import codec

        try:
            msg = codec.decode(payload, key=self.key)
        except codec.DecodeError:
            self.counts["malformed"] += 1
            return None
        if not isinstance(msg, codec.Guidance):
            self.counts["malformed"] += 1
            return None
        self.counts["guidance"] += 1
        if not is_newer_guidance(msg, self.best):
            return None
        self.best = msg
        self.counts["written"] += 1
        return guidance_to_geojson(msg, self.origin)


def _write_atomic(path: Path, obj: dict) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(obj) + "\n")
    os.replace(tmp, path)


def run_ground(
    *,
    connect: Sequence[str],
    swarm: str,
    origin: Origin,
    out_path: str,
    duration_s: float | None = None,
    parent_pid: int | None = None,
    stop: threading.Event | None = None,
    key=None,
) -> int:
    """Bridge until SIGTERM/SIGINT (or ``duration_s``); returns the exit code.

    ``key`` is the swarm's authentication key (None: frames are not authenticated).
    """
    from agents.bus_zenoh import ZenohBus

    stop = stop or threading.Event()
    if threading.current_thread() is threading.main_thread():
        for signum in (signal.SIGTERM, signal.SIGINT):
            signal.signal(signum, lambda *_: stop.set())
    path = Path(out_path)
    bus = ZenohBus(
        GROUND_ID,
        swarm,
        connect=connect,
        mode="client",
        subscriptions=("guidance",),
        liveliness=False,
    )
    tracker = GuidanceTracker(origin, key)
    t0 = time.monotonic()
    try:
        while not stop.is_set():
            if duration_s is not None and time.monotonic() - t0 >= duration_s:
                break
            if parent_pid is not None and os.getppid() != parent_pid:
                break
            bus.wait(0.5)
            for _key, _sender, payload in bus.receive(time.monotonic() - t0):
                geojson = tracker.offer(payload)
                if geojson is not None:
                    _write_atomic(path, geojson)
    finally:
        bus.close()
    counts = tracker.counts
    print(
        f"emberline ground: {counts['guidance']} guidance, {counts['malformed']} malformed, "
        f"{counts['written']} written to {path}",
        file=sys.stderr,
    )
    return 0
