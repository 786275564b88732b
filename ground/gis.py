"""The picture for GIS: GeoJSON (RFC 7946) and KML, written atomically.

Features (GeoJSON; the same content as KML placemarks):

* ``fire_map`` — the burned area observed so far (``ground.firemap``) as a Polygon or
  MultiPolygon, exterior rings counter-clockwise, holes clockwise, with properties in the
  NIFC/WFIGS spirit: ``incident_name``, ``poly_DateCurrent`` (UTC ISO 8601 of the newest view),
  ``map_method``, ``GISAcres`` and ``area_ha`` (geodesic, WGS84), ``source``, ``leader_id``,
  ``term``, ``confidence``;
* ``perimeter`` — its boundary cut into stretches, each a LineString with ``status`` (fresh,
  stale, unseen) and ``age_s``;
* ``leader_view`` and ``footprint`` — the leader's current picture, its own layer;
* ``uav`` (Point) and ``uav_track`` (LineString) per UAV, with role, mode, heading in degrees
  from north, speed, altitude, battery, GNSS.

Coordinates are WGS84 longitude, latitude (and ellipsoidal height for points), 7 decimals
(about 1 cm), converted from ENU through ``pipeline.geodesy``.
"""

from __future__ import annotations

import json
import os
import xml.etree.ElementTree as ET
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
from pyproj import Geod

from ground.picture import TeamPicture
from pipeline.geodesy import GeoOrigin, enu_to_wgs84

__all__ = [
    "ACRES_PER_M2",
    "geodesic_area_m2",
    "geojson_text",
    "picture_geojson",
    "picture_kml",
    "write_atomic",
]

ACRES_PER_M2 = 1.0 / 4046.8564224
_GEOD = Geod(ellps="WGS84")
_DECIMALS = 7
_KML_NS = "http://www.opengis.net/kml/2.2"


def _lonlat(origin: GeoOrigin, pts) -> list[list[float]]:
    arr = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
    if not len(arr):
        return []
    return np.round(enu_to_wgs84(origin, arr)[:, :2], _DECIMALS).tolist()


def _closed(ring: list[list[float]]) -> list[list[float]]:
    return ring if ring and ring[0] == ring[-1] else [*ring, ring[0]]


def geodesic_area_m2(rings_lonlat: list[list[list[float]]]) -> float:
    """Area on the WGS84 ellipsoid of a polygon (exterior ring then holes, lon/lat)."""
    total = 0.0
    for k, ring in enumerate(rings_lonlat):
        lon, lat = zip(*ring, strict=True)
        area, _ = _GEOD.polygon_area_perimeter(lon, lat)
        total += abs(area) if k == 0 else -abs(area)
    return total


def _iso(epoch_unix_s: float | None, t_s: float | None) -> str | None:
    if epoch_unix_s is None or t_s is None or not np.isfinite(t_s):
        return None
    return datetime.fromtimestamp(epoch_unix_s + t_s, UTC).isoformat(timespec="seconds")


def _feature(geometry: dict, **props) -> dict:
    return {"type": "Feature", "geometry": geometry, "properties": props}


