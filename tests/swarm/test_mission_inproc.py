"""Whole missions on the in-memory bus with simulated time (analytic fire, stand-in camera).

Figures asserted here are the issue's goals at 0 % loss: formation RMS <= 2 m after a 10 s
settle, minimum separation never below the collision buffer, a killed leader replaced (new
guidance at every follower) within 2.5 s at 2 Hz, two simultaneous claimants converging, and
SAFE_HOLD after a GNSS outage longer than tau_max.
"""

from __future__ import annotations

import pytest

from swarm.inproc import MissionConfig, MissionError, run_mission
from tests.swarm._fakes import FakePerception, fake_sim


def mission(**kw):
    cfg = MissionConfig(**{"n_agents": 4, "scenario": "wind-driven", "camera_hz": 5.0, **kw})
    return run_mission(
        cfg, sim_api=fake_sim(), perception_factory=FakePerception, return_result=True
    )


@pytest.fixture(scope="module")
def nominal():
    return mission(duration_s=25.0)


def test_formation_rms_within_2_m_after_settle_at_zero_loss(nominal):
    s = nominal.summary
    assert s["formation_samples"] > 100
    assert s["formation_rms_m"] <= 2.0, s["formation_rms_m"]


def test_minimum_separation_never_below_the_collision_buffer(nominal):
    s = nominal.summary
    assert s["collision_violations"] == 0
    assert s["min_separation_m"] >= s["collision_buffer_m"]


def test_guidance_flows_every_follower_and_nobody_hands_over(nominal):
    s = nominal.summary
    assert s["handovers"] == []
    assert s["messages"]["malformed"] == 0
    for a in s["agents"]:
        if a["id"] != 0:
            assert a["guidance_rx"] >= 2.0 * 25 - 2
    assert s["guidance_age_ms_p95"] <= 600
    # The fake perception reports the true fire, so this checks the path, not perception:
    # perimeter -> budget fit -> wire -> follower -> report's footprint IoU. Perception quality
    # on the real sim is asserted in test_mission_real_sim.py.
    assert s["perimeter_iou"] > 0.9
    assert s["guidance_bytes"]["max"] <= 250


def test_truth_records_carry_what_the_report_needs(nominal):
    rec = nominal.truth[-1]
    for key in ("id", "pid", "t_s", "x", "y", "z", "role", "mode", "term", "leader", "counters"):
        assert key in rec


@pytest.mark.parametrize("liveliness", [True, False], ids=["liveliness", "silence"])
def test_killed_leader_is_replaced_at_every_follower_within_2_5_s(liveliness):
    res = mission(duration_s=14.0, kill_leader_at_s=8.0, liveliness=liveliness)
    kill = res.summary["kill"]
    assert kill["agent"] == 0
    assert kill["new_leader"] in (1, 2, 3)
    assert kill["replaced_within_s"] is not None
    assert kill["replaced_within_s"] <= 2.5, kill
    h = res.summary["handovers"]
    assert len(h) == 1 and h[0]["old"] == 0 and h[0]["new"] == kill["new_leader"]
    # The new leader started its own perception.
    new = res.runtimes[kill["new_leader"]]
    assert new.agent.is_leader and new.perception.running


def test_two_simultaneous_claimants_converge_on_one_leader():
    res = mission(
        duration_s=12.0,
        per_agent=((2, (("force_claim", (6.0, 1)),)), (3, (("force_claim", (6.0, 1)),))),
    )
    leaders = [i for i, rt in res.runtimes.items() if rt.agent.is_leader]
    assert leaders == [2]  # same term: the lowest id wins; the old leader saw a higher term
    terms = {rt.agent.lead.term for rt in res.runtimes.values()}
    assert terms == {1}
    assert {rt.agent.lead.leader for rt in res.runtimes.values()} == {2}


def test_gnss_outage_longer_than_tau_max_goes_to_safe_hold_and_climbs():
    res = mission(
        n_agents=2,
        duration_s=20.0,
        tau_max_s=6.0,
        scenario_overrides=(("gnss_schedule", ((4.0, 30.0, "lost"),)),),
    )
    modes = [(e["agent"], e["new"]) for e in res.events if e["kind"] == "mode"]
    assert (1, "DEGRADED") in modes and (1, "SAFE_HOLD") in modes
    last = [r for r in res.truth if r["id"] == 1][-1]
    assert last["mode"] == "SAFE_HOLD"
    first = next(r for r in res.truth if r["id"] == 1)
    assert last["z"] > first["z"] + 10.0  # climbing towards the safe altitude
    assert abs(last["vx"]) < 1.0 and abs(last["vy"]) < 1.0  # holding


@pytest.fixture(scope="module")
def outage_20s():
    return mission(
        n_agents=2,
        duration_s=30.0,
        scenario_overrides=(("gnss_schedule", ((5.0, 25.0, "lost"),)),),
    )


def test_a_20_s_gnss_outage_inside_tau_max_stays_degraded_and_recovers(outage_20s):
    res = outage_20s
    modes = [(e["agent"], e["new"]) for e in res.events if e["kind"] == "mode"]
    assert (0, "DEGRADED") in modes and (0, "NOMINAL") in modes
    assert not any(m == "SAFE_HOLD" for _a, m in modes)


def test_a_20_s_gnss_outage_in_formation_flight_ends_within_5_m(outage_20s):
    # One mission here; tests/agents/test_nav_filter.py checks the filter over 10 seeds of
    # formation-like flight with the sim's IMU and GNSS (bias estimation, agents/nav.py) and
    # on four seeds whose gyro bias is a 2-sigma draw (the worst case over mission seeds).
    res = outage_20s
    for i in (0, 1):
        end = [r for r in res.truth if r["id"] == i and 24.0 <= r["t_s"] <= 25.0]
        assert end and all(r["gnss"] == 2 for r in end)  # still dead-reckoning
        assert max(r["nav_err_m"] for r in end) <= 5.0


def test_bad_mission_config_names_the_field():
    with pytest.raises(MissionError, match="kill_leader_at_s"):
        MissionConfig(duration_s=10, kill_leader_at_s=20)
    with pytest.raises(MissionError, match="n_agents"):
        MissionConfig(n_agents=0)


def test_perimeter_slot_formation_spreads_followers_along_the_leaders_track():
    res = mission(duration_s=25.0, formation="perimeter-slot")
    s = res.summary
    assert s["formation"] == "perimeter-slot"
    assert s["collision_violations"] == 0
    assert s["formation_rms_m"] <= 2.0, s["formation_rms_m"]
    # Followers fly in file behind the leader: slot k about k * spacing behind it.
    lead = res.runtimes[0].truth
    for i in (1, 2, 3):
        f = res.runtimes[i].truth
        d = ((f.x_m - lead.x_m) ** 2 + (f.y_m - lead.y_m) ** 2) ** 0.5
        assert 0.6 * 15.0 * i < d < 1.2 * 15.0 * i


def test_a_leader_with_a_failing_battery_hands_over_on_purpose():
    res = mission(duration_s=14.0, per_agent=((0, (("battery_drop", (5.0, 0.1)),)),))
    h = res.summary["handovers"]
    assert len(h) == 1 and h[0]["old"] == 0 and h[0]["new"] != 0
    assert 7.0 <= h[0]["t_s"] <= 8.5  # after weak_hold_s (2 s) of low health
    assert not res.runtimes[0].agent.is_leader
    assert res.runtimes[h[0]["new"]].agent.is_leader
    reasons = [e.get("reason") for e in res.events if e["kind"] == "role" and e["agent"] == 0]
    assert "resigned_low_health" in reasons
