"""One agent's mission settings (``AgentConfig``), their limits, and the team's start layout.

All agents of a swarm share an ``AgentConfig`` but for ``agent_id``; the agent process builds
it from its command line, the in-process runner from a ``MissionConfig``. Construction checks
every field and raises :class:`ConfigError` naming it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from agents.formation import AvoidParams, FormationParams, rotate, slot_offset
from agents.params import AgentParams
from agents.tangent import TangentParams
from swarm.limits import BEACON_HZ_MAX, GUIDANCE_HZ_MAX

__all__ = [
    "BEACON_HZ_MAX",
    "GUIDANCE_HZ_MAX",
    "AgentConfig",
    "ConfigError",
    "initial_layout",
]


class ConfigError(ValueError):
    """An ``AgentConfig`` field is out of range (the message names it)."""


@dataclass(frozen=True)
class AgentConfig:
    """Everything one agent needs to start (all agents of a swarm share all but agent_id).

    Rates in Hz, times in seconds. ``key`` is an optional ``codec.AuthKey`` for the tag.
    ``byte_budget`` is the whole on-air Guidance frame, the key id and tag included.
    ``scenario_overrides`` are ``(knob, value)`` pairs for ``sim.scenario``.
    """

    agent_id: int
    n_agents: int
    swarm: str = "emberline"
    scenario: str = "calm"
    seed: int = 0
    guidance_hz: float = 2.0
    beacon_hz: float = 5.0
    formation: str = "offset"
    byte_budget: int = 250
    key: object | None = None
    start_leader: int = 0
    camera_hz: float = 9.0
    physics_hz: float = 25.0
    control_hz: float = 10.0
    truth_hz: float = 5.0
    perimeter_truth_hz: float = 1.0
    tau_max_s: float = 30.0
    lease_periods: float = 3.0
    v0_mps: float = 10.0
    standoff_m: float = 15.0
    spacing_m: float = 15.0
    buffer_m: float = 8.0
    pipeline_mode: str = "fusion"
    #: how the leader steers: "tangent" (the paper's) or "naive-edge" (the baseline)
    leader_strategy: str = "tangent"
    battery0_frac: float = 1.0
    endurance_s: float = 1500.0
    scenario_overrides: tuple[tuple[str, object], ...] = ()
    #: (t_s, frac): from t_s on, the battery reads frac (forces a low-health handover in tests)
    battery_drop: tuple[float, float] | None = None
    #: fault injection: (t_s, term) this agent claims that term at that time (two claimants)
    force_claim: tuple[float, int] | None = None
    #: Where the airframe is when this agent starts, (x_m, y_m, z_m, yaw_rad) in ENU: a process
    #: restarted mid-mission takes over an airframe that held its position meanwhile (None:
    #: the team's start layout). The agent's altitude layer stays its layout one.
    start_pose: tuple[float, float, float, float] | None = None
    #: peers' clock offsets are estimated over this window, s (0: stamps taken as they are)
    clock_window_s: float = 20.0
    #: this agent's schedule (ticks, beacons, frames, records) runs this long after the
    #: mission grid, s: agent processes spread a team's work over the control period
    #: (``swarm.process.wake_phase_s``); 0 keeps every agent on the grid (in-process runs)
    tick_phase_s: float = 0.0

    @property
    def tick_hz(self) -> float:
        """The rate the agent's decisions tick at: the fastest of control, beacons and
        guidance (each beacon and guidance goes out on a tick)."""
        return max(self.control_hz, self.beacon_hz, self.guidance_hz)

    def __post_init__(self) -> None:
        checks = [
            (
                "agent_id",
                0 <= self.agent_id < min(self.n_agents, 255),
                f"in 0..{self.n_agents - 1}",
            ),
            ("n_agents", 1 <= self.n_agents <= 255, "in 1..255"),
            (
                "guidance_hz",
                0 < self.guidance_hz <= GUIDANCE_HZ_MAX,
                f"in (0, {GUIDANCE_HZ_MAX:g}]",
            ),
            ("beacon_hz", 0 < self.beacon_hz <= BEACON_HZ_MAX, f"in (0, {BEACON_HZ_MAX:g}]"),
            ("camera_hz", 0 < self.camera_hz <= 30, "in (0, 30]"),
            ("physics_hz", 5 <= self.physics_hz <= 500, "in [5, 500]"),
            ("byte_budget", 40 <= self.byte_budget <= 1400, "in [40, 1400]"),
            ("formation", self.formation in ("offset", "perimeter-slot"), "offset|perimeter-slot"),
            ("start_leader", 0 <= self.start_leader < self.n_agents, "an agent id"),
            ("tau_max_s", self.tau_max_s > 0, "> 0"),
            ("clock_window_s", self.clock_window_s >= 0, ">= 0"),
            (
                "tick_phase_s",
                0 <= self.tick_phase_s < 1.0 / max(self.tick_hz, 1e-9),
                "in [0, one tick period: 1 / max(control_hz, beacon_hz, guidance_hz))",
            ),
            (
                "start_pose",
                self.start_pose is None
                or (len(self.start_pose) == 4 and all(map(math.isfinite, self.start_pose))),
                "None or four finite numbers (x_m, y_m, z_m, yaw_rad)",
            ),
        ]
        for name, ok, what in checks:
            if not ok:
                raise ConfigError(f"AgentConfig.{name}={getattr(self, name)!r} must be {what}")

    def agent_params(self, scenario, search_heading_rad: float, alt_m: float) -> AgentParams:
        cruise = scenario.follower_alt_m
        return AgentParams(
            agent_id=self.agent_id,
            n_agents=self.n_agents,
            start_leader=self.start_leader,
            guidance_hz=self.guidance_hz,
            beacon_hz=self.beacon_hz,
            formation=self.formation,
            byte_budget=self.byte_budget,
            cruise_alt_m=cruise,
            layer_step_m=scenario.alt_separation_m,
            n_layers=max(1, self.n_agents),
            alt_m=alt_m,
            force_claim=self.force_claim,
            safe_alt_m=max(scenario.leader_alt_m, cruise) + 40.0,
            control_hz=self.control_hz,
            search_heading_rad=search_heading_rad,
            lease_periods=self.lease_periods,
            clock_window_s=self.clock_window_s,
            leader_strategy=self.leader_strategy,
            tangent=TangentParams(v0_mps=self.v0_mps, standoff_m=self.standoff_m),
            formation_params=FormationParams(
                spacing_m=self.spacing_m, slot_spacing_m=self.spacing_m
            ),
            avoid=AvoidParams(buffer_m=self.buffer_m, layer_m=0.75 * scenario.alt_separation_m),
        )


def initial_layout(
    scenario, n_agents: int, start_leader: int, spacing_m: float, formation: str = "offset"
):
    """Start poses: the leader on the scenario's start point heading with the fire on its left,
    every follower on its formation slot (in file behind the leader for perimeter-slot).
    Returns ``[(x, y, z, yaw)]`` by id and the yaw."""
    sx, sy = scenario.team_start_xy_m
    cx, cy, _a, _b, _th = scenario.ellipse_m(scenario.preburn_s)
    # Counter-clockwise tangent around the fire centre: fire on the left.
    ang = math.atan2(sy - cy, sx - cx)
    yaw = ang + math.pi / 2
    fp = FormationParams(spacing_m=spacing_m)
    poses = []
    others = [i for i in range(n_agents) if i != start_leader]
    # Altitude layers: one per agent, every pair at least one layer apart (the collision
    # buffer's vertical part), so horizontal conflicts need a layer violation first.
    sep = scenario.alt_separation_m
    layer_m = 0.75 * sep
    follower_alts: list[float] = []
    j = 0
    while len(follower_alts) < len(others):
        z = scenario.follower_alt_m + sep * j
        j += 1
        if abs(z - scenario.leader_alt_m) >= layer_m:
            follower_alts.append(z)
    for i in range(n_agents):
        if i == start_leader:
            poses.append((sx, sy, scenario.leader_alt_m, yaw))
            continue
        slot = others.index(i) + 1
        o = slot_offset(slot, fp) if formation == "offset" else (-slot * spacing_m, 0.0)
        dx, dy = rotate(yaw, o)
        x, y = sx + float(dx), sy + float(dy)
        z = follower_alts[slot - 1]
        poses.append((x, y, z, yaw))
    return poses, yaw
