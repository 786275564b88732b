"""The in-memory bus: every agent of a swarm in one process, on simulated time.

``MemoryNetwork`` is the shared medium; ``net.attach(agent_id)`` gives one agent its
``MemoryBus`` endpoint. A publication at mission time ``t`` (``net.set_time(t)`` or the
``now_s`` argument) is offered to one ``netem.Link`` per (sender, receiver) pair, so a broadcast
is lost independently at each receiver, as radio is; ``receive(now_s)`` returns what those
links have delivered by ``now_s``. Truth keys (``truth/...``) bypass the links: never impaired.

A link carries ``transport.bus.frame_radio`` bytes, as the Zenoh bus's links do: a frame whose
key tag the link corrupted is counted in the receiver's ``stats["bad_key"]`` and dropped.

Liveliness mirrors Zenoh's tokens: attaching or closing an endpoint queues ``(peer_id,
alive)`` for every other endpoint's ``peer_events()``.
"""

from __future__ import annotations

import heapq

from transport.bus import Bus, BusClosedError, Delivery, frame_radio, is_radio_key, unframe_radio

__all__ = ["MemoryBus", "MemoryNetwork"]


class MemoryNetwork:
    """The shared in-process medium.

    Parameters
    ----------
    link_spec : netem.LinkSpec | str | None
        Impairment applied to every radio link (None: perfect links).
    seed : int
        Base seed; link (s -> r) uses ``netem.link_seed(seed, s, r)``.
    """

    def __init__(self, link_spec=None, seed: int = 0) -> None:
        if isinstance(link_spec, str):
            import netem

            link_spec = netem.parse_spec(link_spec)
        self.link_spec = link_spec
        self.seed = int(seed)
        self.now_s = 0.0
        self._endpoints: dict[int, MemoryBus] = {}
        self._links: dict[tuple[int, int], object] = {}
        self._links_to: dict[int, list[tuple[int, object]]] = {}
        self._order = 0

    def set_time(self, now_s: float) -> None:
        """Set the simulated time used for publications that give none."""
        self.now_s = float(now_s)

    def attach(self, agent_id: int, *, receive_truth: bool = True) -> MemoryBus:
        """A new endpoint for ``agent_id`` (an id may be attached again after it closed).

        ``receive_truth=False`` skips delivering ``truth/...`` keys to this endpoint (an agent
        never reads them; the in-memory runner collects them with its own endpoint).
        """
        agent_id = int(agent_id)
        if agent_id in self._endpoints:
            raise ValueError(f"MemoryNetwork.attach: agent id {agent_id} is already attached")
        bus = MemoryBus(self, agent_id, receive_truth)
        for other in self._endpoints.values():
            other._peer_events.append((agent_id, True))
            bus._peer_events.append((other.endpoint_id, True))
        self._endpoints[agent_id] = bus
        return bus

    def link(self, sender: int, receiver: int):
        """The directed link sender -> receiver (created on first use)."""
        key = (sender, receiver)
        link = self._links.get(key)
        if link is None:
            import netem

            link = netem.Link(self.link_spec, netem.link_seed(self.seed, sender, receiver))
            self._links[key] = link
            self._links_to.setdefault(receiver, []).append((sender, link))
        return link

    def link_stats(self) -> dict[str, dict[str, int]]:
        """Every link's counters, keyed ``"sender->receiver"`` (as the process launcher's
        summary keys them)."""
        return {f"{s}->{r}": link.stats.as_dict() for (s, r), link in sorted(self._links.items())}

    def next_due_s(self) -> float | None:
        """The earliest pending delivery time over all links, or None."""
        due = [t for link in self._links.values() if (t := link.next_due_s()) is not None]
        return min(due) if due else None

    # -- used by MemoryBus ---------------------------------------------------------------------

    def _publish(self, sender: int, key: str, payload: bytes, now_s: float) -> None:
        radio = is_radio_key(key)
        for rid, bus in self._endpoints.items():
            if rid == sender:
                continue
            if radio:
                if self.link_spec is None:
                    bus._push(now_s, key, sender, payload)
                else:
                    self.link(sender, rid).offer(frame_radio(key, payload), now_s)
            elif bus.receive_truth:
                bus._push(now_s, key, sender, payload)

    def _detach(self, bus: MemoryBus) -> None:  # liveliness loss, as Zenoh reports it
        if self._endpoints.get(bus.endpoint_id) is bus:
            del self._endpoints[bus.endpoint_id]
            for other in self._endpoints.values():
                other._peer_events.append((bus.endpoint_id, False))

    def _poll_links_into(self, bus: MemoryBus, now_s: float) -> None:
        if self.link_spec is None:
            return
        for s, link in self._links_to.get(bus.endpoint_id, ()):
            for data in link.poll(now_s):
                unframed = unframe_radio(data, s)
                if unframed is None:
                    bus.stats["bad_key"] += 1
                    continue
                bus._push(now_s, unframed[0], s, unframed[1])


class MemoryBus(Bus):
    """One agent's endpoint on a ``MemoryNetwork``."""

    def __init__(self, net: MemoryNetwork, agent_id: int, receive_truth: bool = True) -> None:
        self._net = net
        self._id = agent_id
        self.receive_truth = receive_truth
        self._inbox: list[tuple[float, int, str, int, bytes]] = []
        self._peer_events: list[tuple[int, bool]] = []
        self._closed = False
        #: frames a link garbled beyond recognising their key
        self.stats: dict[str, int] = {"bad_key": 0}

    @property
    def endpoint_id(self) -> int:
        return self._id

    def publish(self, key: str, payload: bytes, now_s: float | None = None) -> None:
        """Send to every other endpoint; ``now_s`` defaults to the network's time."""
        if self._closed:
            raise BusClosedError(f"MemoryBus {self._id}: publish after close")
        t = self._net.now_s if now_s is None else float(now_s)
        self._net._publish(self._id, key, bytes(payload), t)

    def receive(self, now_s: float | None = None) -> list[Delivery]:
        """Everything delivered by ``now_s`` (defaults to the network's time), oldest first."""
        if self._closed:
            raise BusClosedError(f"MemoryBus {self._id}: receive after close")
        t = self._net.now_s if now_s is None else float(now_s)
        self._net._poll_links_into(self, t)
        out: list[Delivery] = []
        inbox = self._inbox
        while inbox and inbox[0][0] <= t:
            _, _, key, sender, payload = heapq.heappop(inbox)
            out.append((key, sender, payload))
        return out

    def peer_events(self) -> list[tuple[int, bool]]:
        """Liveliness changes since the last call: ``(peer_id, alive)``."""
        out, self._peer_events = self._peer_events, []
        return out

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            self._net._detach(self)

    def close_silently(self) -> None:
        """Close without a liveliness event: the others notice only by silence (lease)."""
        if not self._closed:
            self._closed = True
            if self._net._endpoints.get(self._id) is self:
                del self._net._endpoints[self._id]

    def _push(self, due_s: float, key: str, sender: int, payload: bytes) -> None:
        self._net._order += 1
        heapq.heappush(self._inbox, (due_s, self._net._order, key, sender, payload))
