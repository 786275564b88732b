"""The GNSS/IMU navigation filter against the sim's consumer-MEMS IMU and scheduled GNSS."""

from __future__ import annotations

import math

import numpy as np
import pytest

import sim
from agents.nav import GnssMonitor, NavFilter, NavParams, YawFilter


def curving_track_cmd(t_s: float) -> tuple[float, float, float]:
    """A curving 10 m/s track (velocity command, ENU m/s)."""
    t = t_s
    hd = 0.05 * t if t < 20 else 1.0 + 0.08 * math.sin(0.2 * (t - 20)) * (t - 20)
    return (10 * math.cos(hd), 10 * math.sin(hd), 0.0)


def formation_cmd(t_s: float) -> tuple[float, float, float]:
    """A follower in formation: a 9 m/s track turning slowly (the leader along the fire), plus
    slot-keeping corrections of +-2 m/s along and across it (accelerations up to the limit)."""
    hd = -2.6 + 0.06 * t_s
    along = 9.0 + 2.0 * math.sin(2 * math.pi * t_s / 5.0)
    across = 2.0 * math.sin(2 * math.pi * t_s / 7.0 + 1.0)
    c, s = math.cos(hd), math.sin(hd)
    return (along * c - across * s, along * s + across * c, 0.0)


def fly(
    seed: int,
    schedule,
    t_end_s: float,
    tau_max_s: float = 30.0,
    dt: float = 0.04,
    command=curving_track_cmd,
    yaw0_rad: float = 0.0,
    calibrate: bool = True,
):
    """Fly ``command`` (a velocity command of time) from rest with the sim's IMU and GNSS;
    return [(t, horizontal error m, NavState)]. ``calibrate=False`` disables the bias states."""
    sc = sim.scenario("calm", gnss_schedule=schedule)
    gnss, imu = sim.Gnss(sc, seed), sim.Imu(seed)
    st = sim.VehicleState(0.0, 0.0, 100.0, yaw_rad=yaw0_rad)
    lim = sim.VehicleLimits()
    params = NavParams(
        tau_max_s=tau_max_s, estimate_accel_bias=calibrate, estimate_gyro_bias=calibrate
    )
    nav = NavFilter(0.0, 0.0, 100.0, yaw0_rad, 0.0, params)
    yaw = YawFilter(yaw0_rad, estimate_bias=calibrate)
    out, t = [], 0.0
    while t < t_end_s - 1e-9:
        new = sim.step_vehicle(st, command(t), lim, dt)
        acc = ((new.vx_mps - st.vx_mps) / dt, (new.vy_mps - st.vy_mps) / dt, 0.0)
        yr = ((new.yaw_rad - st.yaw_rad + math.pi) % (2 * math.pi) - math.pi) / dt
        s = imu.measure(acc, yr, dt, yaw_rad=st.yaw_rad)
        yaw.predict(float(s.gyro_radps[2]), dt)
        nav.predict(np.asarray(s.accel_mps2) - [0.0, 0.0, sim.GRAVITY_MPS2], yaw.yaw_rad, dt)
        st, t = new, t + dt
        fix = gnss.fix(st, t)
        if fix is None:
            nav.update_gnss(t, None, 2)
        else:
            nav.update_gnss(t, (fix.x_m, fix.y_m, fix.z_m), int(fix.status), fix.sigma_m)
            if int(fix.status) == 0:
                nav.update_velocity((fix.vx_mps, fix.vy_mps), 0.1)
                yaw.update_course(fix.vx_mps, fix.vy_mps, 0.1)
        sol = nav.solution(t)
        out.append((t, math.hypot(sol.x_m - st.x_m, sol.y_m - st.y_m), sol))
    return out


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_20_s_gnss_outage_ends_within_5_m(seed):
    track = fly(seed, ((30.0, 50.0, "lost"),), 50.0)
    _t, err, sol = track[-1]
    assert sol.gnss_degraded and 19.5 <= sol.dr_elapsed_s <= 20.5
    assert not sol.dr_timed_out
    print(f"seed {seed}: position error after 20 s of dead reckoning = {err:.2f} m")
    assert err <= 5.0


def test_error_stays_small_while_gnss_is_nominal():
    track = fly(3, (), 30.0)
    errs = [e for t, e, _s in track if t > 5.0]
    assert max(errs) < 2.0


def test_outage_longer_than_tau_max_raises_the_timeout_and_recovery_clears_it():
    track = fly(4, ((10.0, 25.0, "lost"),), 32.0, tau_max_s=10.0)
    at = {round(t, 2): s for t, _e, s in track}
    assert not at[19.0].dr_timed_out and at[19.0].gnss_degraded
    assert at[21.0].dr_timed_out
    assert not track[-1][2].gnss_degraded and not track[-1][2].dr_timed_out


def test_gnss_monitor_debounces_with_hysteresis():
    m = GnssMonitor(NavParams(bad_to_degrade=3, good_to_recover=5))
    assert not m.observe(False) and not m.observe(False)  # two bad instants: still nominal
    assert not m.observe(True)
    assert not m.observe(False) and not m.observe(False)
    assert m.observe(False)  # three in a row: degraded
    for _ in range(4):
        assert m.observe(True)  # four good: still degraded
    assert not m.observe(True)  # the fifth recovers


def test_one_wild_fix_is_rejected_by_the_innovation_gate():
    nav = NavFilter(0.0, 0.0, 100.0, 0.0, 0.0)
    for k in range(20):
        nav.predict(np.zeros(3), 0.0, 0.2)
        nav.update_gnss(0.2 * (k + 1), (0.0, 0.0, 100.0), 0, 1.0)
    nav.predict(np.zeros(3), 0.0, 0.2)
    nav.update_gnss(4.2, (80.0, 0.0, 100.0), 0, 1.0)
    sol = nav.solution(4.2)
    assert abs(sol.x_m) < 1.0 and not sol.gnss_degraded


