"""One conformance suite for every Bus backend (the rules in ``transport/bus.py``).

Each backend gets a small harness that knows how to open endpoints, how its clock works and how
to tell that a burst of publications has reached a receiver. Zenoh endpoints run on a real
router on a free loopback port (multicast scouting off); the in-memory network on simulated time.
Waiting is always a bounded poll on a condition, never a sleep.
"""

from __future__ import annotations

import importlib.util
import itertools
import math
import time
import uuid
from collections.abc import Callable

import pytest

from transport.bus import Bus, BusClosedError, Delivery
from transport.router import free_tcp_endpoint

_HAS_MEMORY = importlib.util.find_spec("transport.memory") is not None


class ZenohHarness:
    """ZenohBus endpoints in client mode around one in-process router.

    The endpoints use ``delivery="reliable"``: these tests check exact delivery and the loss
    statistics of the netem models, which Zenoh's drop-on-congestion (the radio setting, whose
    losses the receiver counts; see ``test_zenoh_bus``) would blur on a busy machine.
    """

    name = "zenoh"
    #: the longest a wait may take in all, s
    timeout_s = 20.0
    #: a stream that brought nothing new for this long is taken as complete, s
    quiet_s = 3.0

    def __init__(self, router_endpoint: str) -> None:
        self.router_endpoint = router_endpoint
        self.swarm = "t" + uuid.uuid4().hex[:10]
        self.buses: list[Bus] = []
        self.t0 = time.monotonic()

    def open(self, ids, link_spec=None, seed=0) -> dict[int, Bus]:
        from transport.zenoh_bus import ZenohBus

        out = {}
        for agent_id in ids:
            bus = ZenohBus(
                agent_id,
                self.swarm,
                connect=[self.router_endpoint],
                mode="client",
                link_spec=link_spec,
                seed=seed,
                delivery="reliable",
            )
            self.buses.append(bus)
            out[agent_id] = bus
        self._settle(out)
        return out

    def now(self) -> float:
        return time.monotonic() - self.t0

    def publish(self, bus: Bus, key: str, payload: bytes) -> None:
        bus.publish(key, payload)

    def collect(
        self, bus: Bus, done: Callable[[list[Delivery]], bool], quiet_s: float | None = None
    ) -> list[Delivery]:
        """Receive until ``done(got)`` holds, within ``timeout_s`` in all; with ``quiet_s``, also
        stop once nothing new came for that long (a stream whose tail the link lost)."""
        got: list[Delivery] = []
        start = last_change = time.monotonic()
        while not done(got):
            now = time.monotonic()
            if now - start > self.timeout_s:
                break
            if quiet_s is not None and now - last_change > quiet_s:
                break
            bus.wait(0.05)
            # late settle probes are not part of any test
            new = [d for d in bus.receive(self.now()) if not d[0].endswith("/probe")]
            if new or not _settled(bus):
                last_change = time.monotonic()
            got.extend(new)
        return got

    def stream(self, sender: Bus, key: str, payloads, receivers) -> dict[int, list[Delivery]]:
        """Publish ``payloads`` and return what each receiver got.

        Published in chunks, each collected until every message of it has reached the
        receiver's link (or the stream went quiet), so the test's loop never outruns the
        receivers' queues (a radio link never carries such a burst).
        """
        got: dict[int, list[Delivery]] = {r.endpoint_id: [] for r in receivers}
        chunk = 10
        for start in range(0, len(payloads), chunk):
            for payload in payloads[start : start + chunk]:
                sender.publish(key, payload)
            sent = min(start + chunk, len(payloads))
            for r in receivers:
                done = self._offered_check(r, sender.endpoint_id, sent, got[r.endpoint_id])
                got[r.endpoint_id].extend(self.collect(r, done, self.quiet_s))
        return got

    def _offered_check(self, bus, sender, n, before):
        return lambda g: self.offered_from(bus, sender, before + g) >= n and _settled(bus)

    def offered_from(self, bus: Bus, sender: int, got: list[Delivery]) -> int:
        # With impairment the link counts what Zenoh handed over; without, deliveries do.
        stats = bus.link_stats().get(sender)
        if stats is not None:
            return stats["offered"]
        return sum(1 for _, s, _ in got if s == sender)

    def _settle(self, buses: dict[int, Bus]) -> None:
        # Subscriptions propagate asynchronously: probe on the truth channel until every
        # endpoint hears every other one, then forget the probes.
        heard = {i: set() for i in buses}
        deadline = time.monotonic() + self.timeout_s
        while any(len(h) < len(buses) - 1 for h in heard.values()):
            assert time.monotonic() < deadline, f"endpoints never heard each other: {heard}"
            for i, bus in buses.items():
                bus.publish(f"truth/{i}/probe", b"probe")
            for i, bus in buses.items():
                bus.wait(0.05)
                for key, sender, _ in bus.receive(self.now()):
                    if key.endswith("/probe"):
                        heard[i].add(sender)
        for bus in buses.values():
            bus.receive(self.now())

    def close_all(self) -> None:
        for bus in self.buses:
            bus.close()


