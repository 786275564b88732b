"""Which followers the leader slows down for (``LeaderDuty._worst_slot_error_m``)."""

from __future__ import annotations

import numpy as np
import pytest

from agents.agent import Agent, _Peer
from agents.formation import FormationParams, slot_offset
from agents.params import AgentParams


def _leader_with_follower_at(along_m: float, across_m: float) -> tuple[Agent, np.ndarray]:
    """Agent 0 leading east from the origin; follower 1 offset from its slot 1 (15 m behind)
    by ``along_m`` (+ ahead) and ``across_m`` (+ left)."""
    fp = FormationParams(spacing_m=15.0)
    leader = Agent(AgentParams(agent_id=0, n_agents=2, formation_params=fp))
    slot = np.array(slot_offset(1, fp))
    xy = slot + np.array([along_m, across_m])
    leader.peers[1] = _Peer(0.0, np.array([xy[0], xy[1], 0.0]), np.zeros(3), 0, 0, 0)
    return leader, np.zeros(3)


@pytest.mark.parametrize(
    ("along_m", "across_m", "worst_m"),
    [
        (-3.0, 4.0, 5.0),  # behind and beside: the whole error
        (0.0, 4.0, 4.0),  # beside
        (5.0, 4.0, 2.0),  # half the error scale ahead: half its side error
        (15.0, 4.0, 0.0),  # far ahead (a new leader's slot behind it): not waited for
    ],
)
def test_leader_waits_for_followers_behind_or_beside_not_far_ahead(along_m, across_m, worst_m):
    leader, me = _leader_with_follower_at(along_m, across_m)
    assert leader.p.slot_error_scale_m == 10.0
    assert leader._worst_slot_error_m(me, 0.0) == pytest.approx(worst_m)
