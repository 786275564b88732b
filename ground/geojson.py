"""One ``codec.Guidance`` as a GeoJSON FeatureCollection in WGS84 (RFC 7946)."""

from __future__ import annotations

import numpy as np

from pipeline.geodesy import GeoOrigin, enu_to_wgs84

__all__ = ["guidance_to_geojson"]


def guidance_to_geojson(guidance, origin: GeoOrigin) -> dict:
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
        if not line.points:
            continue
        lon_lat = enu_to_wgs84(origin, np.asarray(line.points, dtype=np.float64))[:, :2]
        coords = np.round(lon_lat, 8).tolist()  # GeoJSON order; 1e-8 deg ~ 1 mm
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
    lon, lat, h = enu_to_wgs84(origin, np.array([[pose.x_m, pose.y_m, pose.z_m]]))[0]
    features.append(
        {
            "type": "Feature",
            "geometry": {
                "type": "Point",
                "coordinates": [round(float(lon), 8), round(float(lat), 8), round(float(h), 2)],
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
