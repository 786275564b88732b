"""Formation geometry and command shaping, without transport."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.formation import (
    AvoidParams,
    FormationParams,
    LeaderEstimate,
    avoidance,
    formation_speed_factor,
    formation_velocity,
    limit_velocity,
    offset_target,
    slot_offset,
    turn_first,
)


def test_slots_fill_rows_behind_the_leader_on_the_unburned_right_side():
    fp = FormationParams(spacing_m=15.0, lanes=3)
    assert [slot_offset(k, fp) for k in (1, 2, 3, 4)] == [
        (-15.0, 0.0),
        (-15.0, -15.0),
        (-15.0, -30.0),
        (-30.0, 0.0),
    ]
    with pytest.raises(ValueError, match="slots start at 1"):
        slot_offset(0, fp)


def test_target_is_leader_plus_rotated_offset():
    est = LeaderEstimate(0.0, 100.0, 50.0, 120.0, math.pi / 2, 0.0, 10.0)
    target, v = offset_target(est, 1, 1.0, FormationParams(spacing_m=15.0))
    # Heading north, one second later at 10 m/s; slot 1 is 15 m behind (south).
    assert np.allclose(target, [100.0, 45.0])
    assert np.allclose(v, [0.0, 10.0])


def test_outer_slots_need_more_speed_on_a_left_turn():
    slots = [(-15.0, -30.0)]
    assert formation_speed_factor(0.0, slots) == 1.0
    assert formation_speed_factor(1 / 80, slots) > 1.3


def test_follower_ahead_of_its_slot_slows_along_the_course_instead_of_flying_back():
    # The slot moves north at 4 m/s and lies 15 m behind (south of) the follower, as after a
    # handover to a leader that flew behind the followers.
    fp = FormationParams()
    me, target, v_t, none = np.zeros(2), np.array([0.0, -15.0]), np.array([0.0, 4.0]), np.zeros(2)
    plain = formation_velocity(me, target, v_t, none, FormationParams(min_along_mps=None))
    assert plain[1] < -2.0  # the plain law sends it south, against the course
    cmd = formation_velocity(me, target, v_t, none, fp)
    assert cmd[1] >= 0.0 and abs(cmd[0]) <= fp.lateral_min_mps + 1e-9
    # Nearly stopped, 5 m beside its slot: it closes the side error slowly, not broadside.
    cmd = formation_velocity(me, np.array([5.0, -15.0]), v_t, none, fp)
    assert cmd[1] == pytest.approx(0.0) and cmd[0] == pytest.approx(fp.lateral_min_mps)


def test_follower_near_its_slot_gets_the_plain_command():
    fp = FormationParams()
    me, target, v_t = np.zeros(2), np.array([1.5, -2.0]), np.array([0.0, 8.0])
    cmd = formation_velocity(me, target, v_t, np.zeros(2), fp)
    assert np.allclose(cmd, v_t + fp.k_pos_per_s * (target - me))


def test_turn_first_brakes_a_command_that_points_backwards():
    v_now = np.array([12.0, 0.0])
    assert np.allclose(turn_first(np.array([12.0, 1.0]), v_now), [12.0, 1.0])
    assert np.allclose(turn_first(np.array([0.0, 12.0]), v_now), [0.0, 12.0])  # 90 deg
    back = turn_first(np.array([-12.0, 0.0]), v_now)
    assert np.hypot(*back) == pytest.approx(6.0) and back[0] < 0


def test_velocity_limits_clip_speed_and_acceleration():
    out = limit_velocity(np.array([30.0, 0.0]), np.zeros(2), 0.1, 15.0, 4.0)
    assert np.hypot(*out) == pytest.approx(0.4)
    out = limit_velocity(np.array([30.0, 0.0]), np.array([14.9, 0.0]), 0.1, 15.0, 4.0)
    assert np.hypot(*out) == pytest.approx(15.0)


def test_buffer_conflict_needs_the_same_altitude_layer_and_has_hysteresis():
    p = AvoidParams(buffer_m=8.0, layer_m=6.0, warn_factor=1.8, clear_factor=2.2)
    me = np.array([0.0, 0.0, 100.0])
    near_same_layer = np.array([10.0, 0.0, 102.0])
    near_other_layer = np.array([10.0, 0.0, 108.0])
    rep, conflict, _ = avoidance(me, [near_same_layer], p, in_avoid=False)
    assert conflict and rep[0] < 0  # pushed away from the peer
    assert not avoidance(me, [near_other_layer], p, in_avoid=False)[1]
    at_16 = np.array([16.0, 0.0, 100.0])  # outside warn (14.4 m), inside clear (17.6 m)
    assert not avoidance(me, [at_16], p, in_avoid=False)[1]
    assert avoidance(me, [at_16], p, in_avoid=True)[1]
