"""A team over three "hosts": Linux network namespaces on one bridge (``swarm.hosts``), a Zenoh
router per host joined router to router, the leader, the followers and the ground bridge on
different hosts. One mission: the last host is cut off for 5 s and joins again (one leader and
one term after the heal, nothing crashed), then the leader is killed (a new one within 2.5 s,
heard on every host). ``python -m bench.hosts_bench`` compares the figures with one host.
Needs root (CI runs as root); elsewhere it skips."""

from __future__ import annotations

import json
import subprocess

import pytest

from swarm.hosts import available

pytestmark = [pytest.mark.slow]

_WHY_NOT = available()
if _WHY_NOT is not None:
    pytest.skip(f"no network namespaces here: {_WHY_NOT}", allow_module_level=True)

from swarm.launcher import SwarmLauncher, SwarmOptions  # noqa: E402
from tests.swarm._missions import leaders_at  # noqa: E402

CUT_S = (3.0, 8.0)
KILL_AT_S = 11.5
DURATION_S = 14.0
SETTLE_S = 2.5


@pytest.fixture(scope="module")
def mission(tmp_path_factory):
    out = tmp_path_factory.mktemp("hosts")
    launcher = SwarmLauncher(
        SwarmOptions(
            n_agents=4,
            scenario="calm",
            out_dir=str(out),
            duration_s=DURATION_S,
            hosts=3,
            partition_s=CUT_S,
            kill_leader_at_s=KILL_AT_S,
            ground_argv=("--geojson", str(out / "fire.geojson"), "--quiet"),
        )
    )
    summary = launcher.run()
    events = [json.loads(x) for x in (out / "events.jsonl").read_text().splitlines()]
    return launcher, summary, events, out


def test_the_team_runs_on_three_hosts_and_leaves_nothing_behind(mission):
    launcher, summary, _events, out = mission
    assert launcher.placement.agent_host == (1, 2, 3, 1)
    assert launcher.placement.ground_host == 3
    assert summary["messages"]["received"] > 0 and summary["messages"]["malformed"] == 0
    assert (out / "fire.geojson").exists()  # the bridge on host 3 heard the team
    left = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout
    assert launcher.netns.tag not in left


def test_a_healed_partition_leaves_one_leader_and_one_term(mission):
    launcher, _summary, events, _out = mission
    kinds = [e["kind"] for e in events]
    assert "partition" in kinds and "partition_healed" in kinds
    assert not any(e["kind"] == "exited" for e in events)  # nothing crashed
    # After the heal the two sides' terms converge and there is never more than one leader.
    # (The leader elected on the cut-off host may then hand over to a healthier agent: a
    # leaderless instant of an orderly handover is allowed; two leaders at once are not.)
    t = CUT_S[1] + SETTLE_S
    while t < KILL_AT_S:
        assert len(leaders_at(launcher, t)) <= 1, (t, leaders_at(launcher, t))
        t += 0.25
    settled_s = KILL_AT_S - 0.2
    leaders = leaders_at(launcher, settled_s)
    assert len(leaders) == 1, (settled_s, leaders)
    latest = {}
    for r in launcher.truth_records():
        if settled_s - 1.0 <= r["t_s"] <= settled_s:
            latest[r["id"]] = r["term"]
    assert set(latest.values()) == set(leaders.values()), (latest, leaders)


def test_a_killed_leader_is_replaced_within_2_5_s_and_heard_on_every_host(mission):
    # Every survivor, on every host, hears the new leader's guidance within 2.5 s of the kill.
    # (Not the summary's handover gap_s: that counts from each survivor's last guidance of the
    # old term, and the host cut off until 8 s can still be catching up with the term after the
    # heal, TCP's retransmission back-off included, when the leader is killed at 11.5 s.)
    launcher, summary, _events, _out = mission
    kill_s, victim = launcher.killed["t_s"], launcher.killed["agent"]
    late = [h for h in summary["handovers"] if h["t_s"] >= KILL_AT_S - 0.1]
    assert late, summary["handovers"]
    new, term = late[0]["new"], late[0]["term"]
    for i in range(4):
        if i in (new, victim):
            continue
        heard = [
            g[0]
            for r in launcher.truth_records()
            if r["id"] == i
            for g in r.get("guidance_rx", [])
            if g[0] > kill_s and g[2] == new and g[3] >= term
        ]
        host = launcher.placement.agent_host[i]
        assert heard, f"agent {i} on host {host} never heard {new}"
        assert min(heard) - kill_s <= 2.5, (i, host, min(heard) - kill_s, summary["handovers"])
