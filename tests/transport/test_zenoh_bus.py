"""ZenohBus specifics beyond the conformance suite: attachments, bad keys, liveliness, peer mode,
exact netem seeding, latency samples, errors. Real Zenoh sessions on free loopback ports."""

from __future__ import annotations

import time
import uuid

import pytest

import netem
from transport.router import free_tcp_endpoint
from transport.zenoh_bus import ZenohBus
from transport.zenoh_config import (
    ZenohBusError,
    decode_attachment,
    encode_attachment,
    seq_gap,
    zenoh_config,
)

zenoh = pytest.importorskip("zenoh")
TIMEOUT_S = 10.0


@pytest.fixture(scope="module")
def router():
    endpoint = free_tcp_endpoint()
    session = zenoh.open(zenoh_config(mode="router", listen=[endpoint]))
    yield endpoint, session
    session.close()


@pytest.fixture
def swarm():
    return "z" + uuid.uuid4().hex[:10]


def _bus(router, swarm, agent_id, **kw):
    return ZenohBus(agent_id, swarm, connect=[router[0]], mode="client", **kw)


def _poll(bus, done, now=lambda: time.monotonic()):
    got = []
    deadline = time.monotonic() + TIMEOUT_S
    while not done(got) and time.monotonic() < deadline:
        bus.wait(0.05)
        got.extend(bus.receive(now()))
    return got


def _until(predicate):
    deadline = time.monotonic() + TIMEOUT_S
    while not predicate():
        assert time.monotonic() < deadline, "condition not met in time"
        time.sleep(0.01)


def test_attachment_round_trips_sender_publish_time_and_counter():
    assert decode_attachment(encode_attachment(7, 123456789, 42)) == (7, 123456789, 42)
    assert decode_attachment(encode_attachment(7, 1, 2**32 + 5)).seq == 5
    assert decode_attachment(b"\x05") == (5, None, None)
    assert decode_attachment(b"") is None
    assert decode_attachment(b"\x01\x02") is None
    assert decode_attachment(None) is None


def test_wrongly_keyed_or_unattributed_samples_are_counted_and_dropped(router, swarm):
    bus = _bus(router, swarm, 1)
    raw = zenoh.open(zenoh_config(mode="client", connect=[router[0]]))
    try:
        prefix = f"emberline/{swarm}/"
        good = encode_attachment(2, time.time_ns())
        _until(lambda: _raw_probe(raw, prefix, bus))
        before = dict(bus.stats)
        block = {"congestion_control": zenoh.CongestionControl.BLOCK}  # none of these is lost
        raw.put(prefix + "state/9", b"x", attachment=good, **block)  # state key of another sender
        raw.put(prefix + "guidance", b"x", **block)  # no attachment
        raw.put(prefix + "guidance", b"x", attachment=b"\x01\x02\x03", **block)  # malformed
        raw.put(prefix + "guidance", b"x", attachment=encode_attachment(1, 0), **block)  # "us"
        raw.put(prefix + "state/x", b"x", attachment=good, **block)  # not a state id
        raw.put(prefix + "guidance", b"ok", attachment=good, **block)

        def settled(got) -> bool:
            # the guidance and state/* subscriptions are pumped apart: wait for both
            rejected = ("sender_mismatch", "bad_attachment", "self", "bad_key")
            n_rejected = sum(bus.stats[k] - before[k] for k in rejected)
            return any(p == b"ok" for _, _, p in got) and n_rejected >= 5

        got = _poll(bus, settled)
        assert [d for d in got if d[2] != b"probe"] == [("guidance", 2, b"ok")]
        delta = {k: bus.stats[k] - before[k] for k in before}
        assert delta["sender_mismatch"] == 1
        assert delta["bad_attachment"] == 2
        assert delta["self"] == 1
        # "state/x" reaches the "state/*" subscription but names no sender id
        assert delta["bad_key"] == 1
    finally:
        raw.close()
        bus.close()


