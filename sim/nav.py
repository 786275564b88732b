"""Navigation sensors: GNSS with a degradation schedule, and a Kalibr-style MEMS IMU.

GNSS. Nominal fixes at ``gnss_rate_hz`` with white noise ``gnss_sigma_m`` per axis and a
slow sub-metre bias; *degraded* (multipath) fixes at ``gnss_degraded_rate_hz`` with larger
noise and a wandering bias of amplitude ``gnss_multipath_m`` (a sum of random slow
sinusoids, periods 15-90 s, so it is a pure function of time); *lost* gives no fix. The
schedule comes from the scenario's ``gnss_schedule``. Fix noise is seeded per epoch, so the
fix at an epoch does not depend on how often ``fix`` is called.

IMU. The continuous-time model Kalibr documents: for each axis, measurement =
truth + bias + white noise of density ``sigma`` (units/sqrt(Hz), discrete std
``sigma / sqrt(dt)``); the bias starts at a turn-on value (calibration residue) and performs
a random walk of density ``sigma_b`` (discrete step std ``sigma_b * sqrt(dt)``). Defaults are
consumer MEMS grade (Bosch BMI088 / TDK ICM-42688 class data-sheet densities, with a
calibration residue typical of a field-levelled autopilot), see :class:`ImuParams`.

Dead reckoning from a known start, per horizontal axis, then drifts with 1-sigma
(:meth:`ImuParams.dead_reckoning_sigma_m`)::

    sigma_p(t)^2 = (b0 t^2 / 2)^2 + sigma_a^2 t^3 / 3 + sigma_ba^2 t^5 / 20

dominated by the turn-on bias term: about 1.5 m after 10 s and 6 m after 20 s, i.e. ~t^2.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from .scenarios import Scenario
from .vehicle import VehicleState

__all__ = ["GRAVITY_MPS2", "Gnss", "GnssFix", "GnssStatus", "Imu", "ImuParams", "ImuSample"]

GRAVITY_MPS2 = 9.80665


class GnssStatus(enum.IntEnum):
    """Receiver status; values match ``codec.GnssStatus``."""

    NOMINAL = 0
    DEGRADED = 1
    LOST = 2


@dataclass(frozen=True)
class GnssFix:
    """One GNSS fix in world ENU metres, with the receiver's own 1-sigma horizontal estimate."""

    t_s: float
    x_m: float
    y_m: float
    z_m: float
    vx_mps: float
    vy_mps: float
    status: GnssStatus
    sigma_m: float


class Gnss:
    """Seeded GNSS receiver following the scenario's degradation schedule."""

    def __init__(self, scenario: Scenario, seed: int = 0) -> None:
        self.scenario = scenario
        self.seed = int(seed)
        rng = np.random.default_rng([self.seed & 0xFFFFFFFF, 0x6A55])
        self._mp_period = rng.uniform(15.0, 90.0, (2, 4))
        self._mp_phase = rng.uniform(0, 2 * math.pi, (2, 4))
        w = rng.uniform(0.5, 1.0, (2, 4))
        self._mp_weight = w / np.sqrt((w**2).sum(axis=1, keepdims=True) / 2.0)  # RMS 1
        self._slow_period = rng.uniform(60.0, 240.0, (3, 2))
        self._slow_phase = rng.uniform(0, 2 * math.pi, (3, 2))
        self._last: tuple[str, int] | None = None

    def status(self, t_s: float) -> GnssStatus:
        """Scheduled receiver status at ``t_s``."""
        return GnssStatus[self.scenario.gnss_status_name(t_s).upper()]

    def multipath_bias_m(self, t_s: float) -> np.ndarray:
        """Horizontal multipath bias (2,) m while degraded (RMS ``gnss_multipath_m``)."""
        s = np.sin(2 * math.pi * t_s / self._mp_period + self._mp_phase)
        return self.scenario.gnss_multipath_m * (self._mp_weight * s).sum(axis=1)

    def _slow_bias_m(self, t_s: float) -> np.ndarray:
        s = np.sin(2 * math.pi * t_s / self._slow_period + self._slow_phase)
        return 0.3 * s.sum(axis=1)

    def fix(self, true_state: VehicleState, t_s: float) -> GnssFix | None:
        """The fix of the receiver epoch that starts at or before ``t_s``, once; else None.

        Returns None while lost, and between epochs (nominal rate ``gnss_rate_hz``,
        degraded ``gnss_degraded_rate_hz``).
        """
        scn = self.scenario
        status = self.status(t_s)
        if status is GnssStatus.LOST:
            self._last = None
            return None
        degraded = status is GnssStatus.DEGRADED
        rate = scn.gnss_degraded_rate_hz if degraded else scn.gnss_rate_hz
        epoch = math.floor(t_s * rate + 1e-9)
        key = (status.name, epoch)
        if self._last == key:
            return None
        self._last = key
        rng = np.random.default_rng(
            [self.seed & 0xFFFFFFFF, 0x6F1C, int(degraded), epoch & 0xFFFFFFFF]
        )
        sigma = scn.gnss_degraded_sigma_m if degraded else scn.gnss_sigma_m
        noise = rng.standard_normal(5)
        bias = self._slow_bias_m(t_s)
        if degraded:
            bias[:2] += self.multipath_bias_m(t_s)
        vel_sigma = 0.4 if degraded else 0.08
        reported = math.hypot(sigma, float(np.hypot(*bias[:2]))) if degraded else sigma
        return GnssFix(
            t_s=float(t_s),
            x_m=true_state.x_m + bias[0] + sigma * noise[0],
            y_m=true_state.y_m + bias[1] + sigma * noise[1],
            z_m=true_state.z_m + bias[2] + 2.0 * sigma * noise[2],
            vx_mps=true_state.vx_mps + vel_sigma * noise[3],
            vy_mps=true_state.vy_mps + vel_sigma * noise[4],
            status=status,
            sigma_m=float(reported),
        )


