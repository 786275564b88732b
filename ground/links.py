"""The bridge's network outputs: UDP for MAVLink, UDP or TCP for Cursor on Target.

Every link is isolated: a send that fails (a GCS that went away, a TAK server that refuses) is
counted and, for TCP, retried with exponential backoff; nothing here raises into the bridge.
The UDP sockets are non-blocking; TCP goes through a writer thread (:class:`TcpOutput`), so a
slow or unreachable server never holds up the bridge's loop.

Specs (as on the command line):

* MAVLink: ``udpout:HOST:PORT`` (send to a GCS that listens, as QGroundControl does on
  14550; its replies come back to our port) or ``udpin:HOST:PORT`` (listen; answer whoever
  spoke last).
* TAK: ``udp://HOST:PORT`` (multicast such as the SA default 239.2.3.1:6969, or unicast) or
  ``tcp://HOST:PORT`` (a TAK server's streaming input, e.g. 8087).
"""

from __future__ import annotations

import contextlib
import errno
import ipaddress
import queue
import socket
import threading
import time
from urllib.parse import urlparse

__all__ = [
    "LinkError",
    "TcpOutput",
    "TcpStream",
    "UdpLink",
    "parse_mavlink_spec",
    "parse_tak_spec",
]

_MAX_DATAGRAM = 65535


class LinkError(ValueError):
    """A link spec that cannot be used (the message names it)."""


def _host_port(text: str, what: str) -> tuple[str, int]:
    host, _, port = text.rpartition(":")
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise LinkError(f"{what} {text!r}: want HOST:PORT")
    return host, int(port)


def parse_mavlink_spec(spec: str) -> tuple[str, tuple[str, int]]:
    """``("udpout" | "udpin", (host, port))`` from ``udpout:HOST:PORT`` / ``udpin:HOST:PORT``."""
    kind, _, rest = spec.partition(":")
    if kind not in ("udpout", "udpin") or not rest:
        raise LinkError(f"--mavlink {spec!r}: want udpout:HOST:PORT or udpin:HOST:PORT")
    return kind, _host_port(rest, "--mavlink")


def parse_tak_spec(spec: str) -> tuple[str, tuple[str, int]]:
    """``("udp" | "tcp", (host, port))`` from ``udp://HOST:PORT`` / ``tcp://HOST:PORT``."""
    url = urlparse(spec)
    if url.scheme not in ("udp", "tcp") or not url.hostname or not url.port:
        raise LinkError(f"--tak {spec!r}: want udp://HOST:PORT or tcp://HOST:PORT")
    return url.scheme, (url.hostname, url.port)


class UdpLink:
    """One UDP socket: ``mode="out"`` sends to ``address`` (and hears its replies),
    ``mode="in"`` listens on ``address`` and answers whoever spoke last.

    ``bind`` errors (a port in use) raise :class:`LinkError` at construction, so a command can
    say so before it starts; everything after is counted in :attr:`counts`.
    """

    def __init__(self, address: tuple[str, int], mode: str = "out", *, ttl: int = 1) -> None:
        self.address = address
        self.mode = mode
        self.peer: tuple[str, int] | None = address if mode == "out" else None
        self.counts = {"sent": 0, "received": 0, "send_errors": 0}
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            if mode == "in":
                self.sock.bind(address)
            else:
                self.sock.bind(("0.0.0.0", 0))
                with contextlib.suppress(ValueError):
                    if ipaddress.ip_address(address[0]).is_multicast:
                        self.sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, ttl)
        except OSError as exc:
            self.sock.close()
            raise LinkError(f"cannot bind UDP {address[0]}:{address[1]}: {exc.strerror}") from None
        self.sock.setblocking(False)

    def fileno(self) -> int:
        return self.sock.fileno()

    def send(self, frames: list[bytes]) -> None:
        if self.peer is None:
            return  # udpin: nobody has spoken yet
        for frame in frames:
            try:
                self.sock.sendto(frame, self.peer)
                self.counts["sent"] += 1
            except OSError:
                self.counts["send_errors"] += 1  # full buffer, no route: the radio way

    def poll(self) -> list[bytes]:
        out = []
        while True:
            try:
                data, sender = self.sock.recvfrom(_MAX_DATAGRAM)
            except (BlockingIOError, InterruptedError):
                return out
            except OSError:
                # ICMP port unreachable from a send to a GCS that is not there (yet)
                self.counts["send_errors"] += 1
                return out
            self.counts["received"] += 1
            if self.mode == "in":
                self.peer = sender
            out.append(data)

    def close(self) -> None:
        self.sock.close()