class MemoryHarness:
    """MemoryNetwork endpoints on simulated time."""

    name = "memory"
    step_s = 0.01
    horizon_s = 30.0

    def __init__(self) -> None:
        self.t_s = 0.0
        self.net = None

    def open(self, ids, link_spec=None, seed=0) -> dict[int, Bus]:
        from transport.memory import MemoryNetwork

        if self.net is None:
            self.net = MemoryNetwork(link_spec=link_spec, seed=seed)
        return {i: self.net.attach(i) for i in ids}

    def now(self) -> float:
        return self.t_s

    def publish(self, bus: Bus, key: str, payload: bytes) -> None:
        self.net.set_time(self.t_s)
        bus.publish(key, payload)

    def collect(self, bus: Bus, done: Callable[[list[Delivery]], bool]) -> list[Delivery]:
        got = list(bus.receive(self.t_s))
        end_s = self.t_s + self.horizon_s
        while not done(got) and self.t_s < end_s:
            self.t_s += self.step_s
            got.extend(bus.receive(self.t_s))
        return got

    def stream(self, sender: Bus, key: str, payloads, receivers) -> dict[int, list[Delivery]]:
        for payload in payloads:
            self.publish(sender, key, payload)
        return {r.endpoint_id: self.collect(r, lambda g: False) for r in receivers}

    def offered_from(self, bus: Bus, sender: int, got: list[Delivery]) -> int:
        return math.inf  # simulated time: once collect has run its horizon, all has arrived

    def close_all(self) -> None:
        pass


BACKENDS = ["zenoh", *(["memory"] if _HAS_MEMORY else [])]
IMPAIRMENTS = [None, "loss=0.3", "ge:loss=0.2,burst=3;dup=0.1"]
_unique = itertools.count()


@pytest.fixture(scope="module")
def zenoh_router():
    import zenoh

    from transport.zenoh_config import zenoh_config

    endpoint = free_tcp_endpoint()
    session = zenoh.open(zenoh_config(mode="router", listen=[endpoint]))
    yield endpoint
    session.close()


@pytest.fixture(params=BACKENDS)
def harness(request):
    if request.param == "zenoh":
        h = ZenohHarness(request.getfixturevalue("zenoh_router"))
    else:
        h = MemoryHarness()
    yield h
    h.close_all()


def _payload(tag: str) -> bytes:
    return f"{tag}-{next(_unique)}".encode()


def _settled(bus) -> bool:
    due = getattr(bus, "next_due_s", None)
    return due is None or due() is None


def test_a_publication_reaches_every_other_endpoint_with_its_sender_id(harness):
    buses = harness.open([0, 1, 2])
    payload = _payload("guidance")
    harness.publish(buses[0], "guidance", payload)
    for receiver in (1, 2):
        got = harness.collect(buses[receiver], lambda g: len(g) >= 1)
        assert got == [("guidance", 0, payload)]


def test_an_endpoint_never_receives_its_own_publications(harness):
    buses = harness.open([0, 1])
    mine = _payload("mine")
    harness.publish(buses[0], "state/0", mine)
    assert harness.collect(buses[1], lambda g: len(g) >= 1) == [("state/0", 0, mine)]
    # A reply from the peer is the barrier: once it is in, our own message would be too.
    reply = _payload("reply")
    harness.publish(buses[1], "state/1", reply)
    got = harness.collect(buses[0], lambda g: any(p == reply for _, _, p in g))
    assert got == [("state/1", 1, reply)]


