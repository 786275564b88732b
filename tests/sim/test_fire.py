"""Fire spread: the analytic ellipse comes out, barriers stop it, spots start new fronts."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

import sim

UNIFORM = dict(
    fuel_variation=0.0,
    fuel_type_contrast=0.0,
    front_roughness_m=0.0,
    road_width_m=0.0,
    spot_count=0,
)


def _ellipse_mask(scn, burn_s, bounds, cell):
    cx, cy, a, b, th = scn.ellipse_m(burn_s)
    x0, y0, x1, y1 = bounds
    xs = x0 + (np.arange(math.ceil((x1 - x0) / cell)) + 0.5) * cell
    ys = y1 - (np.arange(math.ceil((y1 - y0) / cell)) + 0.5) * cell
    dx = xs[None, :] - cx
    dy = ys[:, None] - cy
    u = dx * math.cos(th) + dy * math.sin(th)
    v = -dx * math.sin(th) + dy * math.cos(th)
    return (u / a) ** 2 + (v / b) ** 2 <= 1.0


def _iou(a, b):
    return np.count_nonzero(a & b) / max(1, np.count_nonzero(a | b))


@pytest.mark.parametrize("wind_mps", [0.0, 2.0, 5.0, 9.0])
def test_uniform_fuel_point_ignition_gives_the_analytic_ellipse(wind_mps):
    scn = sim.scenario("calm", wind_mps=wind_mps, wind_to_deg=37.0, **UNIFORM)
    world = sim.World(scn, seed=3, cache=False)
    for t_s in (-150.0, 0.0, 50.0):
        burn_s = t_s + scn.preburn_s
        cx, cy, a, _b, _th = scn.ellipse_m(burn_s)
        r = a + 20.0
        bounds = (cx - r, cy - r, cx + r, cy + r)
        cell = max(0.25, a / 400.0)
        got = world.truth_mask_world(t_s, bounds, cell)
        want = _ellipse_mask(scn, burn_s, bounds, cell)
        assert _iou(got, want) >= 0.98, (wind_mps, t_s, _iou(got, want))


def test_length_to_breadth_follows_anderson_and_caps_at_8():
    assert sim.length_to_breadth(0.0) == pytest.approx(1.0)
    u = 4.0
    expected = 0.936 * math.exp(0.2566 * u) + 0.461 * math.exp(-0.1548 * u) - 0.397
    assert sim.length_to_breadth(u) == pytest.approx(expected)
    assert sim.length_to_breadth(20.0) == 8.0


def test_head_back_and_flank_rates_match_the_ellipse():
    scn = sim.scenario("wind-driven")
    phi = np.array([0.0, math.pi])
    head, back = sim.spread_rate_mps(scn, phi)
    assert head == pytest.approx(scn.head_ros_mps)
    assert back == pytest.approx(scn.back_ros_mps)
    assert 0.5 <= scn.head_ros_mps <= 3.0  # visible motion during a 60 s mission


def test_mission_fires_are_hundreds_of_metres_and_move_visibly():
    for name in ("calm", "wind-driven"):
        world = sim.World(sim.scenario(name), seed=0)
        (poly,) = world.truth_polygons_m(0.0)[:1]
        perimeter = np.sum(np.linalg.norm(np.roll(poly, -1, axis=0) - poly, axis=1))
        assert 300.0 < perimeter < 3000.0, (name, perimeter)
        grown = world.burned_area_m2(60.0) - world.burned_area_m2(0.0)
        assert grown > 0.05 * world.burned_area_m2(0.0), name


def test_road_with_zero_fuel_stops_the_front():
    scn = sim.scenario("wind-driven", road_ahead_m=40.0, **{**UNIFORM, "road_width_m": 8.0})
    world = sim.World(scn, seed=1)
    p, d = sim.landscape.road_line_m(scn)
    normal = np.array([-d[1], d[0]])
    wind = np.array([math.cos(scn.wind_dir_rad), math.sin(scn.wind_dir_rad)])
    if normal @ wind < 0:
        normal = -normal
    # Far beyond the road along the wind the fire never arrives; before the road it does.
    state = world.fire_state(300.0)
    before = p - 20.0 * normal
    beyond = p + 30.0 * normal
    cr = world.grid.world_to_pixel(np.array([before, beyond])).round().astype(int)
    assert state[cr[0, 1], cr[0, 0]] != sim.UNBURNED
    assert state[cr[1, 1], cr[1, 0]] == sim.UNBURNED


def test_slow_road_delays_but_does_not_stop():
    kw = {**UNIFORM, "road_width_m": 8.0, "road_fuel_mult": 0.1}
    scn = sim.scenario("wind-driven", road_ahead_m=40.0, **kw)
    world = sim.World(scn, seed=1)
    p, _d = sim.landscape.road_line_m(scn)
    wind = np.array([math.cos(scn.wind_dir_rad), math.sin(scn.wind_dir_rad)])
    beyond = p + 40.0 * wind
    cr = world.grid.world_to_pixel(beyond[None]).round().astype(int)[0]
    t_arr = float(world.arrival_s[cr[1], cr[0]])
    free = sim.World(sim.scenario("wind-driven", road_ahead_m=40.0, **UNIFORM), seed=1)
    t_free = float(free.arrival_s[cr[1], cr[0]])
    assert t_free < t_arr < scn.horizon_s


def test_spot_fires_start_separate_fronts():
    world = sim.World(sim.scenario("spot-fires"), seed=0)
    assert len(world.ignitions) == 4
    assert any(len(world.truth_polygons_m(t)) >= 2 for t in (0.0, 20.0, 40.0))


def test_fire_state_has_burning_band_and_burned_interior():
    world = sim.World(sim.scenario("calm"), seed=0)
    state = world.fire_state(0.0)
    assert state.dtype == np.uint8
    assert set(np.unique(state)) == {sim.UNBURNED, sim.BURNING, sim.BURNED}
    assert np.count_nonzero(state == sim.BURNED) > np.count_nonzero(state == sim.BURNING)


def test_burned_area_grows_monotonically():
    world = sim.World(sim.scenario("wind-driven"), seed=0)
    areas = [world.burned_area_m2(t) for t in np.linspace(-100, 120, 12)]
    assert all(b >= a for a, b in itertools.pairwise(areas))


def test_truth_polygons_fill_to_the_truth_mask():
    import cv2

    world = sim.World(sim.scenario("spot-fires"), seed=0)
    t_s = 20.0
    polys = world.truth_polygons_m(t_s)
    assert len(polys) >= 1
    bounds = (-700.0, -700.0, 700.0, 700.0)
    cell = 0.5
    truth = world.truth_mask_world(t_s, bounds, cell)
    filled = np.zeros(truth.shape, np.uint8)
    for p in polys:
        px = np.column_stack(
            [(p[:, 0] - bounds[0]) / cell - 0.5, (bounds[3] - p[:, 1]) / cell - 0.5]
        )
        cv2.fillPoly(filled, [np.round(px * 16).astype(np.int32)], 1, cv2.LINE_8, 4)
    assert _iou(filled.astype(bool), truth) > 0.99
    assert world.truth_polygons_m(-1e5) == []
