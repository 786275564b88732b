"""GNSS schedule, noise and rates; IMU dead-reckoning drift at the documented rate."""

from __future__ import annotations

import math

import numpy as np
import pytest

import sim


def _fixes(gnss, t0, t1, dt=0.02, state=None):
    state = state or sim.VehicleState(10.0, -5.0, 100.0)
    out = []
    for t in np.arange(t0, t1, dt):
        f = gnss.fix(state, float(t))
        if f is not None:
            out.append(f)
    return out


def test_nominal_gnss_rate_and_noise():
    scn = sim.scenario("calm")
    fixes = _fixes(sim.Gnss(scn, seed=1), 0.0, 40.0)
    assert len(fixes) == pytest.approx(40.0 * scn.gnss_rate_hz, abs=1)
    err = np.array([[f.x_m - 10.0, f.y_m + 5.0] for f in fixes])
    assert 0.8 * scn.gnss_sigma_m < err.std() < 1.3 * scn.gnss_sigma_m
    assert np.abs(err.mean(axis=0)).max() < 1.0
    assert all(f.status is sim.GnssStatus.NOMINAL for f in fixes)


def test_outage_schedule_degrades_then_loses_then_recovers():
    scn = sim.scenario("gps-outage")
    gnss = sim.Gnss(scn, seed=2)
    assert gnss.status(5.0) is sim.GnssStatus.NOMINAL
    assert gnss.status(15.0) is sim.GnssStatus.DEGRADED
    assert gnss.status(30.0) is sim.GnssStatus.LOST
    assert gnss.status(55.0) is sim.GnssStatus.NOMINAL
    degraded = _fixes(gnss, 10.0, 20.0)
    lost = _fixes(gnss, 20.0, 40.0)
    nominal = _fixes(gnss, 50.0, 60.0)
    assert lost == []
    assert len(degraded) == pytest.approx(10 * scn.gnss_degraded_rate_hz, abs=1)
    assert len(nominal) == pytest.approx(10 * scn.gnss_rate_hz, abs=1)
    assert all(f.status is sim.GnssStatus.DEGRADED for f in degraded)
    assert int(sim.GnssStatus.LOST) == 2  # same values as codec.GnssStatus


def test_degraded_gnss_has_a_wandering_multipath_bias():
    scn = sim.scenario("calm", gnss_schedule=((0.0, 600.0, "degraded"),))
    gnss = sim.Gnss(scn, seed=3)
    fixes = _fixes(gnss, 0.0, 600.0, dt=0.5)
    err = np.array([[f.x_m - 10.0, f.y_m + 5.0] for f in fixes])
    rms = float(np.sqrt((err**2).sum(axis=1).mean()))
    assert rms > 2.0 * scn.gnss_sigma_m
    # The bias wanders: it is correlated over seconds but not constant over minutes.
    bias = np.array([gnss.multipath_bias_m(t) for t in np.arange(0, 600, 1.0)])
    assert np.abs(np.diff(bias, axis=0)).max() < 3.0
    assert bias.std(axis=0).min() > 0.3 * scn.gnss_multipath_m
    assert all(f.sigma_m > scn.gnss_sigma_m for f in fixes)


def test_gnss_fix_noise_depends_on_epoch_not_call_pattern():
    scn = sim.scenario("calm")
    a = _fixes(sim.Gnss(scn, seed=4), 0.0, 5.0, dt=0.01)
    b = _fixes(sim.Gnss(scn, seed=4), 0.0, 5.0, dt=0.05)
    assert [(f.x_m, f.y_m) for f in a] == [(f.x_m, f.y_m) for f in b]


def _dead_reckon(seed, duration_s, dt_s, checkpoints):
    imu = sim.Imu(seed)
    pos = np.zeros(2)
    vel = np.zeros(2)
    errs = {}
    steps = round(duration_s / dt_s)
    marks = {round(c / dt_s): c for c in checkpoints}
    for k in range(1, steps + 1):
        s = imu.measure((0.0, 0.0, 0.0), 0.0, dt_s)
        acc = s.accel_mps2[:2]  # level frame; the vehicle is at rest
        vel += acc * dt_s
        pos += vel * dt_s
        if k in marks:
            errs[marks[k]] = pos.copy()
    return errs


def test_imu_dead_reckoning_error_grows_at_the_documented_rate():
    params = sim.ImuParams()
    checkpoints = (10.0, 20.0, 40.0)
    runs = [_dead_reckon(seed, 40.0, 0.05, checkpoints) for seed in range(150)]
    for t in checkpoints:
        e = np.array([r[t] for r in runs])
        rms_axis = float(np.sqrt((e**2).mean()))
        predicted = params.dead_reckoning_sigma_m(t)
        assert 0.75 * predicted < rms_axis < 1.3 * predicted, (t, rms_axis, predicted)
    # Metres after tens of seconds, growing about as t^2.
    assert 1.0 < params.dead_reckoning_sigma_m(20.0) < 20.0
    slope = math.log(
        params.dead_reckoning_sigma_m(40.0) / params.dead_reckoning_sigma_m(10.0)
    ) / math.log(4)
    assert 1.8 < slope < 2.2


def test_imu_reads_gravity_at_rest_and_rotates_into_body_frame():
    imu = sim.Imu(seed=1, params=sim.ImuParams(0, 0, 0, 0, 0, 0))
    s = imu.measure((1.0, 0.0, 0.0), 0.2, 0.01, yaw_rad=math.pi / 2)
    np.testing.assert_allclose(s.accel_mps2, [0.0, -1.0, sim.GRAVITY_MPS2], atol=1e-12)
    np.testing.assert_allclose(s.gyro_radps, [0.0, 0.0, 0.2], atol=1e-12)
    with pytest.raises(ValueError, match="dt_s"):
        imu.measure((0, 0, 0), 0.0, 0.0)