@pytest.mark.parametrize("spec", IMPAIRMENTS)
def test_a_stream_arrives_in_order_as_a_subset_of_what_was_sent(harness, spec):
    buses = harness.open([0, 1, 2], link_spec=spec, seed=7)
    n = 200
    sent = [f"s{i:04d}".encode() for i in range(n)]
    streams = harness.stream(buses[2], "state/2", sent, [buses[0], buses[1]])
    for got in streams.values():
        assert {(k, s) for k, s, _ in got} <= {("state/2", 2)}
        payloads = [p for _, _, p in got]
        assert set(payloads) <= set(sent)
        if spec is None:
            assert payloads == sent
        else:
            # the loss models keep order; the only extra copies are duplicates
            firsts = list(dict.fromkeys(payloads))
            assert firsts == sorted(firsts)
            assert 0.45 * n <= len(firsts) <= 0.95 * n


def test_truth_is_never_impaired(harness):
    buses = harness.open([0, 1], link_spec="loss=1", seed=3)
    n = 50
    truth = [b"truth%d" % i for i in range(n)]
    got_truth = harness.stream(buses[0], "truth/0", truth, [buses[1]])[1]
    got_radio = harness.stream(buses[0], "state/0", [b"r%d" % i for i in range(n)], [buses[1]])[1]
    assert got_truth == [("truth/0", 0, p) for p in truth]
    assert got_radio == []


def test_impairment_acts_on_each_link_independently(harness):
    buses = harness.open([0, 1, 2], link_spec="loss=0.5", seed=11)
    n = 400
    sent = [b"%04d" % i for i in range(n)]
    streams = harness.stream(buses[0], "state/0", sent, [buses[1], buses[2]])
    received = {r: {p for _, _, p in got} for r, got in streams.items()}
    # Each receiver loses about half (binomial, 4 sigma); were the links shared, the two
    # receivers would lose the same half: independent links overlap on about a quarter.
    sigma = math.sqrt(n * 0.25)
    for r in (1, 2):
        assert abs(len(received[r]) - n / 2) < 4 * sigma
    both = len(received[1] & received[2])
    assert abs(both - n / 4) < 4 * math.sqrt(n * 0.25 * 0.75)


def test_receive_returns_at_once_when_nothing_arrived(harness):
    buses = harness.open([0, 1])
    t0 = time.monotonic()
    assert buses[0].receive(harness.now()) == []
    assert time.monotonic() - t0 < 1.0


def test_close_is_idempotent_and_a_closed_endpoint_refuses_use(harness):
    buses = harness.open([0, 1])
    buses[0].close()
    buses[0].close()
    with pytest.raises(BusClosedError):
        buses[0].publish("guidance", b"x")
    with pytest.raises(BusClosedError):
        buses[0].receive(harness.now())
    assert buses[0].endpoint_id == 0


def test_the_bus_is_a_context_manager(harness):
    buses = harness.open([4])
    with buses[4] as bus:
        assert bus.endpoint_id == 4
    with pytest.raises(BusClosedError):
        buses[4].publish("guidance", b"x")


def _peer_events_until(bus, done, timeout_s=10.0) -> list[tuple[int, bool]]:
    events: list[tuple[int, bool]] = []
    deadline = time.monotonic() + timeout_s
    while True:
        events += bus.peer_events()
        if done(events) or time.monotonic() > deadline:
            return events
        if hasattr(bus, "wait"):  # Zenoh: liveliness arrives asynchronously
            bus.wait(0.02)


def test_a_closed_endpoint_is_reported_to_the_others_as_a_lost_peer(harness):
    buses = harness.open([0, 1, 2])
    buses[2].close()
    for watcher in (0, 1):
        events = _peer_events_until(buses[watcher], lambda ev: (2, False) in ev)
        assert (2, False) in events
        assert all(peer != watcher for peer, _ in events)