def test_a_flood_under_our_own_id_is_dropped_without_waking_the_loop(router, swarm):
    """An attacker claiming the leader's id floods ``guidance``: the leader's bus drops it in
    the pump thread (counted as ``self``) and its loop sleeps on; a peer's guidance wakes it."""
    bus = _bus(router, swarm, 1)
    raw = zenoh.open(zenoh_config(mode="client", connect=[router[0]]))
    try:
        prefix = f"emberline/{swarm}/"
        peer = encode_attachment(2, time.time_ns())
        _until(lambda: _raw_probe(raw, prefix, bus, key="guidance"))
        time.sleep(0.1)
        bus.receive(0.0)  # drain late probes: the wake flag is clear now
        assert not bus.wait(0)
        before = bus.stats["self"]
        block = {"congestion_control": zenoh.CongestionControl.BLOCK}
        for _ in range(200):
            raw.put(prefix + "guidance", b"forged", attachment=encode_attachment(1, 0), **block)
        deadline = time.monotonic() + TIMEOUT_S
        while bus.stats["self"] - before < 200 and time.monotonic() < deadline:
            if bus.wait(0.02):  # only a late probe may wake it
                late = bus.receive(0.0)
                assert late and all(p == b"probe" for _, _, p in late), "woken by our own id"
        assert bus.stats["self"] - before == 200
        assert bus.receive(0.0) == []
        raw.put(prefix + "guidance", b"real", attachment=peer, **block)
        assert bus.wait(TIMEOUT_S)
        assert bus.receive(0.0) == [("guidance", 2, b"real")]
    finally:
        raw.close()
        bus.close()


def test_the_counter_gap_is_what_was_missed_with_wraparound():
    assert seq_gap(4, 5) == 0
    assert seq_gap(4, 9) == 4
    assert seq_gap(2**32 - 1, 1) == 1
    assert seq_gap(9, 4) < 0
    assert seq_gap(5, 5) < 0


def test_publications_missing_before_the_receiver_are_counted_from_the_counter(router, swarm):
    bus = _bus(router, swarm, 1)
    raw = zenoh.open(zenoh_config(mode="client", connect=[router[0]]))
    try:
        prefix = f"emberline/{swarm}/"
        _until(lambda: _raw_probe(raw, prefix, bus))
        before = dict(bus.stats)
        # counters 0, 1, then 5 (2, 3, 4 lost upstream), 4 (late), 0 (the sender restarted), 1;
        # BLOCK, so that these six themselves always arrive
        sent = (0, 1, 5, 4, 0, 1)
        for seq in sent:
            raw.put(
                prefix + "state/2",
                b"%d" % seq,
                attachment=encode_attachment(2, 0, seq),
                congestion_control=zenoh.CongestionControl.BLOCK,
            )
        got = _poll(bus, lambda g: len(g) >= len(sent))
        assert [p for k, _, p in got if k == "state/2"] == [b"%d" % q for q in sent]
        delta = {k: bus.stats[k] - before[k] for k in before}
        assert delta["transport_lost"] == 3
        assert delta["transport_late"] == 1
    finally:
        raw.close()
        bus.close()


def _raw_probe(raw, prefix, bus, key: str = "truth/2") -> bool:
    raw.put(prefix + key, b"probe", attachment=encode_attachment(2, 0))
    bus.wait(0.05)
    return bool(bus.receive(0.0))


def test_radio_delivery_accounts_for_every_message_of_a_burst(router, swarm):
    """Radio publishers drop when Zenoh's queue is full (a burst on a busy machine): whatever
    arrives arrives in order, and every message before the last one received either arrived or
    is counted as lost in transport."""
    rx = _bus(router, swarm, 1)
    tx = _bus(router, swarm, 2)
    try:
        _until(lambda: _probe(tx, rx))
        rx.receive(0.0)
        before = rx.stats["transport_lost"]
        n = 1500
        for i in range(n):  # one burst, as fast as the loop goes
            tx.publish("state/2", i.to_bytes(4, "big"))
        got: list[int] = []
        last_change = start = time.monotonic()
        while time.monotonic() - last_change < 1.0 and time.monotonic() - start < TIMEOUT_S:
            rx.wait(0.05)
            new = [int.from_bytes(p, "big") for k, _, p in rx.receive(0.0) if k == "state/2"]
            if new:
                last_change = time.monotonic()
            got += new
            if got and got[-1] == n - 1:
                break
        assert got, "nothing of the burst arrived"
        assert got == sorted(set(got))
        lost = rx.stats["transport_lost"] - before
        assert len(got) + lost == got[-1] - got[0] + 1
    finally:
        tx.close()
        rx.close()


def test_peer_events_report_a_peer_joining_and_leaving(router, swarm):
    a = _bus(router, swarm, 0)
    events = []
    b = _bus(router, swarm, 3)
    try:
        deadline = time.monotonic() + TIMEOUT_S
        while (3, True) not in events and time.monotonic() < deadline:
            events += a.peer_events()
            time.sleep(0.01)
        assert (3, True) in events
        assert all(peer != 0 for peer, _ in events)  # never our own token
        b.close()
        while (3, False) not in events and time.monotonic() < deadline:
            events += a.peer_events()
            time.sleep(0.01)
        assert (3, False) in events
    finally:
        a.close()
        b.close()


