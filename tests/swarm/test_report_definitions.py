"""``report.summarize`` figures on hand-made truth records: latency, age and loop definitions."""

from __future__ import annotations

import pytest

from swarm.figures import SETTLE_S
from swarm.report import summarize


def _rec(i, t_s, role, **kw):
    return {
        "id": i,
        "t_s": t_s,
        "x": 100.0 * i,
        "y": 0.0,
        "z": 80.0,
        "vx": 0.0,
        "vy": 0.0,
        "role": role,
        "leader": 0,
        "valid_leader": False,
        **kw,
    }


@pytest.fixture(scope="module")
def summary():
    recs = [
        _rec(0, 0.0, "leader", loop_ms=[40.0, 60.0]),
        _rec(0, 20.0, "leader", loop_ms=[50.0]),
        # Receipts [recv_s, ts_s, sender, term, seq]: latencies 10, 20, 30, 40 ms.
        _rec(1, 0.0, "follower", guidance_rx=[[1.01, 1.0, 0, 0, 0], [1.52, 1.5, 0, 0, 1]]),
        _rec(1, 5.0, "follower", guidance_age_s=9.0),  # before the settle: not counted
        _rec(1, SETTLE_S + 1.0, "follower", guidance_age_s=0.2, guidance_rx=[[2.03, 2.0, 0, 0, 2]]),
        _rec(1, 20.0, "follower", guidance_age_s=0.4, guidance_rx=[[2.54, 2.5, 0, 0, 3]]),
        _rec(2, 20.0, "leader", guidance_age_s=5.0),  # a leader's age is not counted
    ]
    return summarize(recs, [], "calm", 0)


def test_guidance_latency_is_receive_time_minus_the_message_timestamp(summary):
    lat = summary["guidance_latency_ms"]
    assert lat["p50"] == pytest.approx(25.0)
    assert lat["p95"] == pytest.approx(38.5)
    assert lat["p99"] == pytest.approx(39.7)


def test_guidance_age_counts_settled_follower_samples_only(summary):
    # Only the two settled follower samples (200 and 400 ms): p95 = 200 + 0.95 * 200.
    assert summary["guidance_age_ms_p95"] == pytest.approx(390.0)


def test_loop_ms_percentiles_pool_every_leader_sample(summary):
    assert summary["loop_ms"]["p50"] == pytest.approx(50.0)
    assert summary["loop_ms"]["p95"] == pytest.approx(59.0)
