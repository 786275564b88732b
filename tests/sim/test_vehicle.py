"""Point-mass kinematics: speed, acceleration, turn-rate and climb limits; altitude hold."""

from __future__ import annotations

import math

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

import sim

LIM = sim.VehicleLimits()


def test_speed_never_exceeds_the_limit_under_a_huge_command():
    s = sim.VehicleState(0.0, 0.0, 100.0)
    for _ in range(200):
        s = sim.step_vehicle(s, (100.0, 50.0, 0.0), LIM, 0.05)
        assert s.speed_mps <= LIM.v_max_mps + 1e-9
    assert s.speed_mps == pytest.approx(LIM.v_max_mps)


@settings(max_examples=60, deadline=None)
@example(vx=0.0, vy=1.0, cx=0.5, cy=0.0, cz=0.0, dt=0.125)  # a command of exactly 0.5 m/s
@given(
    vx=st.floats(-15, 15),
    vy=st.floats(-15, 15),
    cx=st.floats(-40, 40),
    cy=st.floats(-40, 40),
    cz=st.floats(-10, 10),
    dt=st.floats(0.01, 0.5),
)
def test_one_step_respects_acceleration_and_turn_limits(vx, vy, cx, cy, cz, dt):
    s0 = sim.VehicleState(0.0, 0.0, 50.0, vx, vy, 0.0, math.atan2(vy, vx))
    s1 = sim.step_vehicle(s0, (cx, cy, cz), LIM, dt)
    dv = math.sqrt((s1.vx_mps - vx) ** 2 + (s1.vy_mps - vy) ** 2 + s1.vz_mps**2)
    assert dv <= LIM.a_max_mps2 * dt + 1e-9
    assert abs(s1.vz_mps) <= LIM.climb_max_mps + 1e-9
    if s0.speed_mps > 0.5 and s1.speed_mps > 0.5:
        turn = abs(
            (math.atan2(s1.vy_mps, s1.vx_mps) - math.atan2(vy, vx) + math.pi) % (2 * math.pi)
            - math.pi
        )
        assert turn <= LIM.yaw_rate_max_radps * dt + 1e-6
    yaw_step = abs((s1.yaw_rad - s0.yaw_rad + math.pi) % (2 * math.pi) - math.pi)
    assert yaw_step <= LIM.yaw_rate_max_radps * dt + 1e-9


def test_altitude_hold_converges_and_ground_stops_descent():
    s = sim.VehicleState(0.0, 0.0, 80.0)
    for _ in range(400):
        s = sim.step_vehicle(s, (5.0, 0.0, sim.altitude_hold_vz(s, 120.0)), LIM, 0.05)
    assert s.z_m == pytest.approx(120.0, abs=0.5)
    g = sim.VehicleState(0.0, 0.0, 1.0)
    for _ in range(100):
        g = sim.step_vehicle(g, (0.0, 0.0, -3.0), LIM, 0.05)
    assert g.z_m == 0.0


def test_yaw_follows_direction_of_travel():
    s = sim.VehicleState(0.0, 0.0, 50.0, 10.0, 0.0, 0.0, 0.0)
    for _ in range(100):
        s = sim.step_vehicle(s, (0.0, 10.0, 0.0), LIM, 0.05)
    assert s.yaw_rad == pytest.approx(math.pi / 2, abs=1e-6)


def test_bad_inputs_raise_named_errors():
    with pytest.raises(ValueError, match="dt_s"):
        sim.step_vehicle(sim.VehicleState(0, 0, 0), (0, 0, 0), LIM, 0.0)
    with pytest.raises(ValueError, match="finite"):
        sim.step_vehicle(sim.VehicleState(0, 0, 0), (math.nan, 0, 0), LIM, 0.1)
    with pytest.raises(ValueError, match="a_max_mps2"):
        sim.VehicleLimits(a_max_mps2=0.0)