def test_impairment_is_exactly_the_seeded_netem_link_of_that_sender_and_receiver(router, swarm):
    spec = "ge:loss=0.3,burst=2;dup=0.1"
    seed = 1234
    rx = _bus(router, swarm, 5, link_spec=spec, seed=seed)
    # reliable: a message Zenoh dropped before the link would shift the link's random stream
    tx = _bus(router, swarm, 2, delivery="reliable")
    try:
        _until(lambda: _probe(tx, rx))
        rx.receive(0.0)
        sent = [b"m%03d" % i for i in range(120)]
        got = []
        for start in range(0, len(sent), 20):  # chunks: see the conformance suite
            for p in sent[start : start + 20]:
                tx.publish("state/2", p)
            n = start + 20
            got += _poll(rx, lambda g, n=n: rx.link_stats().get(2, {}).get("offered", 0) >= n)
        ref = netem.Link(spec, netem.link_seed(seed, 2, 5))
        expected = []
        for p in sent:
            ref.offer(p, 0.0)
            expected += ref.poll(0.0)
        assert [p for k, s, p in got if k == "state/2"] == expected
        assert rx.link_stats()[2]["dropped"] == ref.stats.dropped
    finally:
        tx.close()
        rx.close()


def _probe(tx, rx) -> bool:
    tx.publish("truth/2/probe", b"p")
    rx.wait(0.05)
    return any(k == "truth/2/probe" for k, _, _ in rx.receive(0.0))


def test_guidance_latency_samples_come_from_the_attachment(router, swarm):
    rx = _bus(router, swarm, 1)
    tx = _bus(router, swarm, 0)
    try:
        _until(lambda: _probe_guidance(tx, rx))
        samples = rx.take_guidance_latencies_ms()
        assert samples and all(0.0 <= v < 5000.0 for v in samples)
        assert rx.take_guidance_latencies_ms() == []
    finally:
        tx.close()
        rx.close()


def _probe_guidance(tx, rx) -> bool:
    tx.publish("guidance", b"g")
    rx.wait(0.05)
    return any(k == "guidance" for k, _, _ in rx.receive(0.0))


def test_peer_mode_on_explicit_loopback_endpoints_without_a_router(swarm):
    endpoint = free_tcp_endpoint()
    a = ZenohBus(0, swarm, listen=[endpoint], mode="peer")
    b = ZenohBus(1, swarm, connect=[endpoint], listen=["tcp/127.0.0.1:0"], mode="peer")
    try:
        _until(lambda: _probe_guidance(a, b))
    finally:
        a.close()
        b.close()


def test_wait_returns_early_on_interrupt(router, swarm):
    bus = _bus(router, swarm, 0)
    try:
        bus.receive(0.0)
        bus.interrupt()
        t0 = time.monotonic()
        assert bus.wait(5.0)
        assert time.monotonic() - t0 < 1.0
    finally:
        bus.close()


def test_a_client_with_no_router_to_reach_fails_with_a_named_error(swarm):
    with pytest.raises(ZenohBusError, match=r"127\.0\.0\.1"):
        ZenohBus(0, swarm, connect=[free_tcp_endpoint()], mode="client")


def test_bad_arguments_are_rejected_with_the_field_named(router):
    with pytest.raises(ValueError, match="agent_id"):
        ZenohBus(300, "s", connect=[router[0]], mode="client")
    with pytest.raises(ValueError, match="swarm"):
        ZenohBus(0, "a/b", connect=[router[0]], mode="client")
    with pytest.raises(ValueError, match="mode"):
        ZenohBus(0, "s", connect=[router[0]], mode="router")


def test_publishing_a_malformed_key_is_refused(router, swarm):
    bus = _bus(router, swarm, 0)
    try:
        with pytest.raises(ValueError, match="bad bus key"):
            bus.publish("state/*", b"x")
        with pytest.raises(ValueError, match="bad bus key"):
            bus.publish("", b"x")
    finally:
        bus.close()


def test_a_delayed_link_holds_a_message_until_it_is_due(router, swarm):
    rx = _bus(router, swarm, 1, link_spec="delay=200ms", seed=3)
    tx = _bus(router, swarm, 0)
    try:
        _until(lambda: _probe(tx, rx))
        tx.publish("guidance", b"later")
        deadline = time.monotonic() + TIMEOUT_S
        offered_at = None
        while offered_at is None and time.monotonic() < deadline:
            rx.wait(0.05)
            now = 100.0  # mission time is whatever the caller says
            assert [d for d in rx.receive(now) if d[0] == "guidance"] == []
            if rx.next_due_s() is not None:
                offered_at = now
        due_s = rx.next_due_s()
        # 200 ms from its arrival, which came (a little) before the call that offered it
        assert offered_at + 0.2 - 1.0 < due_s <= offered_at + 0.2
        assert rx.receive(due_s - 0.01) == []
        assert rx.receive(due_s) == [("guidance", 0, b"later")]
        assert rx.next_due_s() is None
    finally:
        tx.close()
        rx.close()


