"""The picture as Cursor on Target for TAK (ATAK, WinTAK, iTAK): XML events, built with the
standard library (``xml.etree``).

* Each UAV is a friendly rotary-wing UAV, ``a-f-A-M-H-Q``, ``how="m-g"`` (machine, GPS), with a
  uid stable per swarm and agent (``emberline.<swarm>.uav.<id>``), its point (lat, lon, hae;
  ``ce`` the 95 % circular error from the beacon's 1-sigma, 2.45 sigma), ``<track course
  speed>`` (degrees from north, m/s), ``<contact callsign>``, remarks with role, mode and
  guidance age, and a stale time of a few beacon periods.
* Each fire-map polygon (and the leader's current view) is a drawing shape, ``u-d-f``, closed,
  of at most ``MAX_SHAPE_VERTICES`` vertices (one event a datagram),
  with ``<link point>`` vertices, a stroke colour and weight and a fill TAK draws, and remarks
  with the observation time and the perception's confidence.

Colours are TAK's signed 32-bit ARGB integers.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from datetime import UTC, datetime, timedelta

import numpy as np

from ground.fence import decimate_ring
from ground.picture import TeamPicture
from pipeline.geodesy import GeoOrigin, enu_to_wgs84

__all__ = ["SHAPE_TYPE", "UAV_TYPE", "argb", "picture_events"]

UAV_TYPE = "a-f-A-M-H-Q"
SHAPE_TYPE = "u-d-f"
#: ce = this many 1-sigma: the 95 % circle of a 2-D normal error
CE95_PER_SIGMA = 2.4477
_NO_ERROR = "9999999.0"


def argb(a: int, r: int, g: int, b: int) -> int:
    """TAK's colour: ARGB packed in a signed 32-bit integer."""
    v = (a << 24) | (r << 16) | (g << 8) | b
    return v - (1 << 32) if v >= 1 << 31 else v


FIRE_STROKE = argb(255, 255, 40, 20)
FIRE_FILL = argb(90, 255, 60, 20)
VIEW_STROKE = argb(255, 255, 165, 0)
VIEW_FILL = argb(40, 255, 165, 0)


def _time(t: datetime) -> str:
    return t.strftime("%Y-%m-%dT%H:%M:%S.%f")[:-3] + "Z"


def _event(uid: str, kind: str, how: str, now: datetime, stale_s: float) -> ET.Element:
    return ET.Element(
        "event",
        version="2.0",
        uid=uid,
        type=kind,
        how=how,
        time=_time(now),
        start=_time(now),
        stale=_time(now + timedelta(seconds=stale_s)),
    )


def _shape(uid, name, ring_lonlat, stroke, fill, remarks, now, stale_s) -> ET.Element:
    ev = _event(uid, SHAPE_TYPE, "h-e", now, stale_s)
    c = np.mean(np.asarray(ring_lonlat)[:-1], axis=0)
    ET.SubElement(ev, "point", lat=f"{c[1]:.7f}", lon=f"{c[0]:.7f}", hae="0.0",
                  ce=_NO_ERROR, le=_NO_ERROR)  # fmt: skip
    detail = ET.SubElement(ev, "detail")
    for lon, lat in ring_lonlat:
        ET.SubElement(detail, "link", point=f"{lat:.7f},{lon:.7f}")
    ET.SubElement(detail, "strokeColor", value=str(stroke))
    ET.SubElement(detail, "strokeWeight", value="3.0")
    ET.SubElement(detail, "fillColor", value=str(fill))
    ET.SubElement(detail, "contact", callsign=name)
    ET.SubElement(detail, "remarks").text = remarks
    ET.SubElement(detail, "labels_on", value="false")
    return ev


#: most vertices of a CoT shape: 256 links are about 10 kB, one UDP datagram well under the
#: 64 kB limit (a ragged perimeter simplified only to the map's cell would not be)
MAX_SHAPE_VERTICES = 256


