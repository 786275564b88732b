"""What happens to an agent (events) and what it decides to do (actions).

The agent core is sans-I/O: ``Agent.handle(event, now_s) -> list[Action]``. Events come from the
runtime (clock ticks, navigation solutions, perception results, decoded radio messages,
transport liveliness); actions go back to the runtime, which owns the vehicle, the sensors and
the bus. All are frozen dataclasses so that a recorded sequence can be replayed exactly.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

__all__ = [
    "Action",
    "ChangeRole",
    "ChangeState",
    "Event",
    "Log",
    "MessageReceived",
    "NavSolution",
    "PeerFound",
    "PeerLost",
    "Publish",
    "SensorFrame",
    "SetVelocity",
    "Tick",
]


# --------------------------------------------------------------------------------------------
# Events (runtime -> agent)
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Tick:
    """The control clock: run the periodic duties due at ``t_s`` (mission seconds).

    ``battery_frac`` is the battery gauge read at this tick (0..1), for the health score.
    """

    t_s: float
    battery_frac: float = 1.0


@dataclass(frozen=True)
class NavSolution:
    """The navigation filter's estimate of this agent's own state.

    Positions in local ENU metres, velocities in m/s, yaw CCW from east in radians.
    ``gnss_degraded`` is already debounced (hysteresis) by the filter; ``dr_elapsed_s`` is how
    long the filter has been dead-reckoning (0 while GNSS is healthy); ``dr_timed_out`` is set
    once that exceeds the filter's ``tau_max_s``.
    """

    t_s: float
    x_m: float
    y_m: float
    z_m: float
    vx_mps: float
    vy_mps: float
    vz_mps: float
    yaw_rad: float
    pos_sigma_m: float
    gnss_status: int  # codec.GnssStatus value: 0 nominal, 1 degraded, 2 lost
    gnss_degraded: bool
    dr_elapsed_s: float = 0.0
    dr_timed_out: bool = False


@dataclass(frozen=True)
class SensorFrame:
    """A perception result for one camera frame, in world metres.

    ``polylines_m`` are (N, 2) float64 arrays as tuples of (x, y) tuples (hashable, immutable);
    ``footprint_m`` is the frame's ground footprint (4 corners); ``confidence`` 0..1;
    ``eps_m`` the RDP tolerance applied to the polylines (0 when they were not simplified).
    """

    t_s: float
    polylines_m: tuple[tuple[tuple[float, float], ...], ...]
    closed: tuple[bool, ...]
    confidence: float
    gsd_m: float
    footprint_m: tuple[tuple[float, float], ...] = ()
    process_ms: float = 0.0
    #: the simplification tolerance the pipeline applied to these polylines (k·GSD), metres
    eps_m: float = 0.0


@dataclass(frozen=True)
class MessageReceived:
    """A decoded, authenticated radio message (``codec.Guidance`` or ``codec.State``).

    ``sender_id`` is the transport's view of the sender; ``recv_s`` the mission time it arrived.
    """

    sender_id: int
    message: Any
    recv_s: float


@dataclass(frozen=True)
class PeerLost:
    """The transport's liveliness for ``peer_id`` disappeared."""

    peer_id: int


@dataclass(frozen=True)
class PeerFound:
    """The transport's liveliness for ``peer_id`` appeared."""

    peer_id: int


Event = Tick | NavSolution | SensorFrame | MessageReceived | PeerLost | PeerFound


# --------------------------------------------------------------------------------------------
# Actions (agent -> runtime)
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Publish:
    """Encode ``message`` and put it on the radio under ``key`` (``guidance``, ``state/<id>``)."""

    key: str
    message: Any


@dataclass(frozen=True)
class SetVelocity:
    """Velocity command for the vehicle's inner loop, ENU m/s (already limited)."""

    vx_mps: float
    vy_mps: float
    vz_mps: float


@dataclass(frozen=True)
class ChangeState:
    """The mission mode changed (``statemachine.Mode``), with the trigger that caused it."""

    old: int
    new: int
    trigger: str


@dataclass(frozen=True)
class ChangeRole:
    """The agent's role or leadership view changed (``codec.Role`` values, term, leader id)."""

    old_role: int
    new_role: int
    term: int
    leader: int
    reason: str


@dataclass(frozen=True)
class Log:
    """A structured event for events.jsonl: ``kind`` plus free fields."""

    kind: str
    fields: dict[str, Any] = field(default_factory=dict)


Action = Publish | SetVelocity | ChangeState | ChangeRole | Log
