"""Hypothesis strategies for codec messages, and the error bounds the codec promises."""

from __future__ import annotations

import math

from hypothesis import HealthCheck
from hypothesis import strategies as st

import codec

#: Stated resolutions: worst-case absolute error after a round trip.
POSE_TOL_M = 0.005  # 1 cm steps
YAW_TOL_RAD = math.pi / 65536  # half of pi/32768
SPEED_TOL_MPS = 0.005  # 1 cm/s steps
UNIT_TOL = 0.5 / 255  # health, battery_frac
SIGMA_TOL_M = 0.005
MM_TOL_M = 0.0005  # gsd_m, eps_m
FLOAT_SLACK = 1e-9

LIMIT_M = codec.COORD_LIMIT_M - 0.01

ids = st.integers(0, 254)
u16 = st.integers(0, 0xFFFF)
u32 = st.integers(0, 0xFFFFFFFF)


def finite(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


poses = st.builds(
    codec.Pose,
    x_m=finite(-LIMIT_M, LIMIT_M),
    y_m=finite(-LIMIT_M, LIMIT_M),
    z_m=finite(-LIMIT_M, LIMIT_M),
    yaw_rad=finite(-100.0, 100.0),
)


@st.composite
def scattered_polylines(draw, max_points: int = 12) -> codec.Polyline:
    """Vertices anywhere in the codec's range (large steps: many escapes)."""
    coord = finite(-LIMIT_M, LIMIT_M)
    points = draw(st.lists(st.tuples(coord, coord), min_size=1, max_size=max_points))
    return codec.Polyline(tuple(points), draw(st.booleans()))


@st.composite
def walked_polylines(draw, max_points: int = 200) -> codec.Polyline:
    """A random walk of mostly short steps with the odd long jump, like a real front."""
    x = draw(finite(-5000.0, 5000.0))
    y = draw(finite(-5000.0, 5000.0))
    n = draw(st.integers(1, max_points))
    step = draw(finite(0.1, 60.0))
    points = [(x, y)]
    steps = draw(
        st.lists(
            st.tuples(finite(-1.0, 1.0), finite(-1.0, 1.0), st.booleans()),
            min_size=n - 1,
            max_size=n - 1,
        )
    )
    for dx, dy, jump in steps:
        scale = step * (20.0 if jump and dx > 0.8 else 1.0)
        x += dx * scale
        y += dy * scale
        points.append((x, y))
    return codec.Polyline(tuple(points), draw(st.booleans()))


#: A footprint corner decodes within this of the one sent (0.1 m steps from a 1 cm pose).
FOOTPRINT_TOL_M = 0.05 + POSE_TOL_M


@st.composite
def border_runs(draw, poly: codec.Polyline) -> codec.Polyline:
    """The polyline with a random valid set of border runs (sorted, disjoint, not wrapping)."""
    n = len(poly.points)
    n_seg = n if poly.closed and n > 2 else n - 1
    cuts = sorted(set(draw(st.lists(st.integers(0, max(n_seg, 0)), max_size=6))))
    runs = [(a, b - a) for a, b in zip(cuts[::2], cuts[1::2], strict=False) if b > a]
    return codec.Polyline(poly.points, poly.closed, tuple(runs))


@st.composite
def guidances(draw) -> codec.Guidance:
    polylines = draw(
        st.one_of(
            st.lists(scattered_polylines(), max_size=3),
            st.lists(walked_polylines(), max_size=3),
        )
    )
    pose = draw(poses)
    footprint = ()
    if draw(st.booleans()):
        near = finite(-3000.0, 3000.0)
        corners = draw(st.lists(st.tuples(near, near), min_size=3, max_size=8))
        footprint = tuple((pose.x_m + dx, pose.y_m + dy) for dx, dy in corners)
    if draw(st.booleans()):
        polylines = [draw(border_runs(p)) for p in polylines]
    return codec.Guidance(
        sender=draw(ids),
        seq=draw(u16),
        ts_ms=draw(u32),
        term=draw(u16),
        gsd_m=draw(finite(0.001, 65.535)),
        eps_m=draw(finite(0.0, 65.535)),
        pose=pose,
        v_mps=draw(finite(-327.68, 327.67)),
        polylines=tuple(polylines),
        footprint=footprint,
        confidence=draw(st.one_of(st.none(), finite(0.0, 1.0))),
    )


states = st.builds(
    codec.State,
    sender=ids,
    seq=u16,
    ts_ms=u32,
    term=u16,
    leader=st.integers(0, 255),
    role=st.sampled_from(codec.Role),
    mode=st.sampled_from(codec.Mode),
    pose=poses,
    vx_mps=finite(-327.68, 327.67),
    vy_mps=finite(-327.68, 327.67),
    vz_mps=finite(-327.68, 327.67),
    health=finite(0.0, 1.0),
    gnss=st.sampled_from(codec.GnssStatus),
    battery_frac=finite(0.0, 1.0),
    pos_sigma_m=finite(0.0, 655.35),
)

messages = st.one_of(guidances(), states)

#: Hypothesis settings that stay green on a loaded machine: no per-example deadline, no
#: health check on generation speed or on the examples ``assume`` discards.
ROBUST = {
    "deadline": None,
    "suppress_health_check": [HealthCheck.too_slow, HealthCheck.filter_too_much],
}
