"""The GNSS/IMU navigation filter against the sim's consumer-MEMS IMU and scheduled GNSS."""

from __future__ import annotations

import math

import numpy as np
import pytest

import sim
from agents.nav import GnssMonitor, NavFilter, NavParams, YawFilter


def fly(seed: int, schedule, t_end_s: float, tau_max_s: float = 30.0, dt: float = 0.04):
    """Fly a curving 10 m/s track; return [(t, horizontal error m, NavState)]."""
    sc = sim.scenario("calm", gnss_schedule=schedule)
    gnss, imu = sim.Gnss(sc, seed), sim.Imu(seed)
    st = sim.VehicleState(0.0, 0.0, 100.0)
    lim = sim.VehicleLimits()
    nav = NavFilter(0.0, 0.0, 100.0, 0.0, 0.0, NavParams(tau_max_s=tau_max_s))
    yaw = YawFilter(0.0)
    out, t = [], 0.0
    while t < t_end_s - 1e-9:
        hd = 0.05 * t if t < 20 else 1.0 + 0.08 * math.sin(0.2 * (t - 20)) * (t - 20)
        new = sim.step_vehicle(st, (10 * math.cos(hd), 10 * math.sin(hd), 0.0), lim, dt)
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
