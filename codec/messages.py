"""The messages as plain frozen dataclasses (values in SI units, world ENU metres).

The dataclasses do not validate on construction, so building one is cheap; ``codec.encode``
checks every field and names the first one that is out of range.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

__all__ = [
    "NO_AGENT",
    "AuthKey",
    "GnssStatus",
    "Guidance",
    "Message",
    "Mode",
    "Polyline",
    "Pose",
    "Role",
    "State",
]

#: The agent id meaning "none" (no leader, no sender).
NO_AGENT = 255


class Role(IntEnum):
    """What an agent currently is in the team."""

    FOLLOWER = 0
    LEADER = 1
    CANDIDATE = 2


class Mode(IntEnum):
    """Mission state of an agent (the paper's Appendix B state machine)."""

    NOMINAL = 0
    DEGRADED = 1
    HANDOVER = 2
    AVOID = 3
    SAFE_HOLD = 4


class GnssStatus(IntEnum):
    """Quality of the agent's satellite navigation fix."""

    NOMINAL = 0
    DEGRADED = 1
    LOST = 2


@dataclass(frozen=True, slots=True)
class Pose:
    """Position in the mission's local ENU frame and heading.

    Parameters
    ----------
    x_m, y_m, z_m : float
        East, north, up, metres from the mission origin.
    yaw_rad : float
        Heading, radians counter-clockwise from east (any finite value; sent wrapped).
    """

    x_m: float
    y_m: float
    z_m: float
    yaw_rad: float


@dataclass(frozen=True, slots=True)
class Polyline:
    """One fire front.

    Parameters
    ----------
    points : tuple of (x_m, y_m) pairs
        Vertices in world ENU metres. ``encode`` also accepts any sequence of pairs or an
        object with ``tolist()`` such as an (N, 2) float array; ``decode`` returns tuples.
    closed : bool
        True for a polygon (the closing edge from the last vertex back to the first is
        implied; do not repeat the first vertex).
    border : tuple of (first, count) pairs
        Runs of segments that lie on the camera footprint's border: the image's edge, not the
        fire's (segment i joins vertex i to i + 1; a closed polyline of K >= 3 vertices has K
        segments, the last one closing it). Sorted, disjoint, not wrapping. Empty: every
        segment is fire edge. Travels in the extension block (``codec.extension``).
    """

    points: tuple[tuple[float, float], ...]
    closed: bool
    border: tuple[tuple[int, int], ...] = ()


@dataclass(frozen=True, slots=True)
class Guidance:
    """The leader's broadcast: the paper's equation (7), ``[ts|GSD|eps|pose_L|v|poly|crc]``.

    Parameters
    ----------
    sender : int
        Leader id, 0..254.
    seq : int
        Sequence number, 0..65535; the sender wraps it.
    ts_ms : int
        Milliseconds since the mission epoch, 0..2**32-1; wraps after ~49.7 days.
    term : int
        Leadership epoch, 0..65535, raised at each handover so that a stale leader is ignored.
    gsd_m : float
        Ground sample distance, 0.001..65.535 m (1 mm steps); vertices are quantized on a
        grid of this step.
    eps_m : float
        RDP tolerance used for the polylines, 0..65.535 m (1 mm steps).
    pose : Pose
        The leader's pose.
    v_mps : float
        Commanded forward speed, -327.68..327.67 m/s (0.01 m/s steps).
    polylines : tuple of Polyline
        The fronts, at most 255, each of 1..1024 vertices.
    footprint : tuple of (x_m, y_m) pairs
        The ground footprint (3..8 corners, world ENU metres) of the camera frame the
        polylines were seen in: inside it, what is not inside a polyline was seen not burning.
        Empty: unknown. Travels in the extension block, 0.1 m steps relative to the pose.
    confidence : float or None
        The perception's confidence in the polylines, 0..1 (steps of 1/255); None: not sent.
    """

    sender: int
    seq: int
    ts_ms: int
    term: int
    gsd_m: float
    eps_m: float
    pose: Pose
    v_mps: float
    polylines: tuple[Polyline, ...]
    footprint: tuple[tuple[float, float], ...] = ()
    confidence: float | None = None


@dataclass(frozen=True, slots=True)
class State:
    """Every agent's periodic beacon.

    Parameters
    ----------
    sender, seq, ts_ms, term : int
        As in `Guidance`; ``term`` is the leadership epoch this agent currently believes in.
    leader : int
        Id of the agent this one follows, 0..255 (255 = none).
    role : Role
    mode : Mode
    pose : Pose
    vx_mps, vy_mps, vz_mps : float
        Velocity in ENU, -327.68..327.67 m/s (0.01 m/s steps).
    health : float
        Health score 0..1 (steps of 1/255), used for leader reselection.
    gnss : GnssStatus
    battery_frac : float
        Remaining battery fraction 0..1 (steps of 1/255).
    pos_sigma_m : float
        Navigation 1-sigma horizontal uncertainty, 0..655.35 m (0.01 m steps).
    """

    sender: int
    seq: int
    ts_ms: int
    term: int
    leader: int
    role: Role
    mode: Mode
    pose: Pose
    vx_mps: float
    vy_mps: float
    vz_mps: float
    health: float
    gnss: GnssStatus
    battery_frac: float
    pos_sigma_m: float


#: Any message the codec carries.
Message = Guidance | State


@dataclass(frozen=True, slots=True)
class AuthKey:
    """A shared secret for the optional authentication tag.

    Parameters
    ----------
    key_id : int
        0..255, sent in clear so that a receiver can pick the key (key rotation).
    secret : bytes
        The HMAC-SHA256 key.
    """

    key_id: int
    secret: bytes
