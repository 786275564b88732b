"""The picture for GIS (GeoJSON, KML) and for TAK (Cursor on Target), parsed back."""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import shapely
import shapely.geometry
from pyproj import Transformer

import codec
from ground.cot import SHAPE_TYPE, UAV_TYPE, picture_events
from ground.gis import ACRES_PER_M2, picture_geojson, picture_kml
from ground.picture import TeamPicture
from pipeline.geodesy import GeoOrigin, wgs84_to_enu

ORIGIN = GeoOrigin(38.7012, 27.9104, 240.0)
FP = ((0.0, 0.0), (120.0, 0.0), (120.0, 100.0), (0.0, 100.0))
FIRE = ((30.0, 30.0), (90.0, 25.0), (100.0, 70.0), (40.0, 80.0))


def _picture() -> TeamPicture:
    pic = TeamPicture(map_cell_m=0.5)
    for i, (x, y, yaw) in enumerate([(10.0, -15.0, 0.0), (-20.0, 5.0, math.pi / 2)]):
        st = codec.State(
            sender=i, seq=1, ts_ms=1000, term=1, leader=0, role=codec.Role(1 if i == 0 else 0),
            mode=codec.Mode.NOMINAL, pose=codec.Pose(x, y, 80.0 + i, yaw), vx_mps=8.0,
            vy_mps=0.0, vz_mps=0.0, health=0.9, gnss=codec.GnssStatus.NOMINAL,
            battery_frac=0.8, pos_sigma_m=0.6,
        )  # fmt: skip
        pic.offer(f"state/{i}", i, codec.encode(st), 1.0)
    g = codec.Guidance(
        sender=0, seq=3, ts_ms=1000, term=1, gsd_m=0.2, eps_m=0.5,
        pose=codec.Pose(10.0, -15.0, 80.0, 0.0), v_mps=8.0,
        polylines=(codec.Polyline(FIRE, True),), footprint=FP, confidence=0.9,
    )  # fmt: skip
    pic.offer("guidance", 0, codec.encode(g), 1.0)
    return pic


def _by_kind(fc, kind):
    return [f for f in fc["features"] if f["properties"]["kind"] == kind]


def test_geojson_fire_map_is_a_valid_ccw_polygon_whose_acres_are_its_geodesic_area():
    fc = picture_geojson(_picture(), ORIGIN, 2.0, incident="Test Fire", epoch_unix_s=1.7e9)
    json.dumps(fc)
    (fire,) = _by_kind(fc, "fire_map")
    poly = shapely.geometry.shape(fire["geometry"])
    assert poly.is_valid and poly.exterior.is_ccw
    props = fire["properties"]
    assert props["incident_name"] == "Test Fire" and props["poly_DateCurrent"].endswith("+00:00")
    assert props["leader_id"] == 0 and props["term"] == 1
    assert props["confidence"] == pytest.approx(0.9, abs=0.5 / 255 + 5e-4)
    # the area in an equal-area projection about the origin, computed apart from ours
    laea = Transformer.from_crs(
        "EPSG:4326", f"+proj=laea +lat_0={ORIGIN.lat_deg} +lon_0={ORIGIN.lon_deg}", always_xy=True
    )
    area_m2 = shapely.transform(poly, lambda xy: np.column_stack(laea.transform(*xy.T))).area
    assert props["GISAcres"] == pytest.approx(area_m2 * ACRES_PER_M2, rel=1e-3)
    assert props["area_ha"] == pytest.approx(area_m2 / 1e4, rel=1e-3)
    # and that area is the fire's (a raster of 0.5 m cells, simplified within a cell)
    assert area_m2 == pytest.approx(shapely.Polygon(FIRE).area, rel=0.03)


def test_geojson_has_seven_decimals_the_view_its_footprint_and_uavs_within_a_metre():
    fc = picture_geojson(_picture(), ORIGIN, 2.0)
    for f in fc["features"]:
        for v in np.ravel(f["geometry"]["coordinates"])[:2]:
            assert round(v, 7) == v
    assert len(_by_kind(fc, "leader_view")) == 1 and len(_by_kind(fc, "footprint")) == 1
    assert {s["properties"]["status"] for s in _by_kind(fc, "perimeter")} == {"fresh"}
    uavs = _by_kind(fc, "uav")
    assert [u["properties"]["heading_deg"] for u in uavs] == [90.0, 0.0]
    back = wgs84_to_enu(ORIGIN, np.array([u["geometry"]["coordinates"] for u in uavs]))
    assert np.abs(back - [[10.0, -15.0, 80.0], [-20.0, 5.0, 81.0]]).max() < 1.0


