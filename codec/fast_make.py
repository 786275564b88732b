"""Building the decoded messages without the frozen dataclasses' ``__init__``.

A frozen dataclass sets each field through ``object.__setattr__``, a call per field: 1.6 µs
for a Guidance, 0.7 µs for a Pose, 0.6 µs for a Polyline, a tenth of a small Guidance's whole
decode. Each class here has the same ``__slots__`` as its dataclass (checked at import; its
``__init__`` takes the fields in the dataclass's order, checked by
``tests/codec/test_fast_path.py``) and a plain ``__init__``; the object is then given the
dataclass as its class, which Python allows between two classes of the same layout. The result
is an ordinary instance of the dataclass: equal, hashable, frozen and printed as one built by
its ``__init__``.
"""

from __future__ import annotations

from dataclasses import fields

from codec.messages import Guidance, Polyline, Pose, State

__all__ = ["make_guidance", "make_polyline", "make_pose", "make_state"]


class _Pose:
    __slots__ = ("x_m", "y_m", "yaw_rad", "z_m")

    def __init__(self, x_m, y_m, z_m, yaw_rad) -> None:
        self.x_m = x_m
        self.y_m = y_m
        self.z_m = z_m
        self.yaw_rad = yaw_rad


class _Polyline:
    __slots__ = ("border", "closed", "points")

    def __init__(self, points, closed) -> None:
        self.points = points
        self.closed = closed
        self.border = ()


class _Guidance:
    __slots__ = (
        "confidence",
        "eps_m",
        "footprint",
        "gsd_m",
        "polylines",
        "pose",
        "sender",
        "seq",
        "term",
        "ts_ms",
        "v_mps",
    )

    def __init__(
        self, sender, seq, ts_ms, term, gsd_m, eps_m, pose, v_mps, polylines, footprint, confidence
    ) -> None:
        self.sender = sender
        self.seq = seq
        self.ts_ms = ts_ms
        self.term = term
        self.gsd_m = gsd_m
        self.eps_m = eps_m
        self.pose = pose
        self.v_mps = v_mps
        self.polylines = polylines
        self.footprint = footprint
        self.confidence = confidence


class _State:
    __slots__ = (
        "battery_frac",
        "gnss",
        "health",
        "leader",
        "mode",
        "pos_sigma_m",
        "pose",
        "role",
        "sender",
        "seq",
        "term",
        "ts_ms",
        "vx_mps",
        "vy_mps",
        "vz_mps",
    )

    def __init__(
        self,
        sender,
        seq,
        ts_ms,
        term,
        leader,
        role,
        mode,
        pose,
        vx_mps,
        vy_mps,
        vz_mps,
        health,
        gnss,
        battery_frac,
        pos_sigma_m,
    ) -> None:
        self.sender = sender
        self.seq = seq
        self.ts_ms = ts_ms
        self.term = term
        self.leader = leader
        self.role = role
        self.mode = mode
        self.pose = pose
        self.vx_mps = vx_mps
        self.vy_mps = vy_mps
        self.vz_mps = vz_mps
        self.health = health
        self.gnss = gnss
        self.battery_frac = battery_frac
        self.pos_sigma_m = pos_sigma_m


#: (stand-in, dataclass): each stand-in holds exactly its dataclass's fields (Python lays
#: slots out by name, so their order in ``__slots__`` does not matter).
TWINS = ((_Pose, Pose), (_Polyline, Polyline), (_Guidance, Guidance), (_State, State))
for _twin, _cls in TWINS:
    if sorted(_twin.__slots__) != sorted(f.name for f in fields(_cls)):
        raise ImportError(f"codec.fast_make: {_twin.__name__} does not match {_cls.__name__}")


def make_pose(x_m: float, y_m: float, z_m: float, yaw_rad: float) -> Pose:
    """``Pose(x_m, y_m, z_m, yaw_rad)``."""
    pose = _Pose(x_m, y_m, z_m, yaw_rad)
    pose.__class__ = Pose
    return pose


def make_polyline(points: tuple, closed: bool) -> Polyline:
    """``Polyline(points, closed)`` (no border runs)."""
    poly = _Polyline(points, closed)
    poly.__class__ = Polyline
    return poly


def make_guidance(*values) -> Guidance:
    """``Guidance(*values)``, all eleven fields given."""
    msg = _Guidance(*values)
    msg.__class__ = Guidance
    return msg


def make_state(*values) -> State:
    """``State(*values)``, all fifteen fields given."""
    msg = _State(*values)
    msg.__class__ = State
    return msg
