"""Point-mass vehicle kinematics with speed, acceleration, turn-rate and climb limits.

The model suits a small multirotor (or, with a low turn rate, a fixed-wing in coordinated
turns): the commanded velocity is clipped to ``v_max_mps``; the horizontal velocity vector
turns at most ``yaw_rate_max_radps`` while moving and changes by at most ``a_max_mps2``;
vertical speed is clipped to ``climb_max_mps`` with the same acceleration limit; yaw follows
the direction of travel. :func:`altitude_hold_vz` is the vertical command that holds a height.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["VehicleLimits", "VehicleState", "altitude_hold_vz", "step_vehicle"]


@dataclass(frozen=True)
class VehicleLimits:
    """Kinematic limits (defaults: a small quadrotor)."""

    v_max_mps: float = 15.0
    a_max_mps2: float = 4.0
    yaw_rate_max_radps: float = math.radians(90.0)
    climb_max_mps: float = 3.0

    def __post_init__(self) -> None:
        for name in ("v_max_mps", "a_max_mps2", "yaw_rate_max_radps", "climb_max_mps"):
            if not getattr(self, name) > 0:
                raise ValueError(f"VehicleLimits.{name} must be > 0, got {getattr(self, name)!r}")


@dataclass(frozen=True)
class VehicleState:
    """World ENU position (m), velocity (m/s) and yaw (rad, CCW from east)."""

    x_m: float
    y_m: float
    z_m: float
    vx_mps: float = 0.0
    vy_mps: float = 0.0
    vz_mps: float = 0.0
    yaw_rad: float = 0.0

    @property
    def speed_mps(self) -> float:
        """Horizontal speed."""
        return math.hypot(self.vx_mps, self.vy_mps)


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def altitude_hold_vz(state: VehicleState, alt_target_m: float, *, kp_per_s: float = 0.8) -> float:
    """Vertical velocity command that holds ``alt_target_m`` (proportional, m/s)."""
    return kp_per_s * (alt_target_m - state.z_m)


def step_vehicle(
    state: VehicleState,
    cmd_v_mps: tuple[float, float, float] | np.ndarray,
    limits: VehicleLimits,
    dt_s: float,
) -> VehicleState:
    """Advance the point mass by ``dt_s`` towards the commanded velocity ``(vx, vy, vz)``.

    Pure: returns a new state. Position integrates the mean of old and new velocity.
    """
    if not dt_s > 0:
        raise ValueError(f"step_vehicle: dt_s must be > 0, got {dt_s!r}")
    cvx, cvy, cvz = (float(c) for c in cmd_v_mps)
    if not all(math.isfinite(c) for c in (cvx, cvy, cvz)):
        raise ValueError(f"step_vehicle: command must be finite, got {cmd_v_mps!r}")
    # Clip the command to the speed and climb envelope.
    sp = math.hypot(cvx, cvy)
    if sp > limits.v_max_mps:
        cvx, cvy = cvx * limits.v_max_mps / sp, cvy * limits.v_max_mps / sp
        sp = limits.v_max_mps
    cvz = min(max(cvz, -limits.climb_max_mps), limits.climb_max_mps)

    vx, vy = state.vx_mps, state.vy_mps
    cur = math.hypot(vx, vy)
    # Turn-rate limit on the direction of travel while moving, whatever speed is asked for
    # (a slow command at 90 degrees must not swing the course faster than the airframe can).
    if cur > 0.5 and sp > 1e-9:
        hd_cur = math.atan2(vy, vx)
        turn = _wrap(math.atan2(cvy, cvx) - hd_cur)
        max_turn = limits.yaw_rate_max_radps * dt_s
        if abs(turn) > max_turn:
            hd = hd_cur + math.copysign(max_turn, turn)
            cvx, cvy = sp * math.cos(hd), sp * math.sin(hd)
    # Acceleration limit on the whole velocity change.
    dvx, dvy, dvz = cvx - vx, cvy - vy, cvz - state.vz_mps
    dv = math.sqrt(dvx * dvx + dvy * dvy + dvz * dvz)
    max_dv = limits.a_max_mps2 * dt_s
    if dv > max_dv:
        s = max_dv / dv
        dvx, dvy, dvz = dvx * s, dvy * s, dvz * s
    nvx, nvy, nvz = vx + dvx, vy + dvy, state.vz_mps + dvz
    nx = state.x_m + 0.5 * (vx + nvx) * dt_s
    ny = state.y_m + 0.5 * (vy + nvy) * dt_s
    nz = state.z_m + 0.5 * (state.vz_mps + nvz) * dt_s
    if nz < 0.0:
        nz, nvz = 0.0, max(nvz, 0.0)
    # Yaw follows the direction of travel, rate-limited.
    yaw = state.yaw_rad
    if math.hypot(nvx, nvy) > 0.5:
        err = _wrap(math.atan2(nvy, nvx) - yaw)
        step = limits.yaw_rate_max_radps * dt_s
        yaw = _wrap(yaw + max(-step, min(step, err)))
    return VehicleState(nx, ny, nz, nvx, nvy, nvz, yaw)
