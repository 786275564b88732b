"""Navigation: a small Kalman filter fusing GNSS fixes with IMU dead reckoning.

Horizontal filter (``NavFilter``), state and units::

    x = [px, py, vx, vy, bx, by, psi, bg]   ENU m, ENU m/s, body-frame accelerometer bias
                                            m/s^2, heading rad (CCW from east), gyro bias rad/s

The accelerometer bias lives in the body frame (x forward, y left) because it is fixed in the
sensor while the vehicle turns. The gyro reaches the filter as the integrated yaw of
``YawFilter`` (its change over a sample is the sample's gyro increment ``dpsi_g``). Prediction,
one IMU sample of ``dt`` s with specific force ``f`` (body, gravity removed) rotated by the
heading ``psi`` at the start of the sample (the frame the strapdown IMU measured it in)::

    a_w = R(psi) (f - b),   p' = p + v dt + a_w dt^2/2,   v' = v + a_w dt,
    psi' = psi + dpsi_g - bg dt,   b' = b + w_b,   bg' = bg + w_g

    F = [[I, I dt, -R dt^2/2, J a_w dt^2/2,  0  ],     J = [[0, -1], [1, 0]]
         [0, I,    -R dt,     J a_w dt,      0  ],     (J a_w = d a_w / d psi)
         [0, 0,     I,        0,             0  ],
         [0, 0,     0,        1,           -dt  ],
         [0, 0,     0,        0,             1  ]]
    Q = diag(q_a dt^3/3 I, q_a dt I, q_b dt I, q_w dt, q_g dt)
        q_a = accel_noise^2 (m/s^2)^2/Hz, q_b = accel_bias_walk^2 (m/s^2)^2/s,
        q_w = gyro_noise^2 (rad/s)^2/Hz,  q_g = gyro_bias_walk^2 (rad/s)^2/s

Initial covariance: position 1 m^2 (surveyed launch point), velocity
``initial_speed_sigma_mps^2``, accelerometer bias ``accel_bias_sigma_mps2^2`` per axis (the IMU's
turn-on residue), heading ``yaw_sigma_rad^2`` (surveyed), gyro bias ``gyro_bias_sigma_radps^2``.
Measurements::

    GNSS position   z = [px, py]                   H = [I 0 0 0 0]  R = sigma_fix^2 I   (m^2)
    GNSS velocity   z = [vx, vy]                   H = [0 I 0 0 0]  R = sigma_v^2 I (m^2/s^2)
    heading constraint  z = 0 = -sin(psi) vx + cos(psi) vy          R = nhc_sigma_mps^2
                        H = [0, -sin psi, cos psi, 0, -(cos psi vx + sin psi vy), 0]

The last one is a pseudo-measurement: the airframe's heading follows its direction of travel,
so the velocity across the body is zero while the vehicle moves faster than
``nhc_min_speed_mps`` and turns slower than ``nhc_max_yaw_rate_radps``. With the heading in the
state it does three things. While GNSS gives the velocity it is the course-over-ground update
of the heading. It ties the heading the gyro integrates to the direction of travel the
accelerometer integrates, so the lateral accelerometer bias and the gyro bias are calibrated
against each other (a turn at speed ``V`` reads ``V (w - bg) = f_y - b_y``) as well as against
the fixes. Through an outage it keeps the velocity along the heading, so the lateral
accelerometer bias cannot build up a lateral velocity, and it keeps calibrating the gyro bias
against the accelerometers. What remains through an outage is the heading error the residual
gyro bias builds, times the distance flown, and the along-track bias residue.
``NavParams(estimate_accel_bias=False, estimate_gyro_bias=False)`` freezes the biases at zero
(the baseline).

``YawFilter`` integrates the gyro for ``NavFilter``; with ``course_aiding=True`` it is the
previous standalone two-state heading filter (course-over-ground updates, gyro bias), whose
course corrections must then not be fed to a ``NavFilter``. Altitude has its own
``[z, vz, bz]`` filter with the same structure, corrected by nominal GNSS heights only.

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
    """Noise, calibration and debounce parameters (consumer MEMS IMU, single-frequency GNSS).

    Attributes
    ----------
    accel_noise_mps2_per_sqrt_hz : float
        White specific-force noise density of the model, m/s^2/sqrt(Hz): the IMU's (about
        2e-3) plus room for the discretisation and the yaw error.
    accel_bias_walk_mps2_per_sqrt_s : float
        Accelerometer bias random walk, m/s^2/sqrt(s).
    accel_bias_sigma_mps2 : float
        Initial 1-sigma of the accelerometer bias per axis (turn-on residue), m/s^2.
    estimate_accel_bias : bool
        False freezes the bias states at zero (no calibration: the baseline).
    initial_speed_sigma_mps : float
        Initial 1-sigma of each velocity axis, m/s.
    nhc_sigma_mps : float
        1-sigma of the heading constraint (no velocity across the body), m/s; 0 disables it.
    nhc_min_speed_mps, nhc_max_yaw_rate_radps : float
        The constraint applies above this speed and below this turn rate (the heading lags
        the course in hard turns and means nothing when hovering).
    gyro_noise_radps_per_sqrt_hz, gyro_bias_walk_radps_per_sqrt_s : float
        Gyro white-noise density (rad/s/sqrt(Hz)) and bias random walk (rad/s/sqrt(s)) of the
        model: the sim IMU's 2.5e-4 and 2e-5, the first with a little room.
    gyro_bias_sigma_radps, yaw_sigma_rad : float
        Initial 1-sigma of the gyro bias (turn-on residue, the sim's 1.7e-3) and of the
        launch heading (surveyed).
    estimate_gyro_bias : bool
        False freezes the gyro bias at zero (no calibration: the baseline).
    """

    accel_noise_mps2_per_sqrt_hz: float = 5e-3
    accel_bias_walk_mps2_per_sqrt_s: float = 3e-4
    accel_bias_sigma_mps2: float = 0.03
    estimate_accel_bias: bool = True
    initial_speed_sigma_mps: float = 0.3
    nhc_sigma_mps: float = 0.05
    nhc_min_speed_mps: float = 3.0
    nhc_max_yaw_rate_radps: float = 0.5
    gyro_noise_radps_per_sqrt_hz: float = 3e-4
    gyro_bias_walk_radps_per_sqrt_s: float = 2e-5
    gyro_bias_sigma_radps: float = 2e-3
    estimate_gyro_bias: bool = True
    yaw_sigma_rad: float = 0.005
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
    """Integrate the gyro; optionally (``course_aiding``) correct it with the GNSS course.

    By default this is the gyro integrator ``NavFilter`` takes its gyro increments from:
    ``NavFilter`` estimates the heading and the gyro bias with the velocity and the
    accelerometer bias, and its solution carries the heading. ``update_course`` is then a no-op
    (a course correction here would reach ``NavFilter`` as a spurious rotation).

    With ``course_aiding=True`` it is a standalone heading filter. The airframe's heading
    follows its direction of travel, so while GNSS is nominal and the vehicle moves faster than
    ``min_speed_mps`` the course from the GNSS velocity is a yaw measurement, and a two-state
    Kalman filter learns the gyro bias from it::

        x = [psi, b_g]                      rad, rad/s
        psi' = psi + (w_m - b_g) dt         F = [[1, -dt], [0, 1]]
        Q = diag(q_w dt, q_b dt)            q_w = gyro_noise^2 (rad/s)^2/Hz, q_b = bias_walk^2
        z = atan2(vy, vx)                   H = [1, 0], R = max((sigma_v / speed)^2, 0.01^2) rad^2

    Parameters
    ----------
    yaw_rad : float
        Launch heading (surveyed: 1-sigma ``yaw_sigma_rad``).
    gyro_noise_radps_per_sqrt_hz : float
        Gyro white-noise density of the model, rad/s/sqrt(Hz).
    bias_walk_radps_per_sqrt_s : float
        Gyro bias random walk, rad/s/sqrt(s).
    min_speed_mps : float
        Slowest ground speed whose course is taken as the heading.
    yaw_sigma_rad, gyro_bias_sigma_radps : float
        Initial 1-sigma of the heading and of the gyro bias (turn-on residue).
    estimate_bias : bool
        False freezes the gyro bias at zero (no calibration: the baseline).
    course_aiding : bool
        Fuse ``update_course`` (standalone use only, see above).
    """

    def __init__(
        self,
        yaw_rad: float,
        gyro_noise_radps_per_sqrt_hz: float = 3e-4,
        bias_walk_radps_per_sqrt_s: float = 2e-5,
        min_speed_mps: float = 3.0,
        yaw_sigma_rad: float = 0.005,
        gyro_bias_sigma_radps: float = 2e-3,
        estimate_bias: bool = True,
        course_aiding: bool = False,
    ) -> None:
        self.course_aiding = course_aiding
        self.x = np.array([float(yaw_rad), 0.0])
        bias_var = gyro_bias_sigma_radps**2 if estimate_bias else 0.0
        self.P = np.diag([yaw_sigma_rad**2, bias_var])
        self.q_gyro = gyro_noise_radps_per_sqrt_hz**2
        self.q_bias = bias_walk_radps_per_sqrt_s**2 if estimate_bias else 0.0
        self.min_speed_mps = min_speed_mps
        self.max_turn_radps = 1.2
        self._rate = 0.0

    @property
    def yaw_rad(self) -> float:
        """Heading estimate, rad (CCW from east)."""
        return float(self.x[0])

    @property
    def gyro_bias_radps(self) -> float:
        """Gyro (z) bias estimate, rad/s."""
        return float(self.x[1])

    def predict(self, gyro_z_radps: float, dt_s: float) -> None:
        """Integrate one gyro sample (rad/s) over ``dt_s``."""
        self._rate = gyro_z_radps
        self.x[0] = _wrap(self.x[0] + (gyro_z_radps - self.x[1]) * dt_s)
        F = np.array([[1.0, -dt_s], [0.0, 1.0]])
        self.P = F @ self.P @ F.T + np.diag([self.q_gyro * dt_s, self.q_bias * dt_s])

    def update_course(self, vx_mps: float, vy_mps: float, sigma_v_mps: float) -> None:
        """Fuse the course of a nominal GNSS velocity (m/s, 1-sigma ``sigma_v_mps``); a no-op
        unless ``course_aiding`` (``NavFilter`` estimates the heading and gyro bias itself)."""
        if not self.course_aiding:
            return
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
        v_var = params.initial_speed_sigma_mps**2
        b_var = params.accel_bias_sigma_mps2**2 if params.estimate_accel_bias else 0.0
        bg_var = params.gyro_bias_sigma_radps**2 if params.estimate_gyro_bias else 0.0
        self.x = np.array([x_m, y_m, 0.0, 0.0, 0.0, 0.0, _wrap(yaw_rad), 0.0])
        self.P = np.diag([1.0, 1.0, v_var, v_var, b_var, b_var, params.yaw_sigma_rad**2, bg_var])
        self.z = np.array([z_m, 0.0, 0.0])
        self.Pz = np.diag([1.0, v_var, b_var])
        self._yaw_in_rad = yaw_rad  # the integrated gyro at the last predict
        self.monitor = GnssMonitor(params)
        self.last_fix_s = t_s  # last usable fix (passed the gate)
        self.last_seen_fix_s = t_s  # last fix of any kind (for the missing-fix timeout)
        self.gnss_status = 0
        self._missing_mark_s = t_s
        self._rejected = 0
        self.resets = 0

    @property
    def accel_bias_body_mps2(self) -> np.ndarray:
        """Estimated accelerometer bias ``(bx, by, bz)``, body frame, m/s^2."""
        return np.array([self.x[4], self.x[5], self.z[2]])

    # ---- prediction -----------------------------------------------------------------------

    def predict(self, accel_body_mps2: np.ndarray, yaw_rad: float, dt_s: float) -> None:
        """Propagate by one IMU sample.

        Parameters
        ----------
        accel_body_mps2 : (3,) float64
            Specific force minus gravity in the body frame (x fwd, y left, z up), m/s^2.
        yaw_rad : float
            The integrated gyro at the end of this sample (``YawFilter.yaw_rad``, rad): its
            change since the previous call is the sample's gyro increment. The sample is
            rotated with the heading estimate at its start (the strapdown IMU measured it in
            the body frame of the sample's start).
        dt_s : float
            Sample period, s.
        """
        if dt_s <= 0:
            return
        f = np.asarray(accel_body_mps2, dtype=np.float64)
        dpsi_gyro_rad = _wrap(yaw_rad - self._yaw_in_rad)
        self._yaw_in_rad = yaw_rad
        self._predict_horizontal(f[:2], dpsi_gyro_rad, dt_s)
        self._predict_vertical(float(f[2]), dt_s)
        self.t_s += dt_s
        self._heading_constraint(dpsi_gyro_rad / dt_s)

    @property
    def yaw_rad(self) -> float:
        """Heading estimate, rad (CCW from east)."""
        return float(self.x[6])

    @property
    def gyro_bias_radps(self) -> float:
        """Gyro (z) bias estimate of the integrated yaw fed to :meth:`predict`, rad/s."""
        return float(self.x[7])

    def _q_bias(self, dt_s: float) -> float:
        p = self.params
        return (p.accel_bias_walk_mps2_per_sqrt_s**2) * dt_s if p.estimate_accel_bias else 0.0

    def _predict_horizontal(
        self, f_body_mps2: np.ndarray, dpsi_gyro_rad: float, dt_s: float
    ) -> None:
        p = self.params
        yaw = float(self.x[6])
        c, s = math.cos(yaw), math.sin(yaw)
        R = np.array([[c, -s], [s, c]])
        a_w = R @ (f_body_mps2 - self.x[4:6])
        da_dpsi = np.array([-a_w[1], a_w[0]])  # d(R(psi) f)/d(psi)
        dt2 = 0.5 * dt_s * dt_s
        self.x[0:2] += self.x[2:4] * dt_s + a_w * dt2
        self.x[2:4] += a_w * dt_s
        self.x[6] = _wrap(yaw + dpsi_gyro_rad - self.x[7] * dt_s)
        F = np.eye(8)
        F[0:2, 2:4] = np.eye(2) * dt_s
        F[0:2, 4:6] = -R * dt2
        F[2:4, 4:6] = -R * dt_s
        F[0:2, 6] = da_dpsi * dt2
        F[2:4, 6] = da_dpsi * dt_s
        F[6, 7] = -dt_s
        q_a = (p.accel_noise_mps2_per_sqrt_hz**2) * dt_s  # velocity random walk
        q_b = self._q_bias(dt_s)
        q_w = (p.gyro_noise_radps_per_sqrt_hz**2) * dt_s
        q_bg = (p.gyro_bias_walk_radps_per_sqrt_s**2) * dt_s if p.estimate_gyro_bias else 0.0
        Q = np.diag([q_a * dt_s * dt_s / 3, q_a * dt_s * dt_s / 3, q_a, q_a, q_b, q_b, q_w, q_bg])
        self.P = F @ self.P @ F.T + Q

    def _predict_vertical(self, f_up_mps2: float, dt_s: float) -> None:
        dt2 = 0.5 * dt_s * dt_s
        az = f_up_mps2 - self.z[2]
        self.z[0] += self.z[1] * dt_s + az * dt2
        self.z[1] += az * dt_s
        Fz = np.array([[1.0, dt_s, -dt2], [0.0, 1.0, -dt_s], [0.0, 0.0, 1.0]])
        q_a = (self.params.accel_noise_mps2_per_sqrt_hz**2) * dt_s
        Qz = np.diag([q_a * dt_s * dt_s / 3, q_a, self._q_bias(dt_s)])
        self.Pz = Fz @ self.Pz @ Fz.T + Qz

    def _heading_constraint(self, yaw_rate_radps: float) -> None:
        """Fuse ``0 = -sin(psi) vx + cos(psi) vy`` (no velocity across the body)."""
        p = self.params
        vx, vy, yaw = float(self.x[2]), float(self.x[3]), float(self.x[6])
        if p.nhc_sigma_mps <= 0 or math.hypot(vx, vy) < p.nhc_min_speed_mps:
            return
        if abs(yaw_rate_radps) > p.nhc_max_yaw_rate_radps:
            return  # turning hard: the heading lags the course
        c, s = math.cos(yaw), math.sin(yaw)
        H = np.zeros(8)
        H[2], H[3], H[6] = -s, c, -(c * vx + s * vy)
        r = s * vx - c * vy
        PHt = self.P @ H
        S = float(H @ PHt) + p.nhc_sigma_mps**2
        if r * r > (p.gate_sigma**2) * S:
            return
        K = PHt / S
        self.x = self.x + K * r
        self.x[6] = _wrap(self.x[6])
        self.P = self.P - np.outer(K, PHt)
        self.P = 0.5 * (self.P + self.P.T)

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
        H = np.zeros((2, 8))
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
        self.x[6] = _wrap(self.x[6])
        IKH = np.eye(8) - K @ H  # Joseph form: valid for the restricted gain too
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
        H = np.zeros((2, 8))
        H[0, 2] = H[1, 3] = 1.0
        r = np.asarray(vxy_mps, dtype=np.float64) - self.x[2:4]
        S = self.P[2:4, 2:4] + np.eye(2) * sigma_v_mps**2
        if float(r @ np.linalg.solve(S, r)) > self.params.gate_sigma**2:
            return
        K = self.P @ H.T @ np.linalg.inv(S)
        self.x = self.x + K @ r
        self.P = (np.eye(8) - K @ H) @ self.P
        self.x[6] = _wrap(self.x[6])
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
