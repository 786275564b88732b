"""The Zenoh transport: one agent's :class:`~transport.bus.Bus` endpoint on a Zenoh session.

A thin adapter, no protocol or control logic: it maps swarm-relative keys to
``emberline/<swarm>/<key>``, puts the sender id, the publish wall time (for latency figures) and
a per-key publication counter in the Zenoh attachment, pulls received samples from a
``RingChannel`` and applies the receiving side of the radio link (one seeded ``netem.Link`` per
sender) before handing payloads over.

Delivery. ``delivery="radio"`` (what agents fly with) publishes radio keys with
``CongestionControl.DROP``: a put that finds Zenoh's transmit queue full is dropped rather than
blocking the agent's loop, as a radio drops what it cannot send. That happens when a burst
meets a starved transmit thread (a busy CPU), at the publisher or at the router. Those losses
happen before the receiver sees anything, so the receiver counts them from gaps in the
publication counter: ``stats["transport_lost"]`` (and ``"transport_late"`` for a counter that
goes backwards). ``delivery="reliable"`` publishes with ``CongestionControl.BLOCK`` and
``Reliability.RELIABLE`` for a consumer that needs every message (tools and tests that check
exact delivery); ``put`` may then wait for queue space. Truth keys always wait for queue space
(never dropped, lowest priority): they are the evaluation's record, not radio traffic.

Threads. A Zenoh callback would run on Zenoh's own threads; we keep those free of Python work
by using a ``RingChannel``. One small pump thread per subscription blocks in the channel's
``recv`` (which releases the GIL), takes whatever else has arrived in the same GIL hold,
stamps the arrival time, reads each attachment and drops a sample carrying our own id (another
session claiming it: a forger's flood never wakes a loop; such a sample is counted in ``self``,
not in ``received``), queues the rest and (for the ``wake_on`` subscriptions) wakes
:meth:`wait`, so a loop can sleep until its next deadline *or* an arrival without polling.
Everything else (parsing keys, impairment, counters) happens in the caller's thread, in
:meth:`receive`; :meth:`receive_timed` also gives each delivery's arrival time, which a frame
handled later than it arrived needs (a peer's clock offset is estimated from arrival − stamp;
an impaired link's delay runs from the arrival).

Keys. Radio keys are ``guidance`` and ``state/<id>``; ``truth/...`` carries evaluation
telemetry and is never impaired. A sample whose key is outside this namespace, whose attachment
is missing or malformed, or whose ``state/<id>`` disagrees with the attached sender, is counted
in :attr:`ZenohBus.stats` and dropped.
"""

from __future__ import annotations

import contextlib
import re
import threading
import time
from collections import deque
from collections.abc import Sequence
from typing import Any

from transport.bus import Bus, BusClosedError, Delivery, frame_radio, is_radio_key, unframe_radio
from transport.zenoh_config import (
    DEFAULT_SUBSCRIPTIONS,
    KEY_ROOT,
    Attachment,
    ZenohBusError,
    decode_attachment,
    encode_attachment,
    publisher_qos,
    seq_gap,
    zenoh_config,
)

#: Guidance latency samples held between two ``take_guidance_latencies_ms`` calls.
LATENCY_SAMPLES_MAX = 4096
_DELIVERIES = ("radio", "reliable")
_VALID_KEY = re.compile(r"^[A-Za-z0-9_\-]+(/[A-Za-z0-9_\-]+)*$")
_SWARM = re.compile(r"^[A-Za-z0-9_\-]+$")
_STATE_KEY = re.compile(r"^state/(\d{1,3})$")
_TRUTH_KEY = re.compile(r"^truth/\d{1,3}(/[A-Za-z0-9_\-]+)*$")

#: Key strings whose parse is kept (``ZenohBus._key_of``).
_KEY_CACHE_MAX = 1024
#: Samples a pump thread takes from its channel in one GIL hold, at most.
_PUMP_BATCH = 256
_UNSEEN = object()

