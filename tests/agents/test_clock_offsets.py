"""Peers' clock offsets from their frames' stamps: the minimum of receive − stamp follows the
offset to within the smallest delay, never makes a frame look fresher than it is, follows a
clock that steps forward at once and forgets one that stepped back after its window."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.clock import ClockOffsets


@given(
    offset_s=st.floats(-2.0, 2.0),
    delays_s=st.lists(st.floats(0.001, 0.4), min_size=1, max_size=60),
)
def test_a_stamp_goes_on_our_clock_within_the_spread_of_delays_and_never_fresher(
    offset_s, delays_s
):
    clocks = ClockOffsets(window_s=20.0)
    smallest = math.inf
    for k, delay in enumerate(delays_s):
        sent_s = 0.2 * k  # our clock
        smallest = min(smallest, delay)
        stamp = sent_s - offset_s  # the sender's clock runs offset_s behind ours
        placed = clocks.observe(3, stamp, sent_s + delay)
        # on our clock the frame was sent at placed: never later than the truth + the
        # smallest delay seen so far, and never earlier than it (it never looks fresher)
        assert placed == pytest.approx(sent_s + smallest, abs=1e-9)
    assert clocks.offset_s(3) == pytest.approx(offset_s + smallest, abs=1e-9)


def test_a_step_forward_is_followed_at_once_and_a_step_back_after_the_window():
    clocks = ClockOffsets(window_s=5.0, bucket_s=1.0)
    for k in range(20):
        clocks.observe(1, 0.1 * k - 0.5, 0.1 * k + 0.002)
    assert clocks.offset_s(1) == pytest.approx(0.502)
    clocks.observe(1, 2.1, 2.1 + 0.002)  # its clock steps forward to ours
    assert clocks.offset_s(1) == pytest.approx(0.002)
    t = 2.2
    while t < 2.2 + 5.0 + 1.1:  # it steps back 0.3 s: older-looking until the window passed
        clocks.observe(1, t - 0.3, t + 0.002)
        t += 0.1
    assert clocks.offset_s(1) == pytest.approx(0.302)


def test_senders_are_apart_unknown_is_zero_and_a_zero_window_takes_stamps_as_they_are():
    clocks = ClockOffsets()
    clocks.observe(1, 10.0, 10.5)
    assert clocks.offset_s(2) == 0.0 and clocks.offset_s(1) == pytest.approx(0.5)
    clocks.forget(1)
    assert clocks.offset_s(1) == 0.0
    off = ClockOffsets(window_s=0)
    assert off.observe(1, 10.0, 10.5) == 10.0 and off.offset_s(1) == 0.0
    with pytest.raises(ValueError, match="bucket_s"):
        ClockOffsets(window_s=1.0, bucket_s=2.0)


@settings(max_examples=200, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.integers(0, 3),
            st.floats(0.0, 2.0),  # receive time steps, s
            st.floats(-5.0, 5.0),  # skew + delay, s
        ),
        max_size=80,
    ),
    st.sampled_from([(20.0, 1.0), (5.0, 1.0), (3.0, 0.5)]),
)
def test_the_running_minimum_equals_the_minimum_over_the_window(frames, window):
    window_s, bucket_s = window
    clocks = ClockOffsets(window_s=window_s, bucket_s=bucket_s)
    seen: dict[int, list[tuple[float, float]]] = {}
    now_s = 0.0
    for sender, step_s, diff_s in frames:
        now_s += step_s
        got = clocks.observe(sender, now_s - diff_s, now_s)
        seen.setdefault(sender, []).append((now_s, diff_s))
        # the reference: every frame of this sender whose bucket is still in the window
        cutoff = now_s - window_s - bucket_s
        kept = [d for t, d in seen[sender] if math.floor(t / bucket_s) * bucket_s > cutoff]
        assert math.isclose(got, now_s - diff_s + min(kept), abs_tol=1e-9)
        assert math.isclose(clocks.offset_s(sender), min(kept), abs_tol=1e-9)