def test_kml_carries_every_feature_and_reads_back():
    fc = picture_geojson(_picture(), ORIGIN, 2.0)
    root = ET.fromstring(picture_kml(fc))
    ns = {"k": "http://www.opengis.net/kml/2.2"}
    marks = root.findall(".//k:Placemark", ns)
    assert len(marks) == len(fc["features"])
    fire = next(m for m in marks if m.find("k:name", ns).text.startswith("Emberline incident"))
    text = fire.find(".//k:outerBoundaryIs//k:coordinates", ns).text.split()
    lonlat = [tuple(map(float, c.split(",")[:2])) for c in text]
    assert lonlat[0] == lonlat[-1]
    (fire_gj,) = _by_kind(fc, "fire_map")
    assert np.allclose(lonlat, fire_gj["geometry"]["coordinates"][0], atol=1e-7)


def test_cot_uavs_and_fire_shapes_parse_back_to_the_picture():
    events = [ET.fromstring(e) for e in picture_events(_picture(), ORIGIN, 2.0, swarm="t1")]
    uavs = [e for e in events if e.get("type") == UAV_TYPE]
    shapes = [e for e in events if e.get("type") == SHAPE_TYPE]
    assert [u.get("uid") for u in uavs] == ["emberline.t1.uav.0", "emberline.t1.uav.1"]
    for u, want in zip(uavs, [(10.0, -15.0), (-20.0, 5.0)], strict=True):
        assert u.get("how") == "m-g" and u.get("stale") > u.get("time")
        p = u.find("point")
        e, n, _ = wgs84_to_enu(ORIGIN, np.array([[float(p.get("lon")), float(p.get("lat"))]]))[0]
        assert math.dist((e, n), want) < 1.0
        assert float(p.get("ce")) == pytest.approx(2.4477 * 0.6, abs=0.05)
        assert u.find("detail/contact").get("callsign").startswith("EMBER-")
        assert "guidance age 1.0 s" in u.find("detail/remarks").text
    assert float(uavs[0].find("detail/track").get("course")) == pytest.approx(90.0)
    fire = next(s for s in shapes if ".fire." in s.get("uid"))
    links = [tuple(map(float, ln.get("point").split(","))) for ln in fire.findall("detail/link")]
    assert links[0] == links[-1] and len(links) >= 4
    enu = wgs84_to_enu(ORIGIN, np.array([[lon, lat] for lat, lon in links]))[:, :2]
    assert shapely.Polygon(enu).area == pytest.approx(shapely.Polygon(FIRE).area, rel=0.05)
    assert int(fire.find("detail/strokeColor").get("value")) < 0  # ARGB, alpha 255: negative


def test_a_ragged_fire_shape_is_decimated_to_one_datagram():
    from ground.cot import MAX_SHAPE_VERTICES

    pic = TeamPicture(map_cell_m=0.5)
    a = np.linspace(0, 2 * math.pi, 900, endpoint=False)
    r = 80 + 6 * np.sin(37 * a)  # a ragged front: hundreds of corners
    ring = tuple(zip((r * np.cos(a)).tolist(), (r * np.sin(a)).tolist(), strict=True))
    g = codec.Guidance(
        sender=0, seq=1, ts_ms=1000, term=1, gsd_m=0.2, eps_m=0.5,
        pose=codec.Pose(0.0, -100.0, 80.0, 0.0), v_mps=8.0,
        polylines=(codec.Polyline(ring, True),),
        footprint=((-150.0, -150.0), (150.0, -150.0), (150.0, 150.0), (-150.0, 150.0)),
    )  # fmt: skip
    pic.offer("guidance", 0, codec.encode(g), 1.0)
    for event in picture_events(pic, ORIGIN, 1.5):
        root = ET.fromstring(event)
        if root.get("type") == SHAPE_TYPE:
            assert len(root.findall("detail/link")) <= MAX_SHAPE_VERTICES + 1
            assert len(event) < 60_000
