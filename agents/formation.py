"""Follower guidance: formation targets, spacing consensus, collision buffers, limits.

Offset mode (paper F): ``p_i* = p_L + R(psi_L) o_i`` with the leader's pose propagated from its
last message at its speed. Slots form lanes behind the leader on the unburned (right) side, so
no follower is stationed over the fire. A light consensus term makes the followers agree on
where the virtual leader is (``p_j - R o_j``), which damps the spread of their errors.

Perimeter-slot mode: follower k holds the point ``k * slot_spacing_m`` of arc length behind
the leader along the leader's guided track (the stand-off line of the received perimeter).

Collision buffers (horizontal distance, altitude layers) are checked against every peer's
propagated beacon; inside the warning zone a repulsion overrides the formation command.

Positions ENU metres, velocities m/s, yaw CCW from east.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

__all__ = [
    "AvoidParams",
    "FormationParams",
    "LeaderTrack",
    "avoidance",
    "formation_speed_factor",
    "formation_velocity",
    "limit_velocity",
    "max_turn_rate_radps",
    "offset_target",
    "slot_offset",
    "turn_first",
]


@dataclass(frozen=True)
class FormationParams:
    """Formation geometry and the follower's velocity loop."""

    spacing_m: float = 20.0
    lanes: int = 3
    slot_spacing_m: float = 20.0
    k_pos_per_s: float = 0.6  # position gain: m/s of command per m of error
    k_consensus: float = 0.15
    v_max_mps: float = 15.0
    a_max_mps2: float = 4.0
    a_brake_mps2: float = 1.5  # the approach-speed cap's deceleration
    #: the least speed along the slot's course a follower is commanded (None: no floor)
    min_along_mps: float | None = 0.0
    #: the command's speed across the slot's course is at most this plus ``lateral_per_along``
    #: times its speed along it (within about 45 degrees of the course, once moving)
    lateral_min_mps: float = 1.5
    lateral_per_along: float = 1.0


@dataclass(frozen=True)
class AvoidParams:
    """Collision buffers: a peer closer than ``buffer_m`` horizontally *and* within
    ``layer_m`` vertically is a violation; the warning zone ``warn_factor * buffer_m`` triggers
    AVOID (hysteresis: clear again only beyond ``clear_factor * buffer_m``)."""

    buffer_m: float = 8.0
    layer_m: float = 6.0
    warn_factor: float = 1.8
    clear_factor: float = 2.2
    v_avoid_mps: float = 6.0


def slot_offset(slot: int, params: FormationParams = FormationParams()) -> tuple[float, float]:
    """Offset of follower slot ``slot`` (1..N-1) in the leader's body frame (x fwd, y left).

    Slots fill rows behind the leader, each row ``lanes`` wide towards the right (unburned)
    side: slot 1 straight behind, slot 2 behind-right, ...
    """
    if slot < 1:
        raise ValueError(f"slot_offset: follower slots start at 1, got {slot}")
    row = (slot - 1) // params.lanes + 1
    lane = (slot - 1) % params.lanes
    return (-row * params.spacing_m, -lane * params.spacing_m)


def formation_speed_factor(curvature_inv_m: float, slots: list[tuple[float, float]]) -> float:
    """How much faster than the leader the fastest slot must fly on a turn of this curvature.

    A slot at body offset ``o`` moves at ``v_L * |(1 - k o_y, k o_x)|`` when the leader turns
    with curvature ``k`` (> 0 left). Returns at least 1.
    """
    k = float(curvature_inv_m)
    f = 1.0
    for ox, oy in slots:
        f = max(f, math.hypot(1.0 - k * oy, k * ox))
    return f


def max_turn_rate_radps(
    n_agents: int, params: FormationParams, slot_turn_speed_mps: float
) -> float:
    """The leader's turn-rate bound: its farthest slot moves at most ``slot_turn_speed_mps``
    because of the rotation (followers use the same bound on their turn-rate estimate)."""
    if n_agents < 2:
        return 0.5
    reach = max(math.hypot(*slot_offset(i, params)) for i in range(1, n_agents))
    return slot_turn_speed_mps / max(reach, 1.0)


def rotate(yaw_rad: float, v: tuple[float, float]) -> np.ndarray:
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


