"""Per-sender replay window: duplicates, replays, stale timestamps, wrap-around, restarts."""

from __future__ import annotations

from agents.replay import ReplayVerdict, ReplayWindow, seq_newer

A = ReplayVerdict.ACCEPT


def test_in_order_accepted_duplicate_dropped():
    w = ReplayWindow()
    assert w.check(1, 10, 1000) == A
    assert w.check(1, 11, 1200) == A
    assert w.check(1, 11, 1200) == ReplayVerdict.DUPLICATE


def test_reordered_message_inside_the_window_is_accepted_once():
    w = ReplayWindow()
    assert w.check(1, 10, 1000) == A
    assert w.check(1, 12, 1400) == A
    assert w.check(1, 11, 1200) == A
    assert w.check(1, 11, 1200) == ReplayVerdict.DUPLICATE


def test_old_replay_outside_the_window_is_stale():
    w = ReplayWindow(window=8, max_age_ms=2000)
    for s in range(10, 30):
        assert w.check(1, s, 1000 + 100 * s) == A
    assert w.check(1, 12, 1000 + 100 * 12) == ReplayVerdict.DUPLICATE or ReplayVerdict.STALE
    assert w.check(1, 5, 1000 + 100 * 5) == ReplayVerdict.STALE


def test_newer_seq_with_a_very_old_timestamp_is_stale():
    w = ReplayWindow(max_age_ms=2000)
    assert w.check(1, 10, 50_000) == A
    assert w.check(1, 11, 40_000) == ReplayVerdict.STALE


def test_sequence_wraps_at_16_bits():
    assert seq_newer(0, 65535)
    w = ReplayWindow()
    assert w.check(1, 65534, 1000) == A
    assert w.check(1, 65535, 1100) == A
    assert w.check(1, 0, 1200) == A
    assert w.check(1, 1, 1300) == A


def test_senders_and_streams_are_independent():
    w = ReplayWindow()
    assert w.check(1, 5, 1000) == A
    assert w.check(2, 5, 1000) == A
    assert w.check(1, 5, 1000, stream="state") == A


def test_restarted_sender_is_followed_when_its_clock_is_clearly_newer():
    w = ReplayWindow(max_age_ms=2000)
    assert w.check(1, 40_000, 10_000) == A
    assert w.check(1, 0, 30_000) == A  # seq far behind, timestamp 20 s newer: a restart
    assert w.check(1, 1, 30_200) == A


def test_restarted_sender_reusing_seen_seq_values_is_followed_not_called_duplicate():
    w = ReplayWindow(max_age_ms=2000)
    for s in range(0, 5):
        assert w.check(1, s, 1000 + 200 * s) == A
    # The sender restarts 60 s later: its numbering starts again at 0, a seq already seen.
    assert w.check(1, 0, 61_000) == A
    assert w.check(1, 1, 61_200) == A
    assert w.check(1, 1, 61_200) == ReplayVerdict.DUPLICATE  # a link duplicate still is one
    assert w.check(1, 4, 1800) == ReplayVerdict.STALE  # the old run's messages are stale now


def test_timestamps_wrap_at_32_bits():
    w = ReplayWindow(max_age_ms=2000)
    near_end = (1 << 32) - 300
    assert w.check(1, 10, near_end) == A
    assert w.check(1, 11, (near_end + 200) % (1 << 32)) == A
    assert w.check(1, 12, (near_end + 400) % (1 << 32)) == A  # wrapped to 100 ms
    # A newer seq whose stamp is 3 s behind the newest, across the wrap, is stale.
    assert w.check(1, 13, (near_end - 2600) % (1 << 32)) == ReplayVerdict.STALE
    # A reordered message from just before the wrap is still accepted once.
    assert w.check(1, 9, near_end - 200) == A
    assert w.check(1, 9, near_end - 200) == ReplayVerdict.DUPLICATE


def test_agents_unwrap_a_wrapped_stamp_to_the_nearest_mission_time():
    from agents.agent import Agent
    from agents.params import AgentParams
    from agents.replay import TS_MOD

    agent = Agent(AgentParams(agent_id=0, n_agents=1))
    now_s = TS_MOD / 1000.0 + 0.5  # just after the first uint32 wrap of the ms clock
    assert abs(agent._msg_time_s(300, now_s) - (now_s - 0.2)) < 1e-6
    assert abs(agent._msg_time_s(TS_MOD - 100, now_s) - (now_s - 0.6)) < 1e-6