__all__ = ["LATENCY_SAMPLES_MAX", "ZenohBus"]


class ZenohBus(Bus):
    """One agent's endpoint on a Zenoh swarm bus.

    Parameters
    ----------
    agent_id : int
        This endpoint's id, 0..255 (255 for an observer that never publishes radio keys).
    swarm : str
        Swarm name: keys live under ``emberline/<swarm>/``.
    connect, listen : sequence of str
        Explicit Zenoh endpoints (e.g. the router's ``tcp/127.0.0.1:7447``).
    link_spec : netem.LinkSpec | str | None
        Receive-side impairment applied to radio keys, one independent link per sender, seeded
        with ``netem.link_seed(seed, sender, agent_id)``. None: no impairment.
    seed : int
        Base seed of the links.
    mode : {"peer", "client"}
        Zenoh session mode.
    subscriptions : sequence of str
        Swarm-relative key expressions to receive (agents need only :data:`RADIO_SUBSCRIPTIONS`).
    capacity : int
        Samples held between two :meth:`receive` calls; beyond it the oldest are dropped and
        counted (``stats["overflow"]``).
    liveliness : bool
        Declare the token ``emberline/<swarm>/alive/<agent_id>`` (an observer may not).
    scouting : bool
        Multicast scouting.
    wake_on : sequence of str or None
        The subscriptions whose arrivals wake :meth:`wait` (None: all; ``()``: none). An agent
        process passes ``()``: it collects everything at its next scheduled step (each sample
        keeps the arrival time its pump thread stamped), so a guidance to the whole team does
        not wake every follower's loop at once.
    delivery : {"radio", "reliable"}
        ``"radio"``: radio keys are dropped, and counted by the receivers, when Zenoh's queue is
        full (see the module doc). ``"reliable"``: ``put`` waits for queue space instead.
    """

    def __init__(
        self,
        agent_id: int,
        swarm: str,
        *,
        connect: Sequence[str] = (),
        listen: Sequence[str] = (),
        link_spec: Any = None,
        seed: int = 0,
        mode: str = "peer",
        subscriptions: Sequence[str] = DEFAULT_SUBSCRIPTIONS,
        capacity: int = 4096,
        liveliness: bool = True,
        scouting: bool = False,
        wake_on: Sequence[str] | None = None,
        delivery: str = "radio",
        tls: Any = None,
    ) -> None:
        import zenoh

        if not 0 <= int(agent_id) <= 255:
            raise ValueError(f"agent_id must be in 0..255, got {agent_id}")
        if not _SWARM.match(swarm):
            raise ValueError(f"swarm name must be letters, digits, '-' or '_', got {swarm!r}")
        if mode not in ("peer", "client"):
            raise ValueError(f"mode must be 'peer' or 'client', got {mode!r}")
        if delivery not in _DELIVERIES:
            raise ValueError(f"delivery must be one of {_DELIVERIES}, got {delivery!r}")
        self._delivery = delivery
        self._mode = mode
        # publication counters of our keys, and the last counter seen per (sender, key)
        self._published_seq: dict[str, int] = {}
        self._last_seq: dict[tuple[int, str], int] = {}
        self._id = int(agent_id)
        self._swarm = swarm
        self._prefix = f"{KEY_ROOT}/{swarm}/"
        self._alive_prefix = f"{self._prefix}alive/"
        self._link_spec = link_spec
        self._seed = int(seed)
        self._links: dict[int, Any] = {}
        self._closed = False
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._queue: deque[tuple[int, Any, Attachment | None]] = deque(maxlen=capacity)
        # bounded: a consumer that never takes the samples (e.g. the ground bridge) keeps
        # only the most recent ones
        self._latency_ms: deque[float] = deque(maxlen=LATENCY_SAMPLES_MAX)
        self.stats: dict[str, int] = {
            "published": 0,
            "received": 0,
            "delivered": 0,
            "truth_received": 0,
            "self": 0,
            "bad_key": 0,
            "bad_attachment": 0,
            "sender_mismatch": 0,
            "overflow": 0,
            "transport_lost": 0,
            "transport_late": 0,
        }
        self._zenoh = zenoh
        cfg = zenoh_config(mode=mode, connect=connect, listen=listen, scouting=scouting, tls=tls)
        try:
            self._session = zenoh.open(cfg)
        except Exception as exc:
            raise ZenohBusError.from_zenoh(exc, [*connect, *listen]) from exc
        self._publishers: dict[str, Any] = {}
        self._subscribers: list[Any] = []
        self._alive_sub: Any = None
        self._token: Any = None
        self._pumps: list[threading.Thread] = []
        self._key_cache: dict[str, tuple[str, int | None] | None] = {}
        try:
            self._declare(zenoh, subscriptions, capacity, liveliness, wake_on)
        except BaseException as exc:
            # Nothing may outlive a bus that failed to build: undeclare and close the session.
            self.close()
            if isinstance(exc, Exception) and not isinstance(exc, ZenohBusError):
                raise ZenohBusError(
                    f"cannot set up the Zenoh bus of agent {self._id} in swarm {swarm!r}: {exc}"
                ) from exc
            raise

    def _declare(self, zenoh, subscriptions, capacity, liveliness, wake_on) -> None:
        # One entity at a time, each kept as soon as it exists, so close() releases a partial set.
        for sub in subscriptions:
            self._subscribers.append(
                self._session.declare_subscriber(
                    self._prefix + sub,
                    zenoh.handlers.RingChannel(capacity),
                    allowed_origin=zenoh.Locality.REMOTE,
                )
            )
        self._alive_sub = self._session.liveliness().declare_subscriber(
            self._alive_prefix + "*", zenoh.handlers.RingChannel(256), history=True
        )
        if liveliness:
            self._token = self._session.liveliness().declare_token(
                f"{self._alive_prefix}{self._id}"
            )
        for sub, expr in zip(self._subscribers, subscriptions, strict=True):
            pump = threading.Thread(
                target=self._pump,
                args=(sub.handler, wake_on is None or expr in wake_on),
                name=f"zenoh-pump-{self._id}-{expr}",
                daemon=True,
            )
            self._pumps.append(pump)
            pump.start()

    # -- Bus -------------------------------------------------------------------------------

    @property
    def endpoint_id(self) -> int:
        return self._id

    @property
    def swarm(self) -> str:
        return self._swarm

    @property
    def closed(self) -> bool:
        return self._closed

    def publish(self, key: str, payload: bytes) -> None:
        """Put ``payload`` under ``emberline/<swarm>/<key>``; never blocks on a full link."""
        self._check_open()
        publisher = self._publishers.get(key)
        if publisher is None:
            publisher = self._declare_publisher(key)
        seq = self._published_seq.get(key, 0)
        self._published_seq[key] = seq + 1
        publisher.put(bytes(payload), attachment=encode_attachment(self._id, time.time_ns(), seq))
        self.stats["published"] += 1

    def receive(self, now_s: float) -> list[Delivery]:
        """Drain arrivals, pass radio keys through their sender's link, return what is due."""
        return [delivery for delivery, _ in self.receive_timed(now_s)]

    def receive_timed(self, now_s: float) -> list[tuple[Delivery, int]]:
        """:meth:`receive`, each delivery with its arrival wall time (ns since the Unix epoch).

        Through an impaired link a radio sample is offered at the time it arrived, on the
        caller's clock (``now_s`` less how long ago that was), not at this call: a caller that
        drains the bus once a tick then sees the link's delay from the arrival, and each
        delivery it lets through comes with the time it became due."""
        self._check_open()
        with self._lock:
            arrived = list(self._queue)
            self._queue.clear()
            self._wake.clear()
        # wall ns = caller's seconds * 1e9 + offset_ns, for this call
        offset_ns = time.time_ns() - round(now_s * 1e9)
        out: list[tuple[Delivery, int]] = []
        for arrival_ns, sample, ident in arrived:
            parsed = self._parse(sample, arrival_ns, ident)
            if parsed is None:
                continue
            key, sender, payload = parsed
            if self._link_spec is None or not is_radio_key(key):
                out.append(((key, sender, payload), arrival_ns))
            else:
                arrived_s = min(now_s, (arrival_ns - offset_ns) / 1e9)
                self._link(sender).offer(frame_radio(key, payload), arrived_s)
        for sender, link in self._links.items():
            for due_s, data in link.poll_timed(now_s):
                unpacked = unframe_radio(data, sender)
                if unpacked is None:
                    self.stats["bad_key"] += 1
                    continue
                out.append(((unpacked[0], sender, unpacked[1]), round(due_s * 1e9) + offset_ns))
        self.stats["delivered"] += len(out)
        return out

    def close(self) -> None:
        """Undeclare everything and close the session. Idempotent."""
        if self._closed:
            return
        self._closed = True
        self._wake.set()
        entities = [*self._publishers.values(), *self._subscribers, self._alive_sub, self._token]
        for entity in (e for e in entities if e is not None):
            # Already gone with a closing session: nothing is left to release.
            with contextlib.suppress(Exception):
                entity.undeclare()
        self._session.close()
        for pump in self._pumps:
            if pump.is_alive():
                pump.join(timeout=2.0)

    # -- extras of this transport ---------------------------------------------------------

    def wait(self, timeout_s: float) -> bool:
        """Block up to ``timeout_s`` for an arrival (or close); True if something arrived."""
        if timeout_s <= 0:
            return self._wake.is_set()
        return self._wake.wait(timeout_s)

    def interrupt(self) -> None:
        """Wake a thread blocked in :meth:`wait` (safe from a signal handler)."""
        self._wake.set()

    def next_due_s(self) -> float | None:
        """Earliest time a message held by an impaired link becomes due (None: nothing held)."""
        dues = [d for d in (link.next_due_s() for link in self._links.values()) if d is not None]
        return min(dues) if dues else None

    def routed(self) -> bool:
        """Whether what is published now can reach anyone: a client session has a router
        (a peer session is taken as routed: it cannot tell)."""
        if self._closed:
            return False
        if self._mode != "client":
            return True
        try:
            return any(True for _ in self._session.info.routers_zid())
        except Exception:  # a session closing under us
            return False

    def peer_events(self) -> list[tuple[int, bool]]:
        """Liveliness changes since the last call: ``(peer_id, alive)``, own token excluded."""
        self._check_open()
        events: list[tuple[int, bool]] = []
        while (sample := self._alive_sub.try_recv()) is not None:
            suffix = str(sample.key_expr)[len(self._alive_prefix) :]
            if not suffix.isdigit() or int(suffix) == self._id:
                continue
            events.append((int(suffix), sample.kind == self._zenoh.SampleKind.PUT))
        return events

    def take_guidance_latencies_ms(self) -> list[float]:
        """Publish→arrival latencies (ms, wall clock) of guidance received since the last call.

        Measured when the sample reaches this process, before the link's impairment. At most
        ``LATENCY_SAMPLES_MAX`` are held between calls (the oldest are dropped first).
        """
        with self._lock:
            samples = list(self._latency_ms)
            self._latency_ms.clear()
        return samples

    def link_stats(self) -> dict[int, dict[str, int]]:
        """Per-sender link counters (empty without impairment)."""
        return {sender: link.stats.as_dict() for sender, link in self._links.items()}

    # -- internals ------------------------------------------------------------------------

    def _check_open(self) -> None:
        if self._closed:
            raise BusClosedError(f"ZenohBus {self._id} of swarm {self._swarm!r} is closed")

    def _declare_publisher(self, key: str) -> Any:
        if not isinstance(key, str) or not _VALID_KEY.match(key):
            raise ValueError(f"bad bus key {key!r}: expected e.g. 'guidance' or 'state/3'")
        qos = publisher_qos(self._zenoh, key, self._delivery)
        publisher = self._session.declare_publisher(self._prefix + key, **qos)
        self._publishers[key] = publisher
        return publisher

    def _pump(self, handler: Any, wakes: bool) -> None:
        while True:
            try:
                sample = handler.recv()
            except Exception:  # the channel closed: the subscriber was undeclared
                return
            arrival_ns = time.time_ns()
            batch = [sample]
            while len(batch) < _PUMP_BATCH:
                try:
                    more = handler.try_recv()
                except Exception:
                    break
                if more is None:
                    break
                batch.append(more)
            kept = []
            for sample in batch:
                raw = sample.attachment
                ident = decode_attachment(raw.to_bytes() if raw is not None else None)
                # Our own id from another session (a forger, or a restarted twin): dropped
                # here, so that it never wakes the loop.
                own = ident is not None and ident.sender_id == self._id
                kept.append((own, sample, ident))
            fresh = False
            with self._lock:
                for own, sample, ident in kept:
                    if own:
                        self.stats["self"] += 1
                        continue
                    if len(self._queue) == self._queue.maxlen:
                        self.stats["overflow"] += 1
                    self._queue.append((arrival_ns, sample, ident))
                    fresh = True
            if wakes and fresh:
                self._wake.set()

    def _key_of(self, full_key: str) -> tuple[str, int | None] | None:
        """``(swarm-relative key, the sender a state key names)``, or None for a key outside
        our namespace; kept per key string (a team has a few dozen), up to a bound so that a
        stream of made-up keys cannot grow it."""
        cached = self._key_cache.get(full_key, _UNSEEN)
        if cached is not _UNSEEN:
            return cached
        parsed: tuple[str, int | None] | None = None
        if full_key.startswith(self._prefix):
            key = full_key[len(self._prefix) :]
            state = _STATE_KEY.match(key)
            if state:
                parsed = (key, int(state.group(1)))
            elif key == "guidance" or _TRUTH_KEY.match(key):
                parsed = (key, None)
        if len(self._key_cache) < _KEY_CACHE_MAX:
            self._key_cache[full_key] = parsed
        return parsed

    def _parse(self, sample: Any, arrival_ns: int, ident: Attachment | None) -> Delivery | None:
        self.stats["received"] += 1
        parsed = self._key_of(str(sample.key_expr))
        if parsed is None:
            self.stats["bad_key"] += 1
            return None
        key, state_sender = parsed
        if ident is None:
            self.stats["bad_attachment"] += 1
            return None
        sender, publish_ns, seq = ident
        if state_sender is not None and state_sender != sender:
            self.stats["sender_mismatch"] += 1
            return None
        if seq is not None:
            self._count_gap(sender, key, seq)
        if not is_radio_key(key):
            self.stats["truth_received"] += 1
        elif key == "guidance" and publish_ns is not None:
            self._latency_ms.append((arrival_ns - publish_ns) / 1e6)
        return key, sender, sample.payload.to_bytes()

    def _count_gap(self, sender: int, key: str, seq: int) -> None:
        last = self._last_seq.get((sender, key))
        if last is not None:
            gap = seq_gap(last, seq)
            if gap >= 0:
                self.stats["transport_lost"] += gap
            elif seq != 0:  # an older publication overtaken by a newer one
                self.stats["transport_late"] += 1
                return
            # seq 0 not after ``last``: the sender restarted its counters, nothing was lost
        self._last_seq[(sender, key)] = seq

    def _link(self, sender: int) -> Any:
        link = self._links.get(sender)
        if link is None:
            import netem

            link = netem.Link(self._link_spec, netem.link_seed(self._seed, sender, self._id))
            self._links[sender] = link
        return link

    def __repr__(self) -> str:
        state = "closed" if self._closed else "open"
        return f"ZenohBus(id={self._id}, swarm={self._swarm!r}, {state})"