OUTAGE_5_TO_25_S = ((5.0, 25.0, "lost"),)
LAUNCH_YAW_RAD = 3.665 - 2 * math.pi  # the in-process missions' launch heading


def outage_end_errors_m(seeds, calibrate: bool = True) -> list[float]:
    """Horizontal error at the end of a 20 s outage after 5 s of GNSS, formation flight."""
    return [
        fly(
            seed,
            OUTAGE_5_TO_25_S,
            25.0,
            command=formation_cmd,
            yaw0_rad=LAUNCH_YAW_RAD,
            calibrate=calibrate,
        )[-1][1]
        for seed in seeds
    ]


@pytest.fixture(scope="module")
def formation_outage_errors_m():
    return outage_end_errors_m(range(10))


def test_a_20_s_outage_in_formation_flight_ends_within_5_m_on_10_seeds(
    formation_outage_errors_m,
):
    errs = formation_outage_errors_m
    print("end-of-outage errors, m:", [round(e, 2) for e in errs])
    assert max(errs) <= 5.0


#: Seeds whose sim gyro bias is a draw of 2.2 sigma or more (-5.1, -5.0, 4.8, -3.8 mrad/s).
LARGE_GYRO_BIAS_SEEDS = (132, 141, 191, 193)


def test_a_20_s_outage_ends_within_5_m_when_the_gyro_bias_is_a_2_sigma_draw():
    # Five seconds of GNSS from launch only half calibrate such a bias (the heading then drifts
    # 2 mrad/s through the outage, 4 m of lateral error at 9 m/s); the heading constraint keeps
    # calibrating it against the accelerometers through the outage.
    assert all(abs(sim.Imu(s).gyro_bias_radps[2]) > 3.7e-3 for s in LARGE_GYRO_BIAS_SEEDS)
    errs = outage_end_errors_m(LARGE_GYRO_BIAS_SEEDS)
    print("end-of-outage errors, m:", [round(e, 2) for e in errs])
    assert max(errs) <= 5.0


def test_without_the_bias_states_the_same_flights_end_further_off(formation_outage_errors_m):
    uncalibrated = outage_end_errors_m(range(10), calibrate=False)
    assert np.median(formation_outage_errors_m) < 0.6 * np.median(uncalibrated)
    assert max(formation_outage_errors_m) < max(uncalibrated)


def turning_flight(
    bias_body_mps2, params: NavParams, t_end_s: float = 40.0, gyro_bias_radps: float = 0.0
) -> NavFilter:
    """Circle at 8 m/s and 0.2 rad/s with a body-fixed accelerometer bias, an integrated gyro
    (exact but for a constant bias) and exact GNSS position/velocity at 5 Hz; return the
    filter.

    The truth is stepped as the sim's vehicle is: constant acceleration over a step, measured
    in the body frame of the step's start, the heading along the velocity."""
    dt, speed_mps, rate_radps = 0.04, 8.0, 0.2
    nav = NavFilter(0.0, 0.0, 100.0, 0.0, 0.0, params)
    bias = np.array([*bias_body_mps2, 0.0])
    p, v, yaw = np.zeros(2), np.array([speed_mps, 0.0]), 0.0
    for k in range(round(t_end_s / dt)):
        c, s = math.cos(yaw), math.sin(yaw)
        a_w = float(np.hypot(*v)) * rate_radps * np.array([-s, c])  # centripetal, to the left
        f = np.array([c * a_w[0] + s * a_w[1], -s * a_w[0] + c * a_w[1], 0.0]) + bias
        p, v = p + v * dt + 0.5 * a_w * dt * dt, v + a_w * dt
        yaw = math.atan2(v[1], v[0])  # the heading follows the direction of travel
        nav.predict(f, yaw + gyro_bias_radps * (k + 1) * dt, dt)
        if (k + 1) % 5 == 0:
            nav.update_gnss((k + 1) * dt, (p[0], p[1], 100.0), 0, 0.5)
            nav.update_velocity((v[0], v[1]), 0.05)
    return nav


def test_the_accelerometer_bias_is_estimated_in_the_body_frame_while_turning():
    # The filter starts at rest; the circle starts at 8 m/s: a loose initial velocity.
    nav = turning_flight((0.02, -0.015), NavParams(initial_speed_sigma_mps=10.0))
    est = nav.accel_bias_body_mps2[:2]
    assert np.allclose(est, [0.02, -0.015], atol=2e-3), est


def test_the_gyro_bias_and_heading_are_estimated_from_the_fixes_and_the_constraint():
    # The yaw fed to the filter is the integrated gyro with a 3 mrad/s bias (0.12 rad after
    # 40 s); the solution's heading must be the airframe's, not the gyro's.
    bias_radps = 3e-3
    nav = turning_flight(
        (0.0, 0.0), NavParams(initial_speed_sigma_mps=10.0), gyro_bias_radps=bias_radps
    )
    assert abs(nav.gyro_bias_radps - bias_radps) < 3e-4, nav.gyro_bias_radps
    true_yaw_rad = 0.2 * 40.0
    assert abs(math.remainder(nav.solution(40.0).yaw_rad - true_yaw_rad, 2 * math.pi)) < 3e-3


def test_disabled_bias_states_stay_at_zero():
    params = NavParams(
        initial_speed_sigma_mps=10.0, estimate_accel_bias=False, estimate_gyro_bias=False
    )
    nav = turning_flight((0.02, -0.015), params, gyro_bias_radps=3e-3)
    assert np.all(nav.accel_bias_body_mps2 == 0.0)
    assert nav.gyro_bias_radps == 0.0