@dataclass(frozen=True)
class ImuParams:
    """Kalibr-style IMU noise parameters, per axis (defaults: consumer MEMS).

    Attributes
    ----------
    accel_noise_density : float
        m/s^2/sqrt(Hz); 2.0e-3 is about 200 micro-g/sqrt(Hz) (BMI088: 175-190).
    accel_random_walk : float
        m/s^3/sqrt(Hz); bias instability of a few hundred micro-g over minutes.
    accel_turn_on_bias : float
        m/s^2, 1 sigma; residue after field levelling/calibration (~3 milli-g).
    gyro_noise_density : float
        rad/s/sqrt(Hz); 2.5e-4 is 0.014 deg/s/sqrt(Hz).
    gyro_random_walk : float
        rad/s^2/sqrt(Hz).
    gyro_turn_on_bias : float
        rad/s, 1 sigma; 1.7e-3 is 0.1 deg/s.
    """

    accel_noise_density: float = 2.0e-3
    accel_random_walk: float = 3.0e-4
    accel_turn_on_bias: float = 0.03
    gyro_noise_density: float = 2.5e-4
    gyro_random_walk: float = 2.0e-5
    gyro_turn_on_bias: float = 1.7e-3

    def dead_reckoning_sigma_m(self, t_s: float) -> float:
        """Predicted 1-sigma position error per horizontal axis after ``t_s`` of pure IMU."""
        t = float(t_s)
        return math.sqrt(
            (0.5 * self.accel_turn_on_bias * t * t) ** 2
            + self.accel_noise_density**2 * t**3 / 3.0
            + self.accel_random_walk**2 * t**5 / 20.0
        )


@dataclass(frozen=True)
class ImuSample:
    """One IMU output: specific force (3,) m/s^2 and angular rate (3,) rad/s."""

    accel_mps2: np.ndarray
    gyro_radps: np.ndarray
    dt_s: float


class Imu:
    """Seeded IMU: draws its turn-on biases at construction, then one sample per ``measure``."""

    def __init__(self, seed: int = 0, params: ImuParams | None = None) -> None:
        self.params = params or ImuParams()
        self._rng = np.random.default_rng([int(seed) & 0xFFFFFFFF, 0x1A0])
        p = self.params
        self.accel_bias_mps2 = p.accel_turn_on_bias * self._rng.standard_normal(3)
        self.gyro_bias_radps = p.gyro_turn_on_bias * self._rng.standard_normal(3)

    def measure(
        self,
        true_accel_mps2: np.ndarray | tuple[float, float, float],
        true_yaw_rate_radps: float,
        dt_s: float,
        *,
        yaw_rad: float | None = None,
    ) -> ImuSample:
        """Sample the IMU over a step ``dt_s``.

        Parameters
        ----------
        true_accel_mps2 : (3,) float
            Kinematic acceleration in world ENU (m/s^2).
        true_yaw_rate_radps : float
            True yaw rate (rad/s); roll/pitch rates are taken as zero (level flight).
        yaw_rad : float, optional
            When given, the output is in the body frame (x forward, y left, z up); otherwise
            in a level, north-aligned frame (ENU axes).

        Returns
        -------
        ImuSample
            Specific force ``a - g`` (reads +9.81 m/s^2 on z at rest) plus bias and noise,
            and angular rate plus bias and noise.
        """
        if not dt_s > 0:
            raise ValueError(f"Imu.measure: dt_s must be > 0, got {dt_s!r}")
        p = self.params
        rng = self._rng
        f = np.asarray(true_accel_mps2, dtype=np.float64).reshape(3) + np.array(
            [0.0, 0.0, GRAVITY_MPS2]
        )
        if yaw_rad is not None:
            c, s = math.cos(yaw_rad), math.sin(yaw_rad)
            f = np.array([c * f[0] + s * f[1], -s * f[0] + c * f[1], f[2]])
        sq = math.sqrt(dt_s)
        self.accel_bias_mps2 = (
            self.accel_bias_mps2 + p.accel_random_walk * sq * rng.standard_normal(3)
        )
        self.gyro_bias_radps = self.gyro_bias_radps + p.gyro_random_walk * sq * rng.standard_normal(
            3
        )
        accel = f + self.accel_bias_mps2 + (p.accel_noise_density / sq) * rng.standard_normal(3)
        omega = np.array([0.0, 0.0, float(true_yaw_rate_radps)])
        gyro = omega + self.gyro_bias_radps + (p.gyro_noise_density / sq) * rng.standard_normal(3)
        return ImuSample(accel_mps2=accel, gyro_radps=gyro, dt_s=float(dt_s))
