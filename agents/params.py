"""One agent's fixed parameters: ``AgentParams`` (SI units), and the formations it can fly."""

from __future__ import annotations

from dataclasses import dataclass, field

from agents.election import ElectionConfig
from agents.formation import AvoidParams, FormationParams
from agents.naive_edge import LEADER_STRATEGIES
from agents.tangent import TangentParams

__all__ = ["FORMATIONS", "AgentParams"]

FORMATIONS = ("offset", "perimeter-slot")


@dataclass(frozen=True)
class AgentParams:
    """Everything the agent logic needs to know about its mission (SI units)."""

    agent_id: int
    n_agents: int
    start_leader: int = 0
    guidance_hz: float = 2.0
    beacon_hz: float = 5.0
    formation: str = "offset"
    byte_budget: int = 250
    cruise_alt_m: float = 80.0
    layer_step_m: float = 4.0
    n_layers: int = 3
    alt_m: float | None = None  # this agent's altitude layer (default: cruise + id layers)
    safe_alt_m: float = 120.0
    v_climb_mps: float = 2.5
    k_alt_per_s: float = 0.5
    control_hz: float = 10.0
    peer_fresh_s: float = 1.5
    search_heading_rad: float = 0.0
    lease_periods: float = 3.0
    leader_heading_tau_s: float = 0.8
    #: peers' clock offsets are estimated over this window, s (``agents.clock``; 0: none)
    clock_window_s: float = 20.0
    #: followers fly the leader along the received perimeter over gaps longer than this
    propagate_on_perimeter_after_s: float = 0.45
    #: ... and at most this long after the last message (then the estimate holds)
    propagate_max_s: float = 8.0
    #: fault injection for tests and trials: (t_s, term) claim that term at that time
    force_claim: tuple[float, int] | None = None
    leader_accel_mps2: float = 1.0
    #: the leader turns no faster than this speed over its farthest slot's distance
    slot_turn_speed_mps: float = 8.0
    slot_error_scale_m: float = 10.0
    #: how the leader steers: "tangent" (the paper's) or "naive-edge" (the baseline)
    leader_strategy: str = "tangent"
    tangent: TangentParams = field(default_factory=TangentParams)
    formation_params: FormationParams = field(default_factory=FormationParams)
    avoid: AvoidParams = field(default_factory=AvoidParams)
    election: ElectionConfig | None = None

    def __post_init__(self) -> None:
        if not 0 <= self.agent_id < 255:
            raise ValueError(f"AgentParams.agent_id must be in 0..254, got {self.agent_id}")
        if self.n_agents < 1 or self.agent_id >= self.n_agents:
            raise ValueError(
                f"AgentParams.n_agents={self.n_agents} must exceed agent_id={self.agent_id}"
            )
        if self.formation not in FORMATIONS:
            raise ValueError(
                f"AgentParams.formation must be one of {FORMATIONS}, got {self.formation!r}"
            )
        if self.leader_strategy not in LEADER_STRATEGIES:
            raise ValueError(
                f"AgentParams.leader_strategy must be one of {LEADER_STRATEGIES}, "
                f"got {self.leader_strategy!r}"
            )
        if self.guidance_hz <= 0 or self.beacon_hz <= 0:
            raise ValueError("AgentParams.guidance_hz and beacon_hz must be > 0")

    @property
    def layer_alt_m(self) -> float:
        if self.alt_m is not None:
            return self.alt_m
        return self.cruise_alt_m + self.layer_step_m * (self.agent_id % self.n_layers)

    def election_config(self) -> ElectionConfig:
        if self.election is not None:
            return self.election
        lease_s = self.lease_periods / self.guidance_hz
        return ElectionConfig(
            lease_s=lease_s,
            vouch_s=min(1.0, max(0.3, 2.2 / self.beacon_hz)),
            max_silence_s=3.0 * lease_s,
        )
