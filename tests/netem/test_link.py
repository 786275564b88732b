"""A whole link: delivery order and timing, reordering, duplication, corruption, the rate limit,
the queue limit, accounting, determinism, per-link independence and stable link seeds."""

from __future__ import annotations

import math
import os
import subprocess
import sys

import pytest

import netem
from tests.netem._stats import Z, assert_within, binomial_halfwidth


def _payload(i: int) -> bytes:
    return i.to_bytes(4, "big") + bytes(28)


def _index(payload: bytes) -> int:
    return int.from_bytes(payload[:4], "big")


def _run(link: netem.Link, n: int, spacing_s: float, size_bytes: int | None = None):
    """Offer n packets every spacing_s, polling as time advances; (delivery time, payload) list."""
    out = []
    for i in range(n):
        now_s = i * spacing_s
        out.extend((now_s, p) for p in link.poll(now_s))
        link.offer(_payload(i) if size_bytes is None else bytes(size_bytes), now_s)
    while (due_s := link.next_due_s()) is not None:
        out.extend((due_s, p) for p in link.poll(due_s))
    return out


def test_perfect_link_delivers_everything_at_once_in_order():
    link = netem.Link("none", 1)
    assert link.next_due_s() is None
    for i in range(5):
        link.offer(_payload(i), 1.0)
    assert link.next_due_s() == 1.0
    assert link.poll(0.5) == []
    assert [_index(p) for p in link.poll(1.0)] == [0, 1, 2, 3, 4]
    assert link.next_due_s() is None
    assert link.stats.as_dict() == {
        "offered": 5,
        "delivered": 5,
        "dropped": 0,
        "dropped_queue": 0,
        "duplicated": 0,
        "corrupted": 0,
        "delayed": 0,
        "reordered": 0,
    }


def test_constant_delay_shifts_delivery_and_keeps_order():
    link = netem.Link("delay=20ms", 1)
    link.offer(_payload(0), 1.0)
    link.offer(_payload(1), 1.001)
    assert link.poll(1.0199) == []
    assert link.next_due_s() == pytest.approx(1.02)
    assert [_index(p) for p in link.poll(1.021)] == [0, 1]
    assert link.stats.delayed == 2 and link.stats.reordered == 0


def test_jitter_smaller_than_the_spacing_never_reorders():
    deliveries = _run(netem.Link("delay=10ms,jitter=4ms", 3), 2000, spacing_s=0.010)
    assert [_index(p) for _, p in deliveries] == list(range(2000))


def test_jitter_larger_than_the_spacing_reorders_by_overtaking_and_counts_it():
    link = netem.Link("delay=20ms,jitter=10ms", 3)
    deliveries = _run(link, 2000, spacing_s=0.002)
    order = [_index(p) for _, p in deliveries]
    assert sorted(order) == list(range(2000))
    # a delivered packet overtook iff some earlier-offered packet is delivered after it
    overtakers = 0
    smallest_later = math.inf
    for idx in reversed(order):
        overtakers += smallest_later < idx
        smallest_later = min(smallest_later, idx)
    assert link.stats.reordered == overtakers > 100
    times = [t for t, _ in deliveries]
    assert times == sorted(times)


@pytest.mark.parametrize(("p", "gap"), [(0.25, 5), (0.1, 1)])
def test_netem_reorder_sends_the_expected_fraction_ahead(p, gap):
    n = 20_000
    # constant delay of 50 packet spacings: every packet sent at once overtakes a delayed one
    link = netem.Link(f"delay=50ms;reorder={p},gap={gap}", 8)
    _run(link, n, spacing_s=0.001)
    spec = link.spec.reorder
    expected = spec.immediate_fraction
    # renewal cycle C = (gap - 1) + Geometric(p): E[C] = gap - 1 + 1/p, Var(C) = (1 - p)/p^2;
    # the count of renewals in n trials has variance ~ n Var(C) / E[C]^3
    mean_cycle = gap - 1 + 1 / p
    sd_count = math.sqrt(n * ((1 - p) / p**2) / mean_cycle**3)
    assert_within(link.stats.reordered / n, expected, Z * sd_count / n, "reordered fraction")


