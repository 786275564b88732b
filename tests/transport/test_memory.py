"""The in-memory bus: simulated-time delivery, per-link impairment, truth bypass, liveliness."""

from __future__ import annotations

import pytest

import netem
from transport.bus import BusClosedError
from transport.memory import MemoryNetwork


def test_broadcast_reaches_every_other_endpoint_not_the_sender():
    net = MemoryNetwork()
    a, b, c = net.attach(0), net.attach(1), net.attach(2)
    a.publish("guidance", b"g1", now_s=1.0)
    assert a.receive(1.0) == []
    assert b.receive(1.0) == [("guidance", 0, b"g1")]
    assert c.receive(1.0) == [("guidance", 0, b"g1")]
    assert b.receive(1.0) == []


def test_delivery_follows_simulated_time_with_a_delayed_link():
    net = MemoryNetwork(netem.parse_spec("delay=100ms"), seed=1)
    a, b = net.attach(0), net.attach(1)
    net.set_time(2.0)
    a.publish("state/0", b"s")
    assert b.receive(2.05) == []
    assert net.next_due_s() == pytest.approx(2.1)
    assert b.receive(2.1) == [("state/0", 0, b"s")]


def test_truth_is_never_impaired_even_on_a_dead_link():
    net = MemoryNetwork(netem.parse_spec("loss=1.0"), seed=0)
    a, b = net.attach(0), net.attach(1)
    a.publish("guidance", b"lost", now_s=0.0)
    a.publish("truth/0", b"{}", now_s=0.0)
    assert b.receive(1.0) == [("truth/0", 0, b"{}")]
    assert net.link_stats()["0->1"]["dropped"] == 1


def test_loss_is_independent_per_receiver():
    net = MemoryNetwork(netem.parse_spec("loss=0.5"), seed=3)
    a, b, c = net.attach(0), net.attach(1), net.attach(2)
    for k in range(400):
        a.publish("guidance", bytes([k % 256]), now_s=k * 0.01)
    got_b = [p for _k, _s, p in b.receive(10.0)]
    got_c = [p for _k, _s, p in c.receive(10.0)]
    assert 150 < len(got_b) < 250 and 150 < len(got_c) < 250
    assert got_b != got_c


def test_receive_truth_false_skips_truth_for_that_endpoint():
    net = MemoryNetwork()
    a, b = net.attach(0), net.attach(1, receive_truth=False)
    a.publish("truth/0", b"{}", now_s=0.0)
    assert b.receive(0.0) == []


def test_liveliness_events_on_attach_and_close_but_not_on_silent_close():
    net = MemoryNetwork()
    a = net.attach(0)
    b = net.attach(1)
    c = net.attach(2)
    assert a.peer_events() == [(1, True), (2, True)]
    b.close()
    assert a.peer_events() == [(1, False)]
    c.close_silently()
    assert a.peer_events() == []
    with pytest.raises(BusClosedError):
        b.publish("guidance", b"x")
    b.close()  # idempotent


def test_a_corrupted_radio_frame_arrives_as_bad_bytes_or_is_counted_not_an_exception():
    net = MemoryNetwork(netem.parse_spec("corrupt=1.0"), seed=2)
    a, b = net.attach(0), net.attach(1)
    sent = [b"payload-%d" % k for k in range(50)]
    for payload in sent:
        a.publish("guidance", payload, now_s=0.0)
    got = b.receive(0.0)
    # every frame has a flipped bit: in its key tag (counted, dropped) or in its payload
    assert len(got) + b.stats["bad_key"] == 50
    assert b.stats["bad_key"] > 0
    assert all(key == "guidance" for key, _, _ in got)
    # in order, each delivered payload is its original with exactly one bit flipped
    originals = iter(sent)
    for _, _, payload in got:
        assert any(_bits_apart(payload, o) == 1 for o in originals), payload


def _bits_apart(a: bytes, b: bytes) -> int:
    if len(a) != len(b):
        return -1
    return sum(bin(x ^ y).count("1") for x, y in zip(a, b, strict=True))


def test_attaching_an_id_twice_is_an_error():
    net = MemoryNetwork()
    net.attach(4)
    with pytest.raises(ValueError, match="already attached"):
        net.attach(4)
