"""tangent_follow geometry and the byte budget's epsilon scheduling."""

from __future__ import annotations

import math

import numpy as np
import pytest

import codec
import sim
from agents.budget import fit_polylines_to_budget
from agents.tangent import (
    TangentParams,
    border_runs,
    border_segment_mask,
    oriented_paths,
    segment_flags,
    tangent_follow,
)


def circle(r=100.0, n=200, cx=0.0, cy=0.0, ccw=True):
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    pts = np.column_stack([cx + r * np.cos(a), cy + r * np.sin(a)])
    return pts if ccw else pts[::-1]


def test_command_runs_counter_clockwise_with_the_fire_on_the_left():
    res = tangent_follow((115.0, 0.0), [circle(ccw=False)], [True], TangentParams(v0_mps=12.0))
    assert res is not None
    assert res.vy_mps > 10.0  # at (r + standoff, 0) CCW travel is north
    assert abs(res.cross_track_m) < 0.5
    assert math.isclose(math.hypot(res.vx_mps, res.vy_mps), 12.0)


def test_cross_track_error_steers_back_to_the_standoff_line():
    p = TangentParams(standoff_m=15.0)
    far = tangent_follow((140.0, 0.0), [circle()], [True], p)
    near = tangent_follow((105.0, 0.0), [circle()], [True], p)
    assert far.cross_track_m > 20 and far.vx_mps < 0  # too far out: turn in
    assert near.cross_track_m < -5 and near.vx_mps > 0  # too close: turn out


def test_closed_loop_flight_holds_the_standoff():
    lim = sim.VehicleLimits()
    st = sim.VehicleState(130.0, 0.0, 100.0, 0.0, 10.0, 0.0, math.pi / 2)
    p = TangentParams(v0_mps=10.0, standoff_m=15.0)
    dists = []
    for k in range(1500):  # 60 s at 25 Hz: most of a lap
        res = tangent_follow((st.x_m, st.y_m), [circle()], [True], p)
        st = sim.step_vehicle(st, (res.vx_mps, res.vy_mps, 0.0), lim, 0.04)
        if k > 250:
            dists.append(math.hypot(st.x_m, st.y_m) - 100.0)
    assert abs(np.mean(dists) - 15.0) < 1.5 and np.std(dists) < 1.5


def test_segments_along_the_footprint_border_are_never_followed():
    # A fire region cut by the footprint's left edge x = 0: the polygon runs up the border.
    poly = np.array([[0.0, -30.0], [20.0, -30.0], [25.0, 0.0], [20.0, 30.0], [0.0, 30.0]])
    fp = np.array([[0.0, -50.0], [80.0, -50.0], [80.0, 50.0], [0.0, 50.0]])
    closed_path = np.vstack([poly, poly[:1]])
    mask = border_segment_mask(closed_path, fp, 1.0)
    assert mask.tolist() == [False, False, False, False, True]
    runs = border_runs(poly, True, fp, 1.0)
    assert runs == ((4, 1),)
    res = tangent_follow((-5.0, 0.0), [poly], [True], TangentParams(), [runs])
    assert res is not None and res.nearest_xy[0] > 1.0  # not the border x = 0
    # without the runs the border is taken for fire: the nearest point lies on it
    naive = tangent_follow((-5.0, 0.0), [poly], [True], TangentParams())
    assert naive is not None and naive.nearest_xy[0] == pytest.approx(0.0)


def test_border_flags_follow_a_clockwise_polygon_when_it_is_turned_around():
    # the same cut region, clockwise: its border segment is 0 -> 1 (x = 0, y -30 -> 30)
    poly = np.array([[0.0, -30.0], [0.0, 30.0], [20.0, 30.0], [25.0, 0.0], [20.0, -30.0]])
    fp = np.array([[0.0, -50.0], [80.0, -50.0], [80.0, 50.0], [0.0, 50.0]])
    runs = border_runs(poly, True, fp, 1.0)
    assert runs == ((0, 1),)
    ((path, flags),) = oriented_paths([poly], [True], [runs])
    on_border = [
        (tuple(a), tuple(b)) for a, b, f in zip(path[:-1], path[1:], flags, strict=True) if f
    ]
    assert on_border == [((0.0, 30.0), (0.0, -30.0))]  # turned around with the polygon


def test_a_border_run_across_the_closing_vertex_is_two_runs():
    poly = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]])
    fp = np.array([[0.0, 0.0], [50.0, 0.0], [50.0, 10.0], [0.0, 10.0]])
    # on the border: 0 -> 1 (y = 0), 2 -> 3 (y = 10), 3 -> 0 (x = 0); 1 -> 2 crosses the frame
    assert border_runs(poly, True, fp, 0.1) == ((0, 1), (2, 2))
    assert segment_flags(4, True, ((0, 1), (2, 2))).tolist() == [True, False, True, True]


def test_no_usable_perimeter_gives_none():
    assert tangent_follow((0.0, 0.0), [], [], TangentParams()) is None


def guidance(polys, flags, eps):
    return codec.Guidance(
        sender=0,
        seq=1,
        ts_ms=1000,
        term=0,
        gsd_m=0.18,
        eps_m=eps,
        pose=codec.Pose(0.0, 0.0, 120.0, 0.0),
        v_mps=10.0,
        polylines=tuple(
            codec.Polyline(tuple(map(tuple, p)), c) for p, c in zip(polys, flags, strict=True)
        ),
    )


def test_budget_is_met_by_raising_epsilon_not_by_truncating():
    rng = np.random.default_rng(0)
    a = np.linspace(0, 2 * np.pi, 300, endpoint=False)
    r = 60 + 4 * np.sin(7 * a) + rng.normal(0, 0.3, a.size)
    wiggly = np.column_stack([r * np.cos(a), r * np.sin(a)])
    size0 = codec.encoded_size(guidance([wiggly], [True], 0.36))
    assert size0 > 250

    def size_of(ps, fs, e):
        return codec.encoded_size(guidance(ps, fs, e))

    polys, flags, eps, size = fit_polylines_to_budget([wiggly], [True], 0.36, 250, size_of)
    assert size <= 250 and size == codec.encoded_size(guidance(polys, flags, eps))
    assert eps > 0.36 and len(polys) == 1 and flags == [True]
    assert len(polys[0]) >= 8  # still a polygon around the fire


def test_when_nothing_fits_smallest_polylines_are_dropped_whole():
    big = circle(r=200, n=600)
    small = circle(r=5, n=60, cx=400)

    def size_of(ps, fs, e):
        return 40 + sum(len(p) for p in ps) * 4

    polys, _flags, _eps, size = fit_polylines_to_budget(
        [small, big], [True, True], 0.3, 60, size_of, max_rounds=3
    )
    assert size <= 60
    assert all(len(p) < 600 for p in polys)
