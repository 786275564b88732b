"""The transport seam: what an agent runtime needs from a bus, and nothing more.

Keys are relative to the swarm: ``"guidance"``, ``"state/<id>"``, ``"truth/<id>"``. A concrete
bus maps them to its own namespace (Zenoh: ``emberline/<swarm>/<key>``).

Rules every bus obeys (the conformance suite in ``tests/transport`` checks them on each backend):

* ``publish`` never blocks and never raises for a full or lossy link: a message the link drops
  is counted, not reported.
* ``receive(now_s)`` drains what has arrived by ``now_s`` without blocking, as a list of
  ``(key, sender_id, payload)``; ``sender_id`` is the publishing endpoint's id as the transport
  saw it (not parsed from the payload, which may be corrupt).
* an endpoint never receives its own publications.
* radio keys (everything but ``truth/...``) pass through the receiving link's impairment, one
  independent link per (sender, receiver); ``truth/...`` is never impaired.
* ``close`` is idempotent; after it, ``publish`` and ``receive`` raise ``BusClosedError``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

__all__ = [
    "TRUTH_PREFIX",
    "Bus",
    "BusClosedError",
    "Delivery",
    "frame_radio",
    "is_radio_key",
    "unframe_radio",
]

#: Keys under this prefix carry out-of-band ground truth for evaluation; never impaired.
TRUTH_PREFIX = "truth/"

#: One received message: (key relative to the swarm, sender id, payload bytes).
Delivery = tuple[str, int, bytes]


class BusClosedError(RuntimeError):
    """Raised when a closed bus endpoint is used."""


def is_radio_key(key: str) -> bool:
    """True when ``key`` travels over the (impairable) radio link rather than the truth channel."""
    return not key.startswith(TRUTH_PREFIX)


# What an impaired link carries: a one-byte tag naming the radio key, then the payload (a sender
# publishes only ``guidance`` and its own ``state/<id>``, so the tag and the sender give the key).
# The tag is part of what the link may corrupt: a copy whose flipped bit lands in it fails to
# map back, and the receiving bus counts it as a bad key, as a real radio would garble it.
_TAG_GUIDANCE = 0x00
_TAG_STATE = 0x5A


def frame_radio(key: str, payload: bytes) -> bytes:
    """The bytes an impaired link carries for a radio publication on ``key``."""
    return bytes([_TAG_GUIDANCE if key == "guidance" else _TAG_STATE]) + payload


def unframe_radio(data: bytes, sender: int) -> tuple[str, bytes] | None:
    """``(key, payload)`` back from :func:`frame_radio`'s bytes; None for a garbled tag."""
    if not data:
        return None
    if data[0] == _TAG_GUIDANCE:
        return "guidance", data[1:]
    if data[0] == _TAG_STATE:
        return f"state/{sender}", data[1:]
    return None


class Bus(ABC):
    """One agent's endpoint on a swarm bus."""

    @property
    @abstractmethod
    def endpoint_id(self) -> int:
        """The id of the agent that owns this endpoint."""

    @abstractmethod
    def publish(self, key: str, payload: bytes) -> None:
        """Send ``payload`` under ``key`` to every other endpoint of the swarm."""

    @abstractmethod
    def receive(self, now_s: float) -> list[Delivery]:
        """Everything delivered to this endpoint by ``now_s``, oldest first, without blocking."""

    @abstractmethod
    def close(self) -> None:
        """Release the endpoint. Idempotent."""

    def __enter__(self) -> Bus:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()