def picture_geojson(
    picture: TeamPicture,
    origin: GeoOrigin,
    now_s: float,
    *,
    incident: str = "Emberline incident",
    epoch_unix_s: float | None = None,
) -> dict:
    """The picture as one GeoJSON FeatureCollection (see the module doc)."""
    features = []
    g = picture.guidance
    fm = picture.firemap
    polys = []
    for outer, holes in fm.polygons():
        polys.append([_closed(_lonlat(origin, r)) for r in (outer, *holes)])
    newest_view = float(np.nanmax(fm.seen_s)) if fm.views and fm.seen_s.size else None
    if polys:
        area_m2 = sum(geodesic_area_m2(p) for p in polys)
        geometry = (
            {"type": "Polygon", "coordinates": polys[0]}
            if len(polys) == 1
            else {"type": "MultiPolygon", "coordinates": polys}
        )
        features.append(
            _feature(
                geometry,
                kind="fire_map",
                incident_name=incident,
                poly_DateCurrent=_iso(epoch_unix_s, newest_view),
                map_method="Infrared Image",
                GISAcres=round(area_m2 * ACRES_PER_M2, 3),
                area_ha=round(area_m2 / 1e4, 4),
                source="emberline UAV team",
                leader_id=None if g is None else g.sender,
                term=None if g is None else int(g.term),
                confidence=None if g is None or g.confidence is None else round(g.confidence, 3),
                views=fm.views,
            )
        )
    for s in fm.stretches(now_s):
        coords = _lonlat(origin, s.points_m)
        if len(coords) >= 2:
            age = None if not np.isfinite(s.seen_s) else round(now_s - s.seen_s, 1)
            features.append(
                _feature(
                    {"type": "LineString", "coordinates": coords},
                    kind="perimeter",
                    status=s.status,
                    age_s=age,
                    observed=_iso(epoch_unix_s, s.seen_s),
                )
            )
    if g is not None:
        age = picture.guidance_age_s(now_s)
        common = {"leader_id": g.sender, "term": int(g.term), "seq": int(g.seq)}
        common["age_s"] = None if age is None else round(age, 2)
        for k, line in enumerate(g.polylines):
            coords = _lonlat(origin, line.points)
            if len(coords) == 1:
                geometry = {"type": "Point", "coordinates": coords[0]}
            elif line.closed and len(coords) >= 3:
                geometry = {"type": "Polygon", "coordinates": [_wound_lonlat(_closed(coords))]}
            else:
                geometry = {"type": "LineString", "coordinates": coords}
            features.append(_feature(geometry, kind="leader_view", index=k, **common))
        if g.footprint:
            ring = _wound_lonlat(_closed(_lonlat(origin, g.footprint)))
            features.append(
                _feature({"type": "Polygon", "coordinates": [ring]}, kind="footprint", **common)
            )
    snap = picture.snapshot(now_s)
    for uav in snap["uavs"]:
        lon, lat, h = enu_to_wgs84(origin, np.array([[uav["x_m"], uav["y_m"], uav["z_m"]]]))[0]
        props = {k: uav[k] for k in ("id", "role", "mode", "gnss", "heading_deg", "course_deg")}
        props |= {"speed_mps": uav["speed_mps"], "alt_m": uav["z_m"], "battery": uav["battery"]}
        props |= {"beacon_age_s": uav["beacon_age_s"], "callsign": f"EMBER-{uav['id']}"}
        point = [round(float(lon), _DECIMALS), round(float(lat), _DECIMALS), round(float(h), 2)]
        features.append(_feature({"type": "Point", "coordinates": point}, kind="uav", **props))
        trail = _lonlat(origin, uav["trail"])
        if len(trail) >= 2:
            features.append(
                _feature(
                    {"type": "LineString", "coordinates": trail}, kind="uav_track", id=uav["id"]
                )
            )
    return {"type": "FeatureCollection", "features": features}


def _wound_lonlat(ring: list[list[float]]) -> list[list[float]]:
    """A closed lon/lat ring made counter-clockwise (RFC 7946 exterior)."""
    a = np.asarray(ring)
    area2 = float(np.dot(a[:-1, 0], a[1:, 1]) - np.dot(a[1:, 0], a[:-1, 1]))
    return ring if area2 >= 0 else ring[::-1]


# -- KML ------------------------------------------------------------------------------------------


def _kml_coords(coords) -> str:
    return " ".join(
        ",".join(f"{v:.{_DECIMALS}f}" if i < 2 else f"{v:.2f}" for i, v in enumerate(c))
        for c in coords
    )


