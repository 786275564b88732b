"""Scenario presets, overrides, errors and the mission geometry they carry."""

from __future__ import annotations

import dataclasses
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
        "randomised",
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


@pytest.mark.parametrize(
    ("knob", "bad"),
    [
        ("halo_frac", 0.9),
        ("halo_sigma_m", 0.0),
        ("halo_lean", 3.0),
        ("halo_dir_deg", 1000.0),
        ("ground_heat_K", -1.0),
        ("ground_heat_m", 0.0),
        ("psf_sigma_px", -0.5),
        ("netd_K", 2.0),
        ("counts_gain_K", 0.0),
        ("counts_offset_K", 290.0),
        ("radiometric", "yes"),
        ("char_level", 0.0),
        ("ash_frac", 1.5),
        ("ash_level", 10.0),
        ("veg_tint", (1.0, 1.0)),
        ("veg_tint", (1.0, 1.0, 5.0)),
        ("texture_scale", 0.0),
        ("texture_contrast", -1.0),
        ("sun_elev_deg", 0.0),
        ("rgb_exposure", 0.0),
        ("rgb_gamma", 10.0),
        ("rgb_scale", 3.0),
        ("reg_shift_rgb_px", (100.0, 0.0)),
        ("reg_shift_rgb_px", (1.0,)),
        ("reg_rot_deg", 20.0),
        ("wind_mps", float("nan")),
    ],
)
def test_look_knobs_reject_values_out_of_range_naming_the_knob(knob, bad):
    with pytest.raises(sim.ScenarioError, match=rf"knob {knob}=.* must be"):
        sim.scenario("calm", **{knob: bad})


def test_look_knobs_default_to_the_nominal_look():
    scn = sim.scenario("calm")
    assert (scn.halo_lean, scn.halo_dir_deg, scn.ground_heat_K) == (0.8, None, 0.0)
    assert (scn.counts_gain_K, scn.counts_offset_K, scn.radiometric) == (0.02, 200.0, True)
    assert (scn.ash_frac, scn.veg_tint, scn.texture_scale, scn.sun_elev_deg) == (
        0.0,
        (1.0, 1.0, 1.0),
        1.0,
        None,
    )
    assert (scn.rgb_exposure, scn.rgb_gamma, scn.rgb_scale) == (1.0, 1.0, 1.0)
    assert (scn.reg_shift_rgb_px, scn.reg_rot_deg) == ((0.0, 0.0), 0.0)
    # Tuples given as lists (JSON) are kept as tuples of floats: the scenario stays hashable.
    tinted = sim.scenario("calm", veg_tint=[1, 1.1, 0.9], reg_shift_rgb_px=[3, 0])
    assert tinted.veg_tint == (1.0, 1.1, 0.9) and tinted.reg_shift_rgb_px == (3.0, 0.0)
    assert hash(tinted) != hash(scn)


def test_randomised_is_drawn_per_seed_deterministically():
    a = sim.scenario("randomised", seed=3)
    assert a == sim.scenario("randomised", seed=3)
    assert sim.scenario("randomised") == sim.scenario("randomised", seed=0)
    b = sim.scenario("randomised", seed=4)
    drawn = [knob for knob, _kind, _args in sim.RANDOMISED_DRAWS]
    differ = [k for k in drawn if getattr(a, k) != getattr(b, k)]
    assert len(differ) >= len(drawn) - 3, differ  # (a choice or a coin may coincide)
    # Overrides apply on top of the draws; other draws stay.
    c = sim.scenario("randomised", seed=3, wind_mps=2.0, radiometric=True)
    assert c.wind_mps == 2.0 and c.radiometric and c.halo_frac == a.halo_frac
    # The seed matters only for presets drawn per seed.
    assert sim.scenario("calm", seed=5) == sim.scenario("calm")
    assert sim.SEEDED_PRESETS == ("randomised",)