def test_duplication_rate_and_copies():
    n, dup = 50_000, 0.05
    link = netem.Link(f"dup={dup}", 21)
    deliveries = _run(link, n, spacing_s=0.001)
    assert_within(link.stats.duplicated / n, dup, binomial_halfwidth(n, dup), "duplicate rate")
    assert len(deliveries) == n + link.stats.duplicated == link.stats.delivered
    indices = [_index(p) for _, p in deliveries]
    assert len(set(indices)) == n


def test_duplicates_apply_to_survivors_only():
    n = 20_000
    link = netem.Link("loss=0.5;dup=1", 2)
    _run(link, n, spacing_s=0.001)
    assert link.stats.duplicated == n - link.stats.dropped
    assert link.stats.delivered == 2 * link.stats.duplicated


def test_corruption_flips_exactly_one_bit_at_the_configured_rate():
    n, rate = 20_000, 0.02
    link = netem.Link(f"corrupt={rate}", 5)
    deliveries = _run(link, n, spacing_s=0.001)
    flipped_bits = []
    for i, (_, payload) in enumerate(deliveries):
        original = _payload(i)
        diff = int.from_bytes(payload, "big") ^ int.from_bytes(original, "big")
        if diff:
            flipped_bits.append(diff.bit_count())
    assert set(flipped_bits) == {1}
    assert len(flipped_bits) == link.stats.corrupted
    assert_within(len(flipped_bits) / n, rate, binomial_halfwidth(n, rate), "corruption rate")


def test_empty_payloads_pass_a_corrupting_link_untouched():
    link = netem.Link("corrupt=1", 5)
    link.offer(b"", 0.0)
    assert link.poll(0.0) == [b""]
    assert link.stats.corrupted == 0


def test_rate_limit_serialises_packets_back_to_back():
    link = netem.Link("rate=250kbit", 1)
    for _ in range(10):
        link.offer(bytes(250), 0.0)  # 250 B at 250 kbit/s = 8 ms each
    times = []
    while (due_s := link.next_due_s()) is not None:
        times.extend(due_s for _ in link.poll(due_s))
    assert times == pytest.approx([0.008 * (k + 1) for k in range(10)])
    assert link.stats.delayed == 10


def test_rate_limit_idle_link_adds_only_the_transmission_time():
    link = netem.Link("rate=250kbit;delay=5ms", 1)
    link.offer(bytes(250), 0.0)
    link.offer(bytes(125), 1.0)
    assert link.poll(0.0129) == []
    assert len(link.poll(0.0131)) == 1
    assert link.next_due_s() == pytest.approx(1.009)


def test_rate_limit_throughput_is_the_configured_rate():
    link = netem.Link("rate=100kbit", 1)
    deliveries = _run(link, 1000, spacing_s=0.0, size_bytes=125)  # 1000 x 1 kbit offered at once
    assert deliveries[-1][0] == pytest.approx(1000 * 1000 / 100_000)


def test_queue_limit_tail_drops_and_counts():
    link = netem.Link("rate=250kbit;limit=10", 1)
    for _ in range(100):
        link.offer(bytes(250), 0.0)
    assert link.stats.dropped == link.stats.dropped_queue == 90
    assert len(link.poll(math.inf)) == 10
    # once the queue has drained, the link accepts again
    link.offer(bytes(250), 1.0)
    assert link.stats.dropped == 90