def _ring_lonlat(origin: GeoOrigin, ring) -> list[tuple[float, float]]:
    ring = np.asarray(ring, dtype=np.float64).reshape(-1, 2)
    if len(ring) > MAX_SHAPE_VERTICES:
        simple = decimate_ring(ring, MAX_SHAPE_VERTICES)
        step = -(-len(ring) // MAX_SHAPE_VERTICES)
        ring = simple if simple is not None else ring[::step]  # a shape TAK can still draw
    ll = enu_to_wgs84(origin, ring)[:, :2]
    pts = [(float(lon), float(lat)) for lon, lat in ll]
    return [*pts, pts[0]]  # closed: the first vertex again


def picture_events(
    picture: TeamPicture,
    origin: GeoOrigin,
    now_s: float,
    *,
    swarm: str = "emberline",
    epoch_unix_s: float | None = None,
    beacon_period_s: float = 0.2,
) -> list[bytes]:
    """The picture as CoT events (UTF-8 XML, one per UAV and per shape)."""
    wall = (
        datetime.now(UTC)
        if epoch_unix_s is None
        else datetime.fromtimestamp(epoch_unix_s + now_s, UTC)
    )
    stale_uav_s = max(5.0, 5 * beacon_period_s)
    out = []
    snap = picture.snapshot(now_s)
    age = snap["guidance_age_s"]
    for uav in snap["uavs"]:
        lon, lat, hae = enu_to_wgs84(origin, np.array([[uav["x_m"], uav["y_m"], uav["z_m"]]]))[0]
        ev = _event(f"emberline.{swarm}.uav.{uav['id']}", UAV_TYPE, "m-g", wall, stale_uav_s)
        ce = CE95_PER_SIGMA * float(uav["pos_sigma_m"])
        ET.SubElement(ev, "point", lat=f"{lat:.7f}", lon=f"{lon:.7f}", hae=f"{hae:.2f}",
                      ce=f"{ce:.1f}", le=_NO_ERROR)  # fmt: skip
        detail = ET.SubElement(ev, "detail")
        ET.SubElement(detail, "track", course=f"{uav['course_deg']:.1f}",
                      speed=f"{uav['speed_mps']:.2f}")  # fmt: skip
        ET.SubElement(detail, "contact", callsign=f"EMBER-{uav['id']}")
        remarks = (
            f"role {uav['role']}, mode {uav['mode']}, GNSS {uav['gnss']}, battery "
            f"{100 * uav['battery']:.0f} %, guidance age "
            + ("none" if age is None else f"{age:.1f} s")
        )
        ET.SubElement(detail, "remarks").text = remarks
        out.append(ET.tostring(ev, encoding="utf-8"))
    fm = picture.firemap
    g = picture.guidance
    conf = "" if g is None or g.confidence is None else f", confidence {g.confidence:.2f}"
    newest = float(np.nanmax(fm.seen_s)) if fm.views and fm.seen_s.size else None
    for k, (outer, _holes) in enumerate(fm.polygons()):
        seen = "" if newest is None else f"observed {now_s - newest:.0f} s ago"
        ring = _ring_lonlat(origin, outer)
        shape = _shape(
            f"emberline.{swarm}.fire.{k}", f"Fire {k + 1}", ring, FIRE_STROKE, FIRE_FILL,
            f"fire map: {seen}{conf}", wall, 60.0,
        )  # fmt: skip
        out.append(ET.tostring(shape, encoding="utf-8"))
    if g is not None:
        for k, line in enumerate(p for p in g.polylines if p.closed and len(p.points) >= 3):
            remarks = f"leader {g.sender} view, term {g.term}, seq {g.seq}, age {age:.1f} s{conf}"
            ring = _ring_lonlat(origin, line.points)
            shape = _shape(
                f"emberline.{swarm}.view.{k}", f"Leader view {k + 1}", ring, VIEW_STROKE,
                VIEW_FILL, remarks, wall, 10.0,
            )  # fmt: skip
            out.append(ET.tostring(shape, encoding="utf-8"))
    return out