def test_randomised_draws_stay_in_their_ranges_and_keep_the_rest_at_defaults():
    drawn = {knob: (kind, args) for knob, kind, args in sim.RANDOMISED_DRAWS}
    defaults = sim.Scenario()
    seen_radiometric, scales = set(), set()
    for seed in range(40):
        scn = sim.scenario("randomised", seed=seed)
        for knob, (kind, args) in drawn.items():
            v = getattr(scn, knob)
            if kind in ("uniform", "log-uniform"):
                assert args[0] - 1e-4 <= v <= args[1] + 1e-4, (seed, knob, v)
            elif kind == "uniform-each":
                assert all(args[0] - 1e-4 <= x <= args[1] + 1e-4 for x in v), (seed, knob, v)
            elif kind == "rgb-px-each":
                lim = args[1] * scn.rgb_scale + 1e-4
                assert all(abs(x) <= lim for x in v), (seed, knob, v)
            elif kind == "around":
                off = (v - getattr(scn, args[0]) + 180.0) % 360.0 - 180.0
                assert abs(off) <= args[1] + 1e-3 and 0.0 <= v < 360.0, (seed, knob, v)
        seen_radiometric.add(scn.radiometric)
        scales.add(scn.rgb_scale)
        for f in dataclasses.fields(sim.Scenario):
            if f.name not in drawn and f.name not in ("name", "doc"):
                assert getattr(scn, f.name) == getattr(defaults, f.name), (seed, f.name)
    assert seen_radiometric == {True, False} and scales == {0.75, 1.0, 1.5}


def test_parse_override_follows_knob_types():
    assert sim.parse_override("wind_mps=8") == ("wind_mps", 8.0)
    assert sim.parse_override("spot_count=2") == ("spot_count", 2)
    assert sim.parse_override("start_xy_m=[30, 40]") == ("start_xy_m", (30, 40))
    assert sim.parse_override("start_xy_m=none") == ("start_xy_m", None)
    assert sim.parse_override("halo_dir_deg=45") == ("halo_dir_deg", 45.0)
    assert sim.parse_override("halo_dir_deg=none") == ("halo_dir_deg", None)
    assert sim.parse_override("sun_elev_deg=none") == ("sun_elev_deg", None)
    assert sim.parse_override("radiometric=false") == ("radiometric", False)
    key, val = sim.parse_override("veg_tint=[1.1, 1, 0.9]")
    assert sim.scenario("calm", **{key: val}).veg_tint == (1.1, 1.0, 0.9)
    key, val = sim.parse_override("reg_shift_rgb_px=[3, -1.5]")
    assert sim.scenario("calm", **{key: val}).reg_shift_rgb_px == (3.0, -1.5)
    with pytest.raises(sim.ScenarioError, match="cannot be none"):
        sim.parse_override("halo_lean=none")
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


def test_variation_axes_sweep_one_knob_from_its_default():
    names = set(sim.VARIATION_AXES)
    assert {"halo_width", "halo_strength", "registration", "smoke", "netd", "psf", "ash"} <= names
    assert "sun_elevation" in names
    calm = sim.scenario("calm")
    for axis, (knob, levels, fixed) in sim.VARIATION_AXES.items():
        assert 3 <= len(levels) <= 5, axis
        assert levels[0] == getattr(calm, knob), axis  # the first column is the nominal look
        for level in levels:
            scn = sim.variation_scenario(axis, level, seed=1)
            assert getattr(scn, knob) == level and scn.name == "calm"
            assert all(getattr(scn, k) == v for k, v in fixed.items())
    width = sim.variation_scenario("halo_width", 8.0, base="smoke")
    assert width.halo_frac > sim.scenario("smoke").halo_frac and width.smoke_density == 0.8
    shifts = [math.hypot(*lv) for lv in sim.VARIATION_AXES["registration"][1]]
    assert shifts == sorted(shifts) and shifts[-1] == pytest.approx(8.0, abs=0.01)
    with pytest.raises(sim.ScenarioError, match="'blur'"):
        sim.variation_scenario("blur", 1.0)
    with pytest.raises(sim.ScenarioError, match="netd_K"):
        sim.variation_scenario("netd", -1.0)


def test_look_knobs_share_the_cached_world_and_world_look_knobs_do_not():
    from sim.world import _world_key

    calm = sim.scenario("calm")
    key = _world_key(calm, 0)
    sensor_only = sim.scenario(
        "calm",
        ground_heat_K=10.0,
        halo_dir_deg=10.0,
        halo_lean=1.2,
        counts_gain_K=0.03,
        radiometric=False,
        char_level=20.0,
        ash_frac=0.2,
        rgb_exposure=1.2,
        rgb_gamma=0.9,
        rgb_scale=1.5,
        reg_shift_rgb_px=(2.0, 1.0),
        reg_rot_deg=0.5,
    )
    assert _world_key(sensor_only, 0) == key
    # The landscape raster changes: a new world (at their defaults they stay out of the key).
    for knob, value in (
        ("veg_tint", (1.1, 1.0, 1.0)),
        ("texture_scale", 2.0),
        ("sun_elev_deg", 30),
    ):
        assert _world_key(sim.scenario("calm", **{knob: value}), 0) != key, knob
    assert _world_key(sim.scenario("calm", veg_tint=(1, 1, 1), sun_elev_deg=None), 0) == key
