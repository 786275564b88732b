"""The UDP relay impairs a real loopback UDP flow with the same models, both ways."""

from __future__ import annotations

import socket
import threading
import time

import pytest

import netem
from tests.netem._stats import assert_within, binomial_halfwidth


@pytest.fixture
def echo_server():
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(0.1)
    stop = threading.Event()

    def serve():
        while not stop.is_set():
            try:
                data, sender = sock.recvfrom(65535)
            except TimeoutError:
                continue
            except OSError:
                return
            sock.sendto(data, sender)

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    yield sock.getsockname()
    stop.set()
    thread.join(timeout=5)
    sock.close()


def _client() -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(0.2)
    return sock


def _receive_until(sock: socket.socket, done, deadline_s: float = 20.0) -> list[bytes]:
    """Receive until ``done(received)`` holds (a bounded poll, not a sleep)."""
    received: list[bytes] = []
    end = time.monotonic() + deadline_s
    while not done(received) and time.monotonic() < end:
        try:
            received.append(sock.recv(65535))
        except TimeoutError:
            continue
    return received


def test_relay_loses_the_configured_fraction_of_a_real_udp_flow(echo_server):
    n, loss, batch = 400, 0.2, 40
    replies: list[bytes] = []
    with netem.UdpRelay(echo_server, f"loss={loss}", seed=3, spec_back="none") as relay:
        client = _client()
        for start in range(0, n, batch):
            for i in range(start, start + batch):
                client.sendto(i.to_bytes(4, "big"), relay.address)
            sent, already = start + batch, len(replies)

            # read the echoes of this batch before the next one, so that no socket buffer
            # overflows (the kernel would add losses of its own)
            def batch_echoed(received, sent=sent, already=already):
                flows = relay.flows()
                if not flows:
                    return False
                to_server = flows[0][1].stats
                return to_server.offered == sent and already + len(received) == (
                    to_server.delivered
                )

            replies += _receive_until(client, batch_echoed)
        client.close()
        ((_, to_server, to_client),) = relay.flows()
    assert to_server.stats.offered == n
    assert len(replies) == to_server.stats.delivered == to_client.stats.delivered
    assert_within(to_server.stats.dropped / n, loss, binomial_halfwidth(n, loss), "relay loss")
    assert len(set(replies)) == len(replies)


def test_relay_delays_both_directions(echo_server):
    with netem.UdpRelay(echo_server, "delay=40ms", seed=1) as relay:
        client = _client()
        start = time.monotonic()
        client.sendto(b"ping", relay.address)
        replies = _receive_until(client, lambda r: len(r) == 1)
        rtt_s = time.monotonic() - start
        client.close()
    assert replies == [b"ping"]
    assert rtt_s >= 0.080  # 40 ms each way is a floor, whatever the machine's load


def test_each_client_gets_its_own_flow_and_its_replies(echo_server):
    with netem.UdpRelay(echo_server, None, seed=1) as relay:
        a, b = _client(), _client()
        a.sendto(b"from-a", relay.address)
        b.sendto(b"from-b", relay.address)
        got_a = _receive_until(a, lambda r: len(r) == 1)
        got_b = _receive_until(b, lambda r: len(r) == 1)
        assert len(relay.flows()) == 2
        a.close()
        b.close()
    assert (got_a, got_b) == ([b"from-a"], [b"from-b"])


def test_close_is_idempotent(echo_server):
    relay = netem.UdpRelay(echo_server, "loss=0.1").start()
    relay.close()
    relay.close()


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _zenoh_config(zenoh, *, listen=(), connect=()):
    import json

    config = zenoh.Config()
    config.insert_json5("mode", '"peer"')
    config.insert_json5("listen/endpoints", json.dumps(list(listen)))
    config.insert_json5("connect/endpoints", json.dumps(list(connect)))
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("scouting/gossip/enabled", "false")
    return config


@pytest.mark.slow
def test_zenoh_over_the_relay_sees_the_configured_loss():
    zenoh = pytest.importorskip("zenoh")
    port = _free_udp_port()
    seen: list[bytes] = []
    arrived = threading.Condition()

    def on_sample(sample) -> None:
        with arrived:
            seen.append(bytes(sample.payload))
            arrived.notify_all()

    def wait_for(marker: bytes, publisher, deadline_s: float = 20.0) -> bool:
        """Re-send ``marker`` until it arrives (the link may lose it): a bounded wait."""
        end = time.monotonic() + deadline_s
        while time.monotonic() < end:
            publisher.put(marker)
            with arrived:
                if arrived.wait_for(lambda: marker in seen, timeout=0.05):
                    return True
        return False

    n, loss = 500, 0.2
    server = zenoh.open(_zenoh_config(zenoh, listen=[f"udp/127.0.0.1:{port}"]))
    relay = netem.UdpRelay(("127.0.0.1", port), f"loss={loss}", seed=1, spec_back="none")
    relay.start()
    client = None
    try:
        subscriber = server.declare_subscriber("netem/test", on_sample)
        endpoint = f"udp/127.0.0.1:{relay.address[1]}"
        client = zenoh.open(_zenoh_config(zenoh, connect=[endpoint]))
        # express: one put, one datagram (no batching), so messages are lost independently.
        # BLOCK: the loop waits for Zenoh's transmit queue instead of Zenoh dropping what it
        # cannot send yet, so every put reaches the relay and the loss seen is the relay's.
        publisher = client.declare_publisher(
            "netem/test", express=True, congestion_control=zenoh.CongestionControl.BLOCK
        )
        assert wait_for(b"hello", publisher), "no route through the relay"
        for i in range(n):
            publisher.put(i.to_bytes(4, "big"))
            # paced: 500 datagrams in one burst can overflow the server's socket buffer while
            # its receive thread waits for a core (a clean-clone CI saw 0.41 instead of 0.2)
            time.sleep(0.001)
        assert wait_for(b"end", publisher), "the end marker never arrived"
        with arrived:
            data = [p for p in seen if len(p) == 4]
        subscriber.undeclare()
        # every put reached the relay (control datagrams ride along), so what is missing is
        # what the relay dropped
        ((_, to_server, _),) = relay.flows()
        assert to_server.stats.offered >= n
    finally:
        if client is not None:
            client.close()
        server.close()
        relay.close()
    assert len(set(data)) == len(data)
    assert_within(1 - len(data) / n, loss, binomial_halfwidth(n, loss), "loss seen through Zenoh")