def picture_kml(geojson: dict, *, name: str = "Emberline") -> str:
    """The same features as KML 2.2 for Google Earth (styles: fire red, stale perimeter
    grey, unseen dashed-orange, UAVs as icons with their heading)."""
    ET.register_namespace("", _KML_NS)
    kml = ET.Element(f"{{{_KML_NS}}}kml")
    doc = ET.SubElement(kml, "Document")
    ET.SubElement(doc, "name").text = name
    styles = {
        "fire_map": ("7f1e3cff", "ff1e3cff", 2),
        "fresh": ("00000000", "ff0030ff", 4),
        "stale": ("00000000", "ff909090", 3),
        "unseen": ("00000000", "ff00a5ff", 2),
        "leader_view": ("4000a5ff", "ff00a5ff", 2),
        "footprint": ("00000000", "80ffffff", 1),
        "uav_track": ("00000000", "ffffff00", 2),
    }
    for sid, (fill, line, width) in styles.items():
        st = ET.SubElement(doc, "Style", id=sid)
        ls = ET.SubElement(st, "LineStyle")
        ET.SubElement(ls, "color").text = line
        ET.SubElement(ls, "width").text = str(width)
        ps = ET.SubElement(st, "PolyStyle")
        ET.SubElement(ps, "color").text = fill
    folders: dict[str, ET.Element] = {}
    for f in geojson["features"]:
        props = f["properties"]
        kind = props["kind"]
        folder = folders.get(kind)
        if folder is None:
            folder = folders[kind] = ET.SubElement(doc, "Folder")
            ET.SubElement(folder, "name").text = kind.replace("_", " ")
        pm = ET.SubElement(folder, "Placemark")
        ET.SubElement(pm, "name").text = _kml_name(props)
        style = props.get("status", kind)
        if style in styles:
            ET.SubElement(pm, "styleUrl").text = f"#{style}"
        ext = ET.SubElement(pm, "ExtendedData")
        for k, v in props.items():
            data = ET.SubElement(ext, "Data", name=k)
            ET.SubElement(data, "value").text = "" if v is None else str(v)
        _kml_geometry(pm, f["geometry"], props)
    ET.indent(kml)
    return ET.tostring(kml, encoding="unicode", xml_declaration=True) + "\n"


def _kml_name(props: dict) -> str:
    kind = props["kind"]
    if kind == "uav":
        return f"{props['callsign']} {props['role']} {props['mode']}"
    if kind == "fire_map":
        return f"{props['incident_name']}: {props['GISAcres']} acres"
    if kind == "perimeter":
        return f"perimeter ({props['status']})"
    return kind.replace("_", " ")


def _kml_geometry(pm: ET.Element, geometry: dict, props: dict) -> None:
    kind = geometry["type"]
    if kind == "Point":
        if props.get("kind") == "uav":
            st = ET.SubElement(pm, "Style")
            icon = ET.SubElement(st, "IconStyle")
            ET.SubElement(icon, "heading").text = str(props.get("heading_deg", 0.0))
        pt = ET.SubElement(pm, "Point")
        # KML's "absolute" is MSL; the ENU up of the mission (height above the origin's
        # ground, on a flat world) is what "relativeToGround" means
        ET.SubElement(pt, "altitudeMode").text = "relativeToGround"
        lon, lat = geometry["coordinates"][:2]
        agl = props.get("alt_m", 0.0) if props.get("kind") == "uav" else 0.0
        ET.SubElement(pt, "coordinates").text = _kml_coords([[lon, lat, agl]])
    elif kind == "LineString":
        ls = ET.SubElement(pm, "LineString")
        ET.SubElement(ls, "tessellate").text = "1"
        ET.SubElement(ls, "coordinates").text = _kml_coords(geometry["coordinates"])
    elif kind in ("Polygon", "MultiPolygon"):
        polys = [geometry["coordinates"]] if kind == "Polygon" else geometry["coordinates"]
        parent = pm if len(polys) == 1 else ET.SubElement(pm, "MultiGeometry")
        for rings in polys:
            poly = ET.SubElement(parent, "Polygon")
            ET.SubElement(poly, "tessellate").text = "1"
            for k, ring in enumerate(rings):
                bound = ET.SubElement(poly, "outerBoundaryIs" if k == 0 else "innerBoundaryIs")
                lr = ET.SubElement(bound, "LinearRing")
                ET.SubElement(lr, "coordinates").text = _kml_coords(ring)


def write_atomic(path: str | Path, text: str) -> None:
    """Replace ``path`` with ``text`` so that a reader sees the old file or the new, whole."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def geojson_text(geojson: dict) -> str:
    return json.dumps(geojson, separators=(",", ":")) + "\n"
