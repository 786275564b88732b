"""A UDP relay that impairs a real UDP flow on loopback with the same models as ``netem.Link``.

Point a UDP client (a Zenoh peer with ``connect udp/127.0.0.1:<relay port>``) at the relay and
the relay at the real server (``udp/127.0.0.1:<server port>``): every datagram goes through one
``netem.Link`` per direction and per client, so Zenoh's own transport sees the loss, delay and
reordering, not just the application above it. Like a NAT, each client address gets its own
upstream socket so that the server's replies find their way back.

This is an I/O adapter: it reads the monotonic clock and runs one thread; the models stay
sans-I/O. Seeds: the client → server link of the k-th client (in order of first datagram) uses
``link_seed(seed, 2 k, 2 k + 1)``, the way back ``link_seed(seed, 2 k + 1, 2 k)``.
"""

from __future__ import annotations

import contextlib
import selectors
import socket
import threading
import time
from dataclasses import dataclass

from netem.link import Link
from netem.params import LinkSpec
from netem.seeds import link_seed
from netem.spec import parse_spec

__all__ = ["UdpRelay"]

_MAX_DATAGRAM = 65535
_RECEIVE_BUFFER_BYTES = 4 << 20


def _grow_receive_buffer(sock: socket.socket) -> None:
    # bursts (Zenoh batches, a test's loop) overflow the default buffer before the thread runs;
    # the kernel caps the request at net.core.rmem_max
    with contextlib.suppress(OSError):
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, _RECEIVE_BUFFER_BYTES)


@dataclass
class _Flow:
    """One client: its address, its upstream socket and a link each way."""

    client: tuple[str, int]
    upstream: socket.socket
    to_server: Link
    to_client: Link


class UdpRelay:
    """Relay UDP datagrams between clients and one server through impaired links.

    Parameters
    ----------
    target : (host, port)
        The real server.
    spec : LinkSpec | str | None
        Impairment of both directions (None: a perfect relay).
    seed : int
        Base seed of the links (see the module doc).
    listen : (host, port)
        Where clients send; port 0 picks a free port (read it from :attr:`address`).
    spec_back : LinkSpec | str | None
        Impairment of the server → client direction when it differs from ``spec``.
    """

    def __init__(
        self,
        target: tuple[str, int],
        spec: LinkSpec | str | None = None,
        seed: int = 0,
        *,
        listen: tuple[str, int] = ("127.0.0.1", 0),
        spec_back: LinkSpec | str | None = None,
    ) -> None:
        self.spec = parse_spec(spec) if isinstance(spec, str) else (spec or LinkSpec())
        back = spec_back if spec_back is not None else self.spec
        self.spec_back = parse_spec(back) if isinstance(back, str) else back
        # the numeric address, to recognise the server's replies by their source
        host, port = target
        self.target = (socket.gethostbyname(host), int(port))
        self.seed = seed
        self._front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._front.bind(listen)
        _grow_receive_buffer(self._front)
        self._front.setblocking(False)
        self._wake_r, self._wake_w = socket.socketpair()
        self._wake_r.setblocking(False)
        self._selector = selectors.DefaultSelector()
        self._selector.register(self._front, selectors.EVENT_READ, None)
        self._selector.register(self._wake_r, selectors.EVENT_READ, "wake")
        self._flows: dict[tuple[str, int], _Flow] = {}
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    @property
    def address(self) -> tuple[str, int]:
        """The (host, port) clients send to."""
        return self._front.getsockname()

    def flows(self) -> list[tuple[tuple[str, int], Link, Link]]:
        """(client address, client → server link, server → client link) per client seen."""
        with self._lock:
            return [(f.client, f.to_server, f.to_client) for f in self._flows.values()]

    def start(self) -> UdpRelay:
        """Start the relay thread (idempotent)."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="netem-udp-relay", daemon=True)
            self._thread.start()
        return self

    def close(self) -> None:
        """Stop the thread and close the sockets. Idempotent."""
        if self._stop.is_set():
            return
        self._stop.set()
        with contextlib.suppress(OSError):
            self._wake_w.send(b"x")
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        with self._lock:
            for flow in self._flows.values():
                flow.upstream.close()
        self._selector.close()
        for sock in (self._front, self._wake_r, self._wake_w):
            sock.close()

    def __enter__(self) -> UdpRelay:
        return self.start()

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    # -- the loop -----------------------------------------------------------------------------

    def _flow_for(self, client: tuple[str, int]) -> _Flow:
        flow = self._flows.get(client)
        if flow is None:
            k = len(self._flows)
            upstream = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            upstream.bind((self._front.getsockname()[0], 0))
            _grow_receive_buffer(upstream)
            upstream.setblocking(False)
            with self._lock:
                flow = _Flow(
                    client,
                    upstream,
                    Link(self.spec, link_seed(self.seed, 2 * k, 2 * k + 1)),
                    Link(self.spec_back, link_seed(self.seed, 2 * k + 1, 2 * k)),
                )
                self._flows[client] = flow
            self._selector.register(upstream, selectors.EVENT_READ, flow)
        return flow

    def _next_due_s(self) -> float | None:
        dues = [
            due
            for flow in self._flows.values()
            for link in (flow.to_server, flow.to_client)
            if (due := link.next_due_s()) is not None
        ]
        return min(dues) if dues else None

    def _run(self) -> None:
        while not self._stop.is_set():
            due_s = self._next_due_s()
            timeout_s = None if due_s is None else max(0.0, due_s - time.monotonic())
            for key, _ in self._selector.select(timeout_s):
                if key.data == "wake":
                    return
                self._drain(key.fileobj, key.data)
            self._forward_due(time.monotonic())

    def _drain(self, sock: socket.socket, flow: _Flow | None) -> None:
        while True:
            try:
                data, sender = sock.recvfrom(_MAX_DATAGRAM)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                return  # e.g. ICMP port unreachable surfaced on a UDP socket: nothing to relay
            now_s = time.monotonic()
            if flow is None:  # from a client, on the front socket
                self._flow_for(sender).to_server.offer(data, now_s)
            elif sender == self.target:
                flow.to_client.offer(data, now_s)

    def _forward_due(self, now_s: float) -> None:
        for flow in list(self._flows.values()):
            for data in flow.to_server.poll(now_s):
                self._send(flow.upstream, data, self.target)
            for data in flow.to_client.poll(now_s):
                self._send(self._front, data, flow.client)

    @staticmethod
    def _send(sock: socket.socket, data: bytes, address: tuple[str, int]) -> None:
        # a full buffer or a vanished peer loses the datagram, as the radio would
        with contextlib.suppress(OSError):
            sock.sendto(data, address)
