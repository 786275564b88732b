"""Scenario presets, overrides, errors and the mission geometry they carry."""

from __future__ import annotations

import math

import numpy as np
import pytest

import sim


def test_every_preset_exists_documented_and_valid():
    assert sim.SCENARIOS == (
        "calm",
        "wind-driven",
        "smoke",
        "saturation",
        "spot-fires",
        "gps-outage",
        "texture",
    )
    for name in sim.SCENARIOS:
        scn = sim.scenario(name)
        assert scn.name == name and scn.doc and sim.SCENARIO_DOCS[name] == scn.doc
        assert scn.domain_m >= 2000 and scn.cell_m <= 1.0
        assert 100.0 <= scn.leader_alt_m <= 150.0
        assert scn.preburn_s > 0
        assert -90 <= scn.origin_lat_deg <= 90 and -180 <= scn.origin_lon_deg <= 180


def test_presets_differ_in_their_knob():
    assert sim.scenario("smoke").smoke_density > 2 * sim.scenario("calm").smoke_density
    assert sim.scenario("saturation").thermal_max_K < sim.scenario("calm").flame_cool_K
    assert sim.scenario("spot-fires").spot_count > 0
    assert sim.scenario("gps-outage").gnss_schedule
    assert sim.scenario("texture").texture_contrast > 1.5
    assert sim.scenario("wind-driven").length_to_breadth > 3.0


def test_overrides_apply_and_unknown_names_are_named():
    assert sim.scenario("calm", wind_mps=8.0).wind_mps == 8.0
    with pytest.raises(sim.ScenarioError, match="'nope'"):
        sim.scenario("nope")
    with pytest.raises(sim.ScenarioError, match="'windspeed'"):
        sim.scenario("calm", windspeed=3)
    with pytest.raises(sim.ScenarioError, match="smoke_density"):
        sim.scenario("calm", smoke_density=3.0)
    with pytest.raises(sim.ScenarioError, match=r"gnss_schedule\[0\]"):
        sim.scenario("calm", gnss_schedule=((5.0, 1.0, "lost"),))


def test_parse_override_follows_knob_types():
    assert sim.parse_override("wind_mps=8") == ("wind_mps", 8.0)
    assert sim.parse_override("spot_count=2") == ("spot_count", 2)
    assert sim.parse_override("start_xy_m=[30, 40]") == ("start_xy_m", (30, 40))
    assert sim.parse_override("start_xy_m=none") == ("start_xy_m", None)
    key, val = sim.parse_override('gnss_schedule=[[10, 20, "lost"]]')
    assert sim.scenario("calm", **{key: val}).gnss_status_name(15.0) == "lost"
    for bad, what in (
        ("wind_mps", "knob=value"),
        ("speed=3", "'speed'"),
        ("wind_mps=fast", "wind_mps"),
    ):
        with pytest.raises(sim.ScenarioError, match=what):
            sim.parse_override(bad)


def test_team_start_is_near_the_fire_edge_at_mission_start():
    for name in ("calm", "wind-driven", "texture"):
        scn = sim.scenario(name)
        world = sim.World(scn, seed=0)
        poly = world.truth_polygons_m(0.0)[0]
        d = np.min(np.linalg.norm(poly - np.array(scn.team_start_xy_m), axis=1))
        assert d < 60.0, (name, d)


def test_ellipse_geometry_is_consistent():
    scn = sim.scenario("wind-driven")
    _cx, _cy, a, b, th = scn.ellipse_m(100.0)
    assert a / b == pytest.approx(scn.length_to_breadth)
    assert 2 * a == pytest.approx((scn.head_ros_mps + scn.back_ros_mps) * 100.0)
    hx, hy = scn.head_xy_m
    total = scn.head_ros_mps * scn.preburn_s
    ix, iy = scn.ignition_point_m
    assert math.hypot(hx - ix, hy - iy) == pytest.approx(total)
    assert th == pytest.approx(scn.wind_dir_rad)
    assert scn.as_dict()["name"] == "wind-driven"
