"""Peers' clock offsets from their frames' stamps: the minimum of receive − stamp follows the
offset to within the smallest delay, never makes a frame look fresher than it is, follows a
clock that steps forward at once and forgets one that stepped back after its window."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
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