@dataclass
class LeaderEstimate:
    """The leader's pose at ``t_s`` (from Guidance or its State beacon) and its motion."""

    t_s: float
    x_m: float
    y_m: float
    z_m: float
    yaw_rad: float
    vx_mps: float
    vy_mps: float
    yaw_rate_radps: float = 0.0

    def propagate(self, now_s: float, max_dt_s: float = 3.0) -> tuple[np.ndarray, float]:
        """Position (2,) and yaw at ``now_s``: constant speed and turn rate (bounded dt)."""
        dt = min(max(0.0, now_s - self.t_s), max_dt_s)
        w = self.yaw_rate_radps
        v = np.array([self.vx_mps, self.vy_mps])
        if abs(w) < 1e-4:
            p = np.array([self.x_m, self.y_m]) + v * dt
        else:
            # Rotate the velocity vector at rate w: integral of R(w t) v dt.
            s, c = math.sin(w * dt), math.cos(w * dt)
            dx = (s * v[0] - (1 - c) * v[1]) / w
            dy = ((1 - c) * v[0] + s * v[1]) / w
            p = np.array([self.x_m + dx, self.y_m + dy])
        return p, self.yaw_rad + w * dt


def offset_target(
    leader: LeaderEstimate, slot: int, now_s: float, params: FormationParams
) -> tuple[np.ndarray, np.ndarray]:
    """Target position (2,) and target velocity (2,) of ``slot`` at ``now_s``."""
    p_l, yaw = leader.propagate(now_s)
    o = slot_offset(slot, params)
    r_o = rotate(yaw, o)
    v_l = rotate(leader.yaw_rate_radps * (now_s - leader.t_s), (leader.vx_mps, leader.vy_mps))
    # Feed-forward of the rotating offset: w x (R o).
    v_rot = leader.yaw_rate_radps * np.array([-r_o[1], r_o[0]])
    return p_l + r_o, v_l + v_rot


class LeaderTrack:
    """Breadcrumbs of the leader's path (its guided stand-off line), for perimeter slots."""

    def __init__(self, step_m: float = 2.0, max_len_m: float = 600.0) -> None:
        self.step_m = step_m
        self.points: deque[tuple[float, float]] = deque(maxlen=int(max_len_m / step_m) + 1)

    def add(self, xy: tuple[float, float]) -> None:
        if not self.points or math.dist(self.points[-1], xy) >= self.step_m:
            self.points.append((float(xy[0]), float(xy[1])))

    def clear(self) -> None:
        self.points.clear()

    def behind(self, head_xy: np.ndarray, arc_m: float) -> tuple[np.ndarray, np.ndarray] | None:
        """The point ``arc_m`` behind ``head_xy`` along the track and the unit direction of
        travel there, or None if the track is too short."""
        prev = np.asarray(head_xy, dtype=np.float64)
        remaining = arc_m
        for pt in reversed(self.points):
            q = np.asarray(pt)
            d = float(np.hypot(*(q - prev)))
            if d >= remaining and d > 0:
                return prev + (q - prev) * (remaining / d), (prev - q) / d
            remaining -= d
            prev = q
        return None


def formation_velocity(
    my_xy: np.ndarray,
    target_xy: np.ndarray,
    target_v: np.ndarray,
    consensus_xy: np.ndarray,
    params: FormationParams,
) -> np.ndarray:
    """Feed-forward plus proportional plus consensus: the command (2,) m/s.

    The correction towards the target is capped at ``sqrt(2 a_brake d)``: a follower far from
    its slot closes in no faster than it can stop there, instead of overshooting at full speed
    and orbiting the slot with its wide turn radius.
    """
    err = target_xy - my_xy
    d = float(np.hypot(*err))
    corr = params.k_pos_per_s * err
    cap = math.sqrt(2.0 * params.a_brake_mps2 * d)
    n = params.k_pos_per_s * d
    if n > cap > 0:
        corr *= cap / n
    cmd = target_v + corr + params.k_consensus * consensus_xy
    return _along_course(cmd, target_v, params)


