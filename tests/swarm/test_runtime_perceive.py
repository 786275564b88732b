"""The leader's camera frame runs after the step's guidance is out, and what loop_ms counts."""

from __future__ import annotations

import pytest

from swarm.config import AgentConfig
from swarm.inproc import MissionConfig, run_mission
from swarm.runtime import AgentRuntime
from tests.swarm._fakes import FakePerception, fake_sim

CALLS: list[float] = []


class CountingPerception(FakePerception):
    def process(self, t_s, true_pose, est_pose):
        CALLS.append(t_s)
        return super().process(t_s, true_pose, est_pose)


@pytest.fixture(scope="module")
def short():
    cfg = MissionConfig(n_agents=2, scenario="wind-driven", camera_hz=5.0, duration_s=6.0)
    return run_mission(
        cfg, sim_api=fake_sim(), perception_factory=FakePerception, return_result=True
    )


def _sent(res):
    return [s for r in res.truth for s in r.get("sent_guidance", [])]


def test_guidance_carries_the_previous_frame_not_one_processed_at_its_own_instant(short):
    sent = [s for s in _sent(short) if s["src"].get("frame_t_s") is not None]
    assert len(sent) >= 8
    # Camera (5 Hz) and guidance (2 Hz) coincide every second: the frame of that instant
    # runs after the guidance left, so no guidance waits for (or carries) it.
    for s in sent:
        assert s["src"]["frame_t_s"] < s["t_s"] - 1e-9
        assert s["t_s"] - s["src"]["frame_t_s"] <= 1.0 / 5.0 + 1e-6


def test_loop_ms_counts_only_frames_that_a_sent_guidance_carried(short):
    loops = [x for r in short.truth for x in r.get("loop_ms", [])]
    frames_sent = {s["src"]["frame_t_s"] for s in _sent(short) if "frame_t_s" in s["src"]}
    assert loops and all(x > 0 for x in loops)
    # 5 frames/s but 2 guidance/s: one loop sample per frame actually published.
    assert len(loops) <= len(frames_sent)
    assert short.summary["loop_ms"]["p95"] > 0


def test_step_without_perceive_runs_no_frame_and_perceive_runs_the_due_one():
    CALLS.clear()
    rt = AgentRuntime(
        AgentConfig(agent_id=0, n_agents=1, scenario="wind-driven", camera_hz=5.0),
        sim_api=fake_sim(),
        perception_factory=CountingPerception,
    )
    out = rt.step(0.0, perceive=False)
    assert CALLS == []
    assert any(k == "guidance" for k, _p in out.publish)
    rt.perceive(0.0)
    assert CALLS == [0.0]
    rt.perceive(0.0)  # not due again until 0.2 s
    assert CALLS == [0.0]
    rt.step(0.2)  # the default keeps the camera inside step
    assert CALLS == [0.0, 0.2]