def test_accounting_balances_after_draining():
    link = netem.Link(
        "ge:loss=0.2,burst=3;delay=5ms,jitter=2ms,dist=normal;dup=0.01;corrupt=0.001;rate=250kbit",
        netem.link_seed(3, 1, 2),
    )
    deliveries = _run(link, 10_000, spacing_s=0.01, size_bytes=100)
    s = link.stats
    assert s.delivered == len(deliveries) == s.offered - s.dropped + s.duplicated
    assert s.in_flight == 0
    assert set(s.as_dict()) >= {
        "offered",
        "delivered",
        "dropped",
        "duplicated",
        "corrupted",
        "delayed",
        "reordered",
    }


def test_same_spec_and_seed_give_identical_deliveries():
    spec = (
        "ge:loss=0.2,burst=3;delay=5ms,jitter=4ms,dist=paretonormal,corr=0.3;dup=0.05;corrupt=0.01"
    )
    a = _run(netem.Link(spec, 99), 3000, spacing_s=0.002)
    b = _run(netem.Link(spec, 99), 3000, spacing_s=0.002)
    c = _run(netem.Link(spec, 100), 3000, spacing_s=0.002)
    assert a == b
    assert a != c


def test_each_model_has_its_own_stream_so_adding_duplication_keeps_the_loss_pattern():
    def lost(spec: str) -> list[int]:
        link = netem.Link(spec, 17)
        delivered = {_index(p) for _, p in _run(link, 5000, spacing_s=0.001)}
        return sorted(set(range(5000)) - delivered)

    assert lost("loss=0.2") == lost("loss=0.2;dup=0.3;delay=1ms,jitter=1ms")


def test_links_of_one_run_lose_independently():
    n, p = 50_000, 0.2
    a = netem.Link(f"loss={p}", netem.link_seed(1, 0, 1))
    b = netem.Link(f"loss={p}", netem.link_seed(1, 0, 2))
    lost_a, lost_b = [], []
    for i in range(n):
        for link, lost in ((a, lost_a), (b, lost_b)):
            before = link.stats.dropped
            link.offer(b"x", i * 0.001)
            lost.append(link.stats.dropped > before)
    both = sum(x and y for x, y in zip(lost_a, lost_b, strict=True)) / n
    # independent links: P(both lose one broadcast) = p^2
    assert_within(both, p * p, binomial_halfwidth(n, p * p), "joint loss of two receivers")


def test_link_seed_is_directed_and_distinct():
    seeds = {netem.link_seed(0, s, r) for s in range(8) for r in range(8) if s != r}
    assert len(seeds) == 56
    assert netem.link_seed(0, 1, 2) != netem.link_seed(0, 2, 1)
    assert netem.link_seed(0, 1, 2) != netem.link_seed(1, 1, 2)
    assert all(0 <= s < 2**63 for s in seeds)


def test_link_seed_is_stable_across_processes_and_releases():
    # golden values: a change here would change every recorded trial
    assert netem.link_seed(0, 0, 1) == 4173510593895052801
    assert netem.link_seed(42, 3, 7) == 3836489258558738824
    code = "import netem; print(netem.link_seed(42, 3, 7), netem.substream_seed(5, 'loss'))"
    env = {**os.environ, "PYTHONHASHSEED": "12345"}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True
    )
    assert out.stdout.split() == ["3836489258558738824", str(netem.substream_seed(5, "loss"))]


def test_link_repr_names_its_spec_and_seed():
    assert repr(netem.Link("loss=0.1", 4)) == "Link('loss=0.1', seed=4)"


def _largest_internal_container(link: netem.Link) -> int:
    return max(len(v) for v in vars(link).values() if isinstance(v, list | dict | set))


@pytest.mark.parametrize("spec", ["none", "loss=0", "delay=5ms"])
def test_a_link_polled_as_it_goes_keeps_its_state_bounded(spec):
    link = netem.Link(spec, 2)
    delivered = 0
    for i in range(10_000):
        now_s = i * 0.01
        link.offer(_payload(i), now_s)
        delivered += len(link.poll(now_s))
    assert delivered + link.stats.in_flight == 10_000
    # nothing kept per packet once it has been delivered
    assert _largest_internal_container(link) <= 5