class TcpStream:
    """A TCP client that streams to a server, reconnecting with exponential backoff (the
    synchronous core of :class:`TcpOutput`; its calls may block up to ``timeout_s``).

    While disconnected (or backing off) what is sent is dropped and counted; a broken
    connection is closed and retried after ``backoff_s`` (1 s, doubling to ``max_backoff_s``).
    """

    def __init__(
        self, address: tuple[str, int], *, max_backoff_s: float = 30.0, timeout_s: float = 2.0
    ) -> None:
        self.address = address
        self.max_backoff_s = max_backoff_s
        self.timeout_s = timeout_s
        self.sock: socket.socket | None = None
        self.backoff_s = 1.0
        self.retry_at_s = 0.0
        self.counts = {"sent": 0, "dropped": 0, "connects": 0, "connect_failures": 0}

    @property
    def connected(self) -> bool:
        return self.sock is not None

    def _connect(self, now_s: float) -> None:
        if self.sock is not None or now_s < self.retry_at_s:
            return
        try:
            sock = socket.create_connection(self.address, timeout=self.timeout_s)
        except OSError:
            self.counts["connect_failures"] += 1
            self.retry_at_s = now_s + self.backoff_s
            self.backoff_s = min(self.max_backoff_s, 2 * self.backoff_s)
            return
        sock.settimeout(self.timeout_s)
        self.sock = sock
        self.backoff_s = 1.0
        self.counts["connects"] += 1

    def send(self, payloads: list[bytes], now_s: float) -> None:
        self._connect(now_s)
        if self.sock is None:
            self.counts["dropped"] += len(payloads)
            return
        try:
            for p in payloads:
                self.sock.sendall(p)
                self.counts["sent"] += 1
        except OSError as exc:
            self.counts["dropped"] += 1
            with contextlib.suppress(OSError):
                self.sock.close()
            self.sock = None
            self.retry_at_s = now_s + (0.0 if exc.errno == errno.EPIPE else self.backoff_s)

    def close(self) -> None:
        if self.sock is not None:
            with contextlib.suppress(OSError):
                self.sock.close()
            self.sock = None


class TcpOutput:
    """A :class:`TcpStream` behind a writer thread, so that a slow or unreachable server never
    holds up the caller: :meth:`send` queues the batch and returns; a full queue (the server
    cannot keep up) drops the oldest batch, counted in ``counts["dropped"]``."""

    def __init__(self, address: tuple[str, int], *, queue_batches: int = 4, **kw) -> None:
        self.stream = TcpStream(address, **kw)
        self.address = address
        self._queue: queue.Queue = queue.Queue(maxsize=queue_batches)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="ground-tcp", daemon=True)
        self._thread.start()

    @property
    def counts(self) -> dict:
        return self.stream.counts

    def send(self, payloads: list[bytes], now_s: float | None = None) -> None:
        while True:
            try:
                self._queue.put_nowait(list(payloads))
                return
            except queue.Full:
                with contextlib.suppress(queue.Empty):
                    self.stream.counts["dropped"] += len(self._queue.get_nowait())

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                batch = self._queue.get(timeout=0.2)
            except queue.Empty:
                continue
            self.stream.send(batch, time.monotonic())

    def close(self) -> None:
        self._stop.set()
        self._thread.join(self.stream.timeout_s + 1.0)
        self.stream.close()