def _along_course(cmd: np.ndarray, target_v: np.ndarray, params: FormationParams) -> np.ndarray:
    """Keep the command near the slot's course: its component along the course at least
    ``min_along_mps``, and its component across at most ``lateral_min_mps +
    lateral_per_along * along``.

    A follower far ahead of its slot (a new leader's slots lie behind where the followers
    flew) is otherwise sent backwards: it flies away against the formation's course and, at
    its slot, has to turn round with its wide turn radius, overshooting by metres. Floored, it
    slows down along the course and lets its slot catch up, facing the right way. Likewise,
    a follower nearly stopped and a few metres beside its slot would fly there broadside and
    reach it facing across the course; capped, it closes the side error as it moves on.
    """
    s_t = float(np.hypot(*target_v))
    if params.min_along_mps is None or s_t < 0.5:
        return cmd
    u = target_v / s_t
    n = np.array([-u[1], u[0]])
    along = max(float(np.dot(cmd, u)), params.min_along_mps)
    cap = params.lateral_min_mps + params.lateral_per_along * max(along, 0.0)
    across = float(np.clip(np.dot(cmd, n), -cap, cap))
    return along * u + across * n


def consensus_term(my_virtual_xy: np.ndarray, neighbour_virtual_xy: list[np.ndarray]) -> np.ndarray:
    """Mean disagreement on the virtual leader: sum_j (v_j - v_i) / n (metres)."""
    if not neighbour_virtual_xy:
        return np.zeros(2)
    return np.mean(np.asarray(neighbour_virtual_xy) - my_virtual_xy, axis=0)


def limit_velocity(
    cmd: np.ndarray, previous: np.ndarray, dt_s: float, v_max_mps: float, a_max_mps2: float
) -> np.ndarray:
    """Clip the command's magnitude to ``v_max`` and its change to ``a_max * dt``."""
    cmd = np.asarray(cmd, dtype=np.float64)
    n = float(np.linalg.norm(cmd))
    if n > v_max_mps:
        cmd = cmd * (v_max_mps / n)
    dv = cmd - previous
    dn = float(np.linalg.norm(dv))
    max_dv = a_max_mps2 * max(dt_s, 1e-3)
    if dn > max_dv:
        cmd = previous + dv * (max_dv / dn)
    return cmd


def turn_first(cmd: np.ndarray, v_now: np.ndarray, min_speed_mps: float = 1.0) -> np.ndarray:
    """Brake to reverse: shrink a command that points backwards from the current course.

    A turn-rate-limited airframe asked for full speed at 150 degrees from its course keeps
    accelerating roughly along its course while it slowly turns, and flies a wide loop away
    from where it was sent. When the command is more than 100 degrees off the course, its
    speed is cut to half the current speed: the airframe brakes, and turns as it slows.
    """
    cmd = np.asarray(cmd, dtype=np.float64)
    s_now = float(np.hypot(*v_now))
    s_cmd = float(np.hypot(*cmd))
    if s_now < min_speed_mps or s_cmd < 1e-6:
        return cmd
    cos_t = float(np.dot(cmd, v_now)) / (s_cmd * s_now)
    if cos_t >= -0.17:
        return cmd
    return cmd * min(1.0, 0.5 * s_now / s_cmd)


def avoidance(
    my_xyz: np.ndarray,
    peers_xyz: list[np.ndarray],
    params: AvoidParams,
    in_avoid: bool,
) -> tuple[np.ndarray, bool, float]:
    """Repulsion (3,) m/s from peers in conflict, whether a conflict holds, nearest distance.

    A conflict is a peer within the altitude layer (``|dz| < layer_m``) and closer than the
    warning zone (or, while already avoiding, the wider clear zone: hysteresis).
    """
    zone = params.buffer_m * (params.clear_factor if in_avoid else params.warn_factor)
    rep = np.zeros(3)
    conflict = False
    nearest = math.inf
    for q in peers_xyz:
        d = my_xyz - q
        dh = float(np.hypot(d[0], d[1]))
        if abs(d[2]) >= params.layer_m:
            continue
        nearest = min(nearest, dh)
        if dh < zone:
            conflict = True
            away = d[:2] / dh if dh > 1e-6 else np.array([1.0, 0.0])
            strength = (zone - dh) / zone
            rep[:2] += away * strength
            # Separate vertically as well: the higher one climbs, the lower one descends.
            rep[2] += (1.0 if d[2] >= 0 else -1.0) * strength
    if conflict:
        n = float(np.linalg.norm(rep[:2]))
        if n > 1e-9:
            rep[:2] *= params.v_avoid_mps / n
        rep[2] = float(np.clip(rep[2], -1.0, 1.0)) * 2.0
    return rep, conflict, nearest
