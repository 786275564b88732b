"""Chaos while flying, on real processes: the leader is frozen (SIGSTOP) for 5 s and resumed,
then the router is killed and started again, then a follower is killed and started again. A
new leader takes over within 2.5 s of the freeze; the old one comes back with a stale term and
steps down (one leader at every instant after the settle); after the router's restart the
agents reconnect by themselves and one leader leads again within 2.5 s; the restarted follower
takes its old slot and hears the leader (no replay window turns fresh frames away). Every wait
is the mission's own clock; nothing sleeps."""

from __future__ import annotations

import json

import pytest

from swarm.launcher import SwarmLauncher, SwarmOptions
from tests.swarm._missions import leaders_at

pytestmark = pytest.mark.slow

STOP_S = (3.0, 8.0)
OUTAGE_S = (10.0, 12.0)
RESTART_S = (15.5, 16.5)
DURATION_S = 20.0
SETTLE_S = 2.5


@pytest.fixture(scope="module")
def chaos(tmp_path_factory):
    out = tmp_path_factory.mktemp("chaos")
    launcher = SwarmLauncher(
        SwarmOptions(
            n_agents=3,
            scenario="calm",
            duration_s=DURATION_S,
            out_dir=str(out),
            stop_leader_s=STOP_S,
            router_outage_s=OUTAGE_S,
            restart_follower_s=RESTART_S,
        )
    )
    summary = launcher.run()
    events = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    return launcher, summary, events


def test_the_faults_happened_and_were_logged(chaos):
    launcher, _summary, events = chaos
    kinds = [e["kind"] for e in events]
    for kind in (
        "sigstop",
        "sigcont",
        "router_killed",
        "router_restarted",
        "follower_killed",
        "follower_restarted",
    ):
        assert kind in kinds
    assert launcher.stopped_leader["agent"] == 0


def test_a_new_leader_takes_over_within_2_5_s_of_the_freeze(chaos):
    _launcher, summary, _events = chaos
    takeovers = [h for h in summary["handovers"] if STOP_S[0] <= h["t_s"] <= STOP_S[0] + 2.5]
    assert takeovers and takeovers[0]["new"] != 0, summary["handovers"]


def test_the_old_leader_steps_down_and_one_leader_remains(chaos):
    launcher, _summary, _events = chaos
    t = STOP_S[1] + SETTLE_S
    while t < OUTAGE_S[0]:
        leaders = leaders_at(launcher, t)
        assert len(leaders) == 1 and 0 not in leaders, (t, leaders)
        t += 0.25


def test_after_the_router_restart_one_leader_leads_and_is_heard(chaos):
    launcher, _summary, events = chaos
    up_s = next(e["t_s"] for e in events if e["kind"] == "router_restarted")
    t = up_s + SETTLE_S
    assert t < DURATION_S - 2.0
    while t < DURATION_S - 0.5:
        assert len(leaders_at(launcher, t)) == 1, (t, leaders_at(launcher, t))
        t += 0.25
    heard = [
        g
        for r in launcher.truth_records()
        for g in r.get("guidance_rx", [])
        if g[0] >= up_s + SETTLE_S
    ]
    assert {g[2] for g in heard} and len({g[2] for g in heard}) == 1


def test_a_restarted_follower_takes_its_slot_and_hears_the_leader(chaos):
    launcher, _summary, _events = chaos
    victim = launcher.restarted["agent"]
    started_s = launcher.restarted["started_s"]
    records = [r for r in launcher.truth_records() if r["id"] == victim]
    before = [r for r in records if r["t_s"] < RESTART_S[0]]
    after = [r for r in records if r["t_s"] >= started_s]
    assert before and after
    leader = next(iter(leaders_at(launcher, started_s)))
    heard = [g for r in after for g in r.get("guidance_rx", []) if g[2] == leader]
    assert heard, "the restarted follower never heard the leader"
    assert after[-1]["slot"] == before[-1]["slot"]
    assert after[-1]["counters"].get("rejected_replay", 0) == 0


def test_events_of_the_router_outage_reach_the_record_after_it(chaos):
    # while the router is down each agent, alone, notices its peers gone and elects itself:
    # those events are kept and sent once a router carries them again
    _launcher, _summary, events = chaos
    up_s = next(e["t_s"] for e in events if e["kind"] == "router_restarted")
    during = [
        e
        for e in events
        if e["kind"] in ("role", "peer_lost") and OUTAGE_S[0] < e["t_s"] < up_s and "agent" in e
    ]
    assert during, "no event of the outage reached events.jsonl"
