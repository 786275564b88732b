"""summary.json's per-agent ending: an agent that was killed or stopped early is not listed
in the role it last reported (a killed leader is not a second leader)."""

from __future__ import annotations

import pytest

from swarm.inproc import MissionConfig, run_mission
from swarm.report import summarize
from tests.swarm._fakes import FakePerception, fake_sim


@pytest.fixture(scope="module")
def killed_run():
    cfg = MissionConfig(
        n_agents=3, scenario="wind-driven", camera_hz=5.0, duration_s=10.0, kill_leader_at_s=5.0
    )
    return run_mission(cfg, sim_api=fake_sim(), perception_factory=FakePerception)


def test_the_killed_leader_is_marked_killed_and_not_alive_at_end(killed_run):
    agents = {a["id"]: a for a in killed_run["agents"]}
    victim = killed_run["kill"]["agent"]
    assert agents[victim]["final_role"] == "killed"
    assert agents[victim]["alive_at_end"] is False
    assert agents[victim]["last_role"] == "leader"


def test_after_a_leader_kill_exactly_one_agent_ends_as_leader(killed_run):
    roles = [a["final_role"] for a in killed_run["agents"]]
    assert roles.count("leader") == 1
    survivors = [a for a in killed_run["agents"] if a["id"] != killed_run["kill"]["agent"]]
    assert all(a["alive_at_end"] for a in survivors)


def _records(agent: int, t_end_s: float, role: str) -> list[dict]:
    base = {"id": agent, "x": 0.0, "y": 30.0 * agent, "z": 50.0 + 10 * agent, "vx": 0.0}
    return [
        {**base, "vy": 0.0, "t_s": k * 0.2, "role": role, "mode": "NOMINAL"}
        for k in range(round(t_end_s / 0.2) + 1)
    ]


def test_an_agent_whose_truth_stream_ended_early_is_stopped():
    truth = _records(0, 20.0, "leader") + _records(1, 8.0, "follower")
    summary = summarize(truth, [], "wind-driven", 0)
    agents = {a["id"]: a for a in summary["agents"]}
    assert agents[0]["final_role"] == "leader" and agents[0]["alive_at_end"] is True
    assert agents[1]["final_role"] == "stopped" and agents[1]["alive_at_end"] is False


def test_an_exited_event_marks_the_agent_stopped():
    truth = _records(0, 20.0, "leader") + _records(1, 20.0, "follower")
    events = [{"t_s": 19.9, "agent": 1, "kind": "exited", "code": 1}]
    agents = {a["id"]: a for a in summarize(truth, events, "wind-driven", 0)["agents"]}
    assert agents[1]["final_role"] == "stopped" and agents[1]["last_role"] == "follower"