def test_a_delayed_link_counts_its_delay_from_the_arrival_not_from_a_late_drain(router, swarm):
    """A process drains its bus once a tick: a guidance that arrived 150 ms before the drain
    is due 200 ms after its arrival, 50 ms after the drain, and its stamp is that due time."""
    rx = _bus(router, swarm, 1, link_spec="delay=200ms", seed=3)
    tx = _bus(router, swarm, 0)
    try:
        _until(lambda: _probe(tx, rx))
        time.sleep(0.1)
        rx.receive(0.0)  # a late probe (truth keys bypass the link)
        tx.publish("guidance", b"later")
        assert rx.wait(TIMEOUT_S)  # it arrived (the pump stamped it) ...
        time.sleep(0.15)  # ... and is drained 150 ms later
        assert [d for d in rx.receive(10.0) if d[0] == "guidance"] == []
        due_s = rx.next_due_s()
        assert 10.0 < due_s < 10.0 + 0.2 - 0.1, due_s
        got = [(d, ns) for d, ns in rx.receive_timed(due_s) if d[0] == "guidance"]
        wall_ns = time.time_ns()
        assert [d for d, _ in got] == [("guidance", 0, b"later")]
        assert wall_ns - 0.05e9 < got[0][1] <= wall_ns  # due now, on the wall clock
    finally:
        tx.close()
        rx.close()


class _SessionSpy:
    """A real session that records whether it was closed."""

    def __init__(self, session) -> None:
        self._session = session
        self.closed = False

    def close(self):
        self.closed = True
        return self._session.close()

    def __getattr__(self, name):
        return getattr(self._session, name)


def test_a_bus_that_fails_to_declare_its_subscribers_closes_its_session(router, swarm, monkeypatch):
    import threading

    opened = []
    real_open = zenoh.open

    def spy_open(cfg):
        opened.append(_SessionSpy(real_open(cfg)))
        return opened[-1]

    monkeypatch.setattr(zenoh, "open", spy_open)
    with pytest.raises(ZenohBusError, match="cannot set up the Zenoh bus of agent 3"):
        # the first subscription is declared, the second is not a valid key expression
        _bus(router, swarm, 3, subscriptions=("guidance", "state//x"))
    assert len(opened) == 1 and opened[0].closed
    assert not [t for t in threading.enumerate() if t.name.startswith("zenoh-pump-3-")]


def test_unread_guidance_latency_samples_are_bounded(router, swarm, monkeypatch):
    import transport.zenoh_bus

    monkeypatch.setattr(transport.zenoh_bus, "LATENCY_SAMPLES_MAX", 8)
    rx = _bus(router, swarm, 1, subscriptions=("guidance",))
    tx = _bus(router, swarm, 0)
    try:
        _until(lambda: _probe_guidance(tx, rx))
        received = 0
        for _ in range(40):
            tx.publish("guidance", b"g")
            received += len(_poll(rx, lambda g: len(g) >= 1))
        assert received >= 20
        assert 1 <= len(rx.take_guidance_latencies_ms()) <= 8
    finally:
        tx.close()
        rx.close()


def test_a_beacon_held_in_the_queue_keeps_its_arrival_time(router, swarm):
    # beacons do not wake the receiver (wake_on guidance); taken later, each still says
    # when it arrived, and that is after it was published and before it was taken
    rx = _bus(router, swarm, 1, wake_on=("guidance",))
    tx = _bus(router, swarm, 0)
    try:
        _until(lambda: _probe_guidance(tx, rx))  # the route is up
        got: list = []

        def arrived() -> bool:
            rx.receive_timed(0.0)  # nothing older is left
            sent_ns = time.time_ns()
            tx.publish("state/0", b"s")
            time.sleep(0.3)
            taken_ns = time.time_ns()
            got[:] = [
                (sent_ns, ns, taken_ns)
                for (key, _, _), ns in rx.receive_timed(0.0)
                if key == "state/0"
            ]
            return len(got) == 1

        _until(arrived)
        sent_ns, ns, taken_ns = got[0]
        assert sent_ns <= ns < taken_ns
        assert taken_ns - ns > 100_000_000  # held ~0.3 s: the time is the arrival's, not ours
    finally:
        tx.close()
        rx.close()
