"""Chaos while flying, on real processes: the leader is frozen (SIGSTOP) for 5 s and resumed,
then the router is killed and started again, then a follower is killed and started again. A
new leader takes over within 2.5 s of the freeze; the old one comes back with a stale term and
steps down (one leader at every instant after the settle); after the router's restart the
agents reconnect by themselves and one leader leads again within 2.5 s; the restarted follower
takes its old slot, where its airframe was, and hears the leader (no replay window turns fresh
frames away).

Faults stacked on the freeze: GNSS is lost for every agent from before the freeze until after
it (the handover happens on dead reckoning), and the thermal camera freezes (a flat-field
correction) just after the new leader has taken over: it holds its last observed perimeter
instead of sending the frozen image georeferenced at a new pose. Every wait is the mission's
own clock; nothing sleeps."""

from __future__ import annotations

import json
import math

import pytest

from swarm.launcher import SwarmLauncher, SwarmOptions
from tests.swarm._missions import leaders_at

pytestmark = pytest.mark.slow

STOP_S = (3.0, 8.0)
OUTAGE_S = (10.0, 12.0)
RESTART_S = (14.5, 15.5)
DURATION_S = 18.5
SETTLE_S = 2.5
GNSS_LOST_S = (2.0, 9.0)  # stacked: the handover happens on dead reckoning
FFC_S = (5.5, 7.0)  # stacked: the new leader's thermal camera freezes
CAMERA_PERIOD_S = 1.0 / 9.0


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
            scenario_overrides=(
                ("gnss_schedule", ((*GNSS_LOST_S, "lost"),)),
                ("ffc_schedule", (FFC_S,)),
            ),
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
    # its airframe held where the killed process left it: the new process starts there
    gap_m = math.hypot(after[0]["x"] - before[-1]["x"], after[0]["y"] - before[-1]["y"])
    assert gap_m <= 2.0 + 15.0 * (after[0]["t_s"] - started_s), (gap_m, after[0]["t_s"])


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


def test_stacked_gnss_loss_the_handover_flies_on_dead_reckoning_and_recovers(chaos):
    launcher, _summary, _events = chaos
    records = launcher.truth_records()
    lost = [r for r in records if GNSS_LOST_S[0] + 0.5 < r["t_s"] < GNSS_LOST_S[1] - 0.5]
    assert lost and all(r["gnss"] != 0 for r in lost), {r["gnss"] for r in lost}
    # 7 s on the IMU alone: the estimate drifts, but by metres, not tens of metres
    assert max(r["nav_err_m"] for r in lost) < 5.0
    back = [r for r in records if GNSS_LOST_S[1] + 0.6 < r["t_s"] < OUTAGE_S[0]]
    assert back and all(r["gnss"] == 0 and r["nav_err_m"] < 5.0 for r in back)


def test_stacked_camera_freeze_the_new_leader_holds_its_last_observed_perimeter(chaos):
    launcher, summary, _events = chaos
    new = next(h["new"] for h in summary["handovers"] if h["t_s"] >= STOP_S[0])
    assert new != 0
    records = [r for r in launcher.truth_records() if r["id"] == new]
    held = max(r["counters"].get("frames_repeated", 0) for r in records)
    assert held >= 5, held  # ~13 frames repeat in the 1.5 s freeze at 9 Hz
    assert summary["thermal_frames_held"] >= held
    sent = [s for r in records for s in r.get("sent_guidance", [])]
    during = [s for s in sent if FFC_S[0] + 2 * CAMERA_PERIOD_S < s["t_s"] < FFC_S[1]]
    later = [s for s in sent if FFC_S[1] + 0.6 < s["t_s"] < OUTAGE_S[0]]
    assert during and later
    # through the freeze the perimeter is the last real frame's, not a frozen one re-posed
    assert all(s["src"]["frame_t_s"] <= FFC_S[0] + CAMERA_PERIOD_S + 0.05 for s in during)
    assert all(s["src"]["frame_t_s"] >= FFC_S[1] for s in later)


def test_the_chaos_summary_follows_the_one_schema(chaos):
    from tests.swarm._schema import check_summary_file

    launcher, summary, _events = chaos
    written = check_summary_file(launcher.out_dir / "summary.json")
    assert written["thermal_frames_held"] == summary["thermal_frames_held"]
