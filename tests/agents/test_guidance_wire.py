"""What the leader puts on the wire: eps_m is the tolerance applied to the polylines sent,
v_mps the commanded forward speed."""

from __future__ import annotations

import math

import numpy as np
import pytest

import codec
from agents import events as ev
from agents.agent import Agent
from agents.params import AgentParams


def _nav(t_s, vx=0.0, vy=0.0):
    return ev.NavSolution(
        t_s=t_s, x_m=0.0, y_m=0.0, z_m=80.0, vx_mps=vx, vy_mps=vy, vz_mps=0.0, yaw_rad=0.0,
        pos_sigma_m=0.5, gnss_status=0, gnss_degraded=False, dr_elapsed_s=0.0, dr_timed_out=False,
    )  # fmt: skip


def _frame(t_s, eps_m, n=12, r_m=40.0):
    u = np.linspace(0, 2 * np.pi, n, endpoint=False)
    poly = tuple((60.0 + r_m * math.cos(a), r_m * math.sin(a)) for a in u)
    return ev.SensorFrame(
        t_s=t_s, polylines_m=(poly,), closed=(True,), confidence=0.9, gsd_m=0.2,
        footprint_m=((-100.0, -100.0), (200.0, -100.0), (200.0, 100.0), (-100.0, 100.0)),
        eps_m=eps_m,
    )  # fmt: skip


def _guidance(actions):
    return [a.message for a in actions if isinstance(a, ev.Publish) and a.key == "guidance"]


def _lead_one_frame(agent, eps_m, t_s=0.0, **frame_kw):
    agent.handle(_nav(t_s), t_s)
    agent.handle(_frame(t_s, eps_m, **frame_kw), t_s)
    return _guidance(agent.handle(ev.Tick(t_s, 1.0), t_s))


def test_leader_sends_the_pipelines_eps_when_the_perimeter_fits_the_budget():
    (g,) = _lead_one_frame(Agent(AgentParams(agent_id=0, n_agents=2)), eps_m=0.1)
    assert g.eps_m == 0.1
    assert len(g.polylines[0].points) == 12  # sent as simplified by the pipeline


def test_budget_fit_reports_the_raised_eps_it_applied():
    # 80 bytes: 31 fixed, 20 for the footprint, the rest for the fitted front
    agent = Agent(AgentParams(agent_id=0, n_agents=2, byte_budget=80))
    (g,) = _lead_one_frame(agent, eps_m=0.1, n=400, r_m=80.0)
    assert codec.encoded_size(g) <= 80
    assert g.eps_m > 0.1
    assert len(g.polylines[0].points) < 400


def test_a_follower_that_takes_over_sends_its_own_frames_eps_not_the_last_received():
    agent = Agent(AgentParams(agent_id=1, n_agents=2, force_claim=(1.0, 5)))
    agent.handle(_nav(0.0), 0.0)
    old = codec.Guidance(
        sender=0, seq=0, ts_ms=0, term=0, gsd_m=0.5, eps_m=3.0,
        pose=codec.Pose(0.0, 0.0, 80.0, 0.0), v_mps=5.0,
        polylines=(codec.Polyline(((0.0, 0.0), (50.0, 0.0), (50.0, 50.0)), True),),
    )  # fmt: skip
    agent.handle(ev.MessageReceived(0, old, 0.0), 0.0)
    assert agent.perimeter_eps_m == 3.0
    # Claiming, it announces the term at once with the perimeter it has: the received
    # polylines, which carry the tolerance they were simplified with.
    (first,) = _guidance(agent.handle(ev.Tick(1.0, 1.0), 1.0))
    assert agent.is_leader and first.term == 5
    assert first.eps_m == 3.0 and len(first.polylines[0].points) == 3
    agent.handle(_frame(1.1, eps_m=0.1), 1.1)
    (own,) = _guidance(agent.handle(ev.Tick(1.5, 1.0), 1.5))
    assert own.eps_m == 0.1 and len(own.polylines[0].points) == 12


def test_v_mps_is_the_commanded_forward_speed_not_the_measured_ground_speed():
    agent = Agent(AgentParams(agent_id=0, n_agents=1))
    for k in range(6):  # the command ramps up from 0 (acceleration limit); ground speed 6 m/s
        t = 0.1 * k
        agent.handle(_nav(t, vx=6.0), t)
        agent.handle(_frame(t, eps_m=0.1), t)
        sent = _guidance(agent.handle(ev.Tick(t, 1.0), t))
    (g,) = sent
    v_cmd = math.hypot(agent.cmd_v[0], agent.cmd_v[1])
    assert abs(v_cmd - 6.0) > 1.0
    assert abs(g.v_mps - v_cmd) <= 0.01


def test_the_guidance_carries_the_frames_footprint_and_which_segments_run_along_it():
    # a front cut by the footprint's east edge x = 100: its vertices beyond it are on the edge
    agent = Agent(AgentParams(agent_id=0, n_agents=2))
    agent.handle(_nav(0.0), 0.0)
    cut = ((60.0, -20.0), (100.0, -30.0), (100.0, 30.0), (60.0, 20.0), (40.0, 0.0))
    fp = ((-100.0, -100.0), (100.0, -100.0), (100.0, 100.0), (-100.0, 100.0))
    frame = ev.SensorFrame(
        t_s=0.0, polylines_m=(cut,), closed=(True,), confidence=0.9, gsd_m=0.2,
        footprint_m=fp, eps_m=0.1,
    )  # fmt: skip
    agent.handle(frame, 0.0)
    (g,) = _guidance(agent.handle(ev.Tick(0.0, 1.0), 0.0))
    back = codec.decode(codec.encode(g))
    assert back.footprint == fp
    assert back.polylines[0].border == ((1, 1),)  # (100, -30) -> (100, 30)
    assert back.confidence == pytest.approx(0.9, abs=0.5 / 255)
    # a follower steers by the same meaning: it takes the runs from the wire
    follower = Agent(AgentParams(agent_id=1, n_agents=2))
    follower.handle(_nav(0.0), 0.0)
    follower.handle(ev.MessageReceived(0, back, 0.0), 0.0)
    assert follower.perimeter_border == agent.perimeter_border == (((1, 1),),)
