"""Navigation: a small Kalman filter fusing GNSS fixes with IMU dead reckoning.

Horizontal state ``[x, y, vx, vy, bx, by]`` (ENU metres, m/s, body-frame accelerometer bias
m/s^2). Prediction integrates the measured specific force rotated to the world frame by the
yaw estimate, minus the bias::

    a_w = R(psi) (f_b - b),   v' = v + a_w dt,   p' = p + v dt + a_w dt^2 / 2

so the bias is observable while GNSS is healthy (it shows up as a velocity drift against the
fixes) and the filter coasts well through an outage. Yaw integrates the gyro, whose bias is
estimated while GNSS is nominal from the course over ground (``YawFilter``). Altitude has its own
``[z, vz, bz]`` filter with the same structure.

The GNSS monitor debounces the fix quality with hysteresis: ``bad_to_degrade`` consecutive
bad instants (no fix, a degraded/lost status, or a fix rejected by the innovation gate) make
the solution *degraded*; ``good_to_recover`` consecutive nominal fixes recover it. While
degraded the filter dead-reckons (degraded fixes only bound the position once the filter is
less certain than they are); ``dr_elapsed_s`` counts from the last usable fix (one that passed
the innovation gate, degraded or not) and ``dr_timed_out`` is raised past ``tau_max_s``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from agents.events import NavSolution

__all__ = ["GnssMonitor", "NavFilter", "NavParams", "NavState", "YawFilter"]


@dataclass(frozen=True)
class NavParams:
    """Noise and debounce parameters (consumer MEMS IMU, single-frequency GNSS)."""

    accel_noise_mps2: float = 0.05  # white specific-force noise per sample (1 sigma)
    accel_bias_walk_mps2_per_sqrt_s: float = 2e-4
    gnss_sigma_m: float = 1.5  # fallback horizontal 1-sigma when a fix carries none
    gnss_sigma_z_m: float = 3.0
    degraded_sigma_factor: float = 1.0  # the sim's receivers report their multipath in sigma
    gate_sigma: float = 5.0  # innovation gate (Mahalanobis radius)
    bad_to_degrade: int = 3
    good_to_recover: int = 5
    fix_timeout_s: float = 0.6  # no fix for this long counts as one bad instant
    tau_max_s: float = 30.0
    reset_after_rejects: int = 5  # consecutive gated-out nominal fixes before a re-init


#: One navigation solution: the filter emits the agent event itself (no copy in between).
NavState = NavSolution


class GnssMonitor:
    """Hysteresis on fix quality: not one bad fix, not one good fix, changes the verdict."""

    def __init__(self, params: NavParams) -> None:
        self.params = params
        self.degraded = False
        self._bad = 0
        self._good = 0

    def observe(self, good: bool) -> bool:
        """Record one instant (a fix, or a missing-fix timeout); returns the verdict."""
        if good:
            self._good += 1
            self._bad = 0
            if self.degraded and self._good >= self.params.good_to_recover:
                self.degraded = False
        else:
            self._bad += 1
            self._good = 0
            if not self.degraded and self._bad >= self.params.bad_to_degrade:
                self.degraded = True
        return self.degraded


class YawFilter:
    """Yaw and gyro bias: integrate the gyro, correct with the GNSS course over ground.

    The airframe's heading follows its direction of travel, so while GNSS is nominal and the
    vehicle moves faster than ``min_speed_mps`` the course from the GNSS velocity is a yaw
    measurement (1-sigma ``sigma_v / speed``). A two-state Kalman filter ``[yaw, bias]``
    learns the gyro bias from it, so the heading holds through an outage.
    """

    def __init__(
        self,
        yaw_rad: float,
        gyro_noise_radps: float = 2e-3,
        bias_walk: float = 2e-5,
        min_speed_mps: float = 3.0,
    ) -> None:
        self.x = np.array([float(yaw_rad), 0.0])
        self.P = np.diag([0.01, (2e-3) ** 2])
        self.q_gyro = gyro_noise_radps**2
        self.q_bias = bias_walk**2
        self.min_speed_mps = min_speed_mps
        self.max_turn_radps = 1.2
        self._rate = 0.0

    @property
    def yaw_rad(self) -> float:
        return float(self.x[0])

    def predict(self, gyro_z_radps: float, dt_s: float) -> None:
        self._rate = gyro_z_radps
        self.x[0] = _wrap(self.x[0] + (gyro_z_radps - self.x[1]) * dt_s)
        F = np.array([[1.0, -dt_s], [0.0, 1.0]])
        self.P = F @ self.P @ F.T + np.diag([self.q_gyro * dt_s, self.q_bias * dt_s])

    def update_course(self, vx_mps: float, vy_mps: float, sigma_v_mps: float) -> None:
        speed = math.hypot(vx_mps, vy_mps)
        if speed < self.min_speed_mps or abs(self._rate) > self.max_turn_radps:
            return  # slow, or turning hard: the heading may lag the course
        r = _wrap(math.atan2(vy_mps, vx_mps) - self.x[0])
        # Turning airframes lag their course a little: floor the measurement noise.
        R = max((sigma_v_mps / speed) ** 2, 0.01**2)
        S = self.P[0, 0] + R
        if r * r > 25.0 * S:
            return
        K = self.P[:, 0] / S
        self.x = self.x + K * r
        self.x[0] = _wrap(self.x[0])
        self.P = self.P - np.outer(K, self.P[0, :])


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


class NavFilter:
    """GNSS/IMU fusion for one vehicle. Time is an argument; nothing reads a clock.

    Parameters
    ----------
    x_m, y_m, z_m, yaw_rad : float
        Initial state (the launch point is surveyed, so the initial covariance is small).
    t_s : float
        Mission time of the initial state.
    """

    def __init__(
        self,
        x_m: float,
        y_m: float,
        z_m: float,
        yaw_rad: float,
        t_s: float = 0.0,
        params: NavParams = NavParams(),
    ) -> None:
        self.params = params
        self.t_s = t_s
        self.x = np.array([x_m, y_m, 0.0, 0.0, 0.0, 0.0])
        self.P = np.diag([1.0, 1.0, 0.1, 0.1, 0.05**2, 0.05**2])
        self.z = np.array([z_m, 0.0, 0.0])
        self.Pz = np.diag([1.0, 0.1, 0.05**2])
        self.yaw_rad = yaw_rad
        self.monitor = GnssMonitor(params)
        self.last_fix_s = t_s  # last usable fix (passed the gate)
        self.last_seen_fix_s = t_s  # last fix of any kind (for the missing-fix timeout)
        self.gnss_status = 0
        self._missing_mark_s = t_s
        self._rejected = 0
        self.resets = 0

    # ---- prediction -----------------------------------------------------------------------

    def predict(self, accel_body_mps2: np.ndarray, yaw_rad: float, dt_s: float) -> None:
        """Propagate by one IMU sample.

        Parameters
        ----------
        accel_body_mps2 : (3,) float64
            Specific force minus gravity in the body frame (x fwd, y left, z up), m/s^2.
        yaw_rad : float
            Yaw estimate for this sample (integrated gyro).
        dt_s : float
        """
        if dt_s <= 0:
            return
        self.yaw_rad = yaw_rad
        p = self.params
        c, s = math.cos(yaw_rad), math.sin(yaw_rad)
        R = np.array([[c, -s], [s, c]])
        f = np.asarray(accel_body_mps2, dtype=np.float64)
        a_w = R @ (f[:2] - self.x[4:6])
        dt2 = 0.5 * dt_s * dt_s
        self.x[0:2] += self.x[2:4] * dt_s + a_w * dt2
        self.x[2:4] += a_w * dt_s
        F = np.eye(6)
        F[0:2, 2:4] = np.eye(2) * dt_s
        F[0:2, 4:6] = -R * dt2
        F[2:4, 4:6] = -R * dt_s
        q_a = (p.accel_noise_mps2**2) * dt_s  # velocity random walk per step
        q_b = (p.accel_bias_walk_mps2_per_sqrt_s**2) * dt_s
        Q = np.diag([q_a * dt_s * dt_s / 3, q_a * dt_s * dt_s / 3, q_a, q_a, q_b, q_b])
        self.P = F @ self.P @ F.T + Q
        # Vertical channel.
        az = f[2] - self.z[2]
        self.z[0] += self.z[1] * dt_s + az * dt2
        self.z[1] += az * dt_s
        Fz = np.array([[1.0, dt_s, -dt2], [0.0, 1.0, -dt_s], [0.0, 0.0, 1.0]])
        self.Pz = Fz @ self.Pz @ Fz.T + np.diag([q_a * dt_s * dt_s / 3, q_a, q_b])
        self.t_s += dt_s

    # ---- GNSS -----------------------------------------------------------------------------

    def update_gnss(
        self,
        t_s: float,
        xyz_m: tuple[float, float, float] | None,
        status: int,
        sigma_m: float | None = None,
    ) -> None:
        """Fuse one GNSS instant. ``xyz_m=None`` means no fix this instant.

        ``status`` is the receiver's own quality flag (0 nominal, 1 degraded, 2 lost).
        """
        p = self.params
        if xyz_m is None:
            if t_s - self._missing_mark_s >= p.fix_timeout_s:
                self._missing_mark_s = t_s
                self.monitor.observe(False)
                self.gnss_status = 2 if t_s - self.last_seen_fix_s > 2 * p.fix_timeout_s else 1
            return
        self.last_seen_fix_s = t_s
        self._missing_mark_s = t_s
        self.gnss_status = int(status)
        sigma = float(sigma_m) if sigma_m else p.gnss_sigma_m
        if status != 0:
            sigma *= p.degraded_sigma_factor
        H = np.zeros((2, 6))
        H[0, 0] = H[1, 1] = 1.0
        r = np.asarray(xyz_m[:2], dtype=np.float64) - self.x[0:2]
        S = self.P[0:2, 0:2] + np.eye(2) * sigma**2
        m2 = float(r @ np.linalg.solve(S, r))
        accepted = m2 <= p.gate_sigma**2
        good = accepted and status == 0
        self.monitor.observe(good)
        if not accepted:
            self._rejected = self._rejected + 1 if status == 0 else 0
            if self._rejected >= self.params.reset_after_rejects:
                # Gate lock-out: a run of nominal fixes all disagreeing with us means we are
                # the ones who are wrong. Re-initialise the position on the fix.
                self.x[0:2] = np.asarray(xyz_m[:2], dtype=np.float64)
                self.P[0:2, :] = 0.0
                self.P[:, 0:2] = 0.0
                self.P[0, 0] = self.P[1, 1] = sigma**2
                self.P[2, 2] += 1.0
                self.P[3, 3] += 1.0
                self._rejected = 0
                self.resets += 1
            return
        self._rejected = 0
        self.last_fix_s = t_s  # a usable fix: we are not flying blind
        K = self.P @ H.T @ np.linalg.inv(S)
        if status != 0:
            # A degraded receiver's error is a wandering multipath bias (metres, changing over
            # tens of seconds). Fusing it as white noise would corrupt the velocity and bias
            # states through their correlation with position, so it only bounds the position,
            # and only once the filter's own uncertainty has grown past the fix's.
            if math.sqrt(0.5 * (self.P[0, 0] + self.P[1, 1])) < sigma:
                return
            K[2:, :] = 0.0
        self.x = self.x + K @ r
        IKH = np.eye(6) - K @ H  # Joseph form: valid for the restricted gain too
        self.P = IKH @ self.P @ IKH.T + (K * sigma**2) @ K.T
        self.P = 0.5 * (self.P + self.P.T)
        if status != 0:
            return
        # Altitude.
        sz = p.gnss_sigma_z_m
        rz = float(xyz_m[2]) - self.z[0]
        Sz = self.Pz[0, 0] + sz * sz
        if rz * rz <= (p.gate_sigma**2) * Sz:
            Kz = self.Pz[:, 0] / Sz
            self.z = self.z + Kz * rz
            self.Pz = self.Pz - np.outer(Kz, self.Pz[0, :])

    def update_velocity(self, vxy_mps: tuple[float, float], sigma_v_mps: float) -> None:
        """Fuse a GNSS velocity (Doppler) measurement; it makes the accelerometer bias
        observable within seconds."""
        H = np.zeros((2, 6))
        H[0, 2] = H[1, 3] = 1.0
        r = np.asarray(vxy_mps, dtype=np.float64) - self.x[2:4]
        S = self.P[2:4, 2:4] + np.eye(2) * sigma_v_mps**2
        if float(r @ np.linalg.solve(S, r)) > self.params.gate_sigma**2:
            return
        K = self.P @ H.T @ np.linalg.inv(S)
        self.x = self.x + K @ r
        self.P = (np.eye(6) - K @ H) @ self.P
        self.P = 0.5 * (self.P + self.P.T)

    # ---- output ---------------------------------------------------------------------------

    def solution(self, t_s: float) -> NavState:
        """The current estimate, with the debounced GNSS verdict and dead-reckoning timer."""
        degraded = self.monitor.degraded
        dr = max(0.0, t_s - self.last_fix_s) if degraded else 0.0
        sigma = math.sqrt(max(0.0, 0.5 * (self.P[0, 0] + self.P[1, 1])))
        return NavState(
            t_s=t_s,
            x_m=float(self.x[0]),
            y_m=float(self.x[1]),
            z_m=float(self.z[0]),
            vx_mps=float(self.x[2]),
            vy_mps=float(self.x[3]),
            vz_mps=float(self.z[1]),
            yaw_rad=float(self.yaw_rad),
            pos_sigma_m=sigma,
            gnss_status=int(self.gnss_status),
            gnss_degraded=degraded,
            dr_elapsed_s=dr,
            dr_timed_out=degraded and dr > self.params.tau_max_s,
        )
