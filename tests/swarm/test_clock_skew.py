"""Clock skew as a chaos knob: which agent runs how far off, and its truth put back on the
true clock (what it perceived left as it was)."""

from __future__ import annotations

import json

from swarm.children import agent_clock_skew_s
from swarm.process import _on_true_clock


def test_the_leader_keeps_the_true_clock_and_followers_alternate():
    assert [agent_clock_skew_s(0.5, k) for k in range(5)] == [0.0, 0.5, -0.5, 0.5, -0.5]
    assert [agent_clock_skew_s(0.0, k) for k in range(3)] == [0.0, 0.0, 0.0]


def test_a_truth_record_goes_back_on_the_true_clock_and_keeps_what_was_perceived():
    rec = {"id": 1, "t_s": 10.5, "guidance_rx": [[10.4, 9.9, 0, 1, 7]], "x_m": 3.0}
    out = json.loads(_on_true_clock(json.dumps(rec).encode(), 0.5))
    assert out["t_s"] == 10.0
    assert out["guidance_rx"] == rec["guidance_rx"] and out["x_m"] == 3.0
