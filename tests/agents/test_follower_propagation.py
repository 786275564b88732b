"""A follower that hears nothing for a while flies its leader along the received perimeter."""

from __future__ import annotations

import math

import numpy as np

import codec
from agents import events as ev
from agents.agent import Agent
from agents.params import AgentParams


def test_leader_is_propagated_along_the_received_perimeter_through_a_gap():
    r_fire, standoff, v = 100.0, 15.0, 10.0
    a = np.linspace(0, 2 * np.pi, 180, endpoint=False)
    circle = tuple((r_fire * math.cos(t), r_fire * math.sin(t)) for t in a)
    agent = Agent(AgentParams(agent_id=1, n_agents=2), now_s=0.0)
    r = r_fire + standoff
    g = codec.Guidance(
        sender=0,
        seq=0,
        ts_ms=1000,
        term=0,
        gsd_m=0.18,
        eps_m=0.5,
        pose=codec.Pose(r, 0.0, 120.0, math.pi / 2),  # on the stand-off line, heading north
        v_mps=v,
        polylines=(codec.Polyline(circle, True),),
    )
    agent.handle(ev.MessageReceived(0, g, 1.0), 1.0)
    gap_s = 2.5
    est = agent._leader_now(1.0 + gap_s)
    truth_angle = v * gap_s / r  # the leader really flies around the stand-off circle
    truth = np.array([r * math.cos(truth_angle), r * math.sin(truth_angle)])
    straight = np.array([r, v * gap_s])
    err = float(np.hypot(est.x_m - truth[0], est.y_m - truth[1]))
    assert err < 0.5 * float(np.hypot(*(straight - truth)))
    assert math.hypot(est.x_m, est.y_m) > r_fire  # still outside the fire
