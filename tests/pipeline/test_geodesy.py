"""ENU ↔ WGS84 (``pipeline.geodesy``, on pymap3d): known points, directions, the round trip,
and the mission origin parsed from the command line."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.geodesy import GeoOrigin, enu_to_wgs84, parse_origin, wgs84_to_enu

ORIGIN = GeoOrigin(38.7012, 27.9104, 240.0)


def _to_wgs84(e_m: float, n_m: float, u_m: float, origin: GeoOrigin) -> tuple[float, ...]:
    return tuple(float(v) for v in enu_to_wgs84(origin, np.array([[e_m, n_m, u_m]]))[0])


def test_the_origin_maps_to_itself():
    lon, lat, h = _to_wgs84(0.0, 0.0, 0.0, ORIGIN)
    assert (lat, lon, h) == pytest.approx((ORIGIN.lat_deg, ORIGIN.lon_deg, ORIGIN.alt_m), abs=1e-9)


def test_metres_per_degree_match_the_ellipsoid_at_the_equator():
    # WGS84 at the equator: 111 319.49 m per degree of longitude, 110 574.28 m of latitude
    # (the local degree lengths; over 1 km the tangent plane and the ellipsoid agree to < 1 mm).
    origin = GeoOrigin(0.0, 0.0, 0.0)
    lon, _, _ = _to_wgs84(1000.0, 0.0, 0.0, origin)
    _, lat, _ = _to_wgs84(0.0, 1000.0, 0.0, origin)
    assert lon * 111_319.49 == pytest.approx(1000.0, abs=0.01)
    assert lat * 110_574.28 == pytest.approx(1000.0, abs=0.01)


def test_north_is_north_and_east_is_east():
    lon_n, lat_n, _ = _to_wgs84(0.0, 1000.0, 0.0, ORIGIN)
    lon_e, lat_e, _ = _to_wgs84(1000.0, 0.0, 0.0, ORIGIN)
    assert lat_n > ORIGIN.lat_deg and lon_n == pytest.approx(ORIGIN.lon_deg, abs=1e-9)
    assert lon_e > ORIGIN.lon_deg and lat_e == pytest.approx(ORIGIN.lat_deg, abs=1e-4)


@settings(max_examples=200, deadline=None)
@given(
    st.floats(-20_000, 20_000),
    st.floats(-20_000, 20_000),
    st.floats(-100, 3000),
    st.floats(-80, 80),
    st.floats(-179, 179),
)
def test_enu_round_trips_through_wgs84_to_a_millimetre(e, n, u, lat0, lon0):
    origin = GeoOrigin(lat0, lon0, 100.0)
    back = wgs84_to_enu(origin, enu_to_wgs84(origin, np.array([[e, n, u]])))[0]
    assert math.dist(back, (e, n, u)) < 1e-3


@pytest.mark.parametrize("text", ["1,2,3,4", "a,b,c", "91,0,0", "0,181,0", "0,0,nan"])
def test_a_bad_origin_is_rejected_with_its_part_named(text):
    with pytest.raises(ValueError, match=r"LAT,LON|latitude|longitude|altitude"):
        parse_origin(text)


def test_origin_altitude_is_optional():
    assert parse_origin("10.5, -3.25") == GeoOrigin(10.5, -3.25, 0.0)
