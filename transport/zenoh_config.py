"""Zenoh set-up shared by the bus, the router and tools: configuration, keys, the attachment.

``zenoh_config`` builds a ``zenoh.Config`` with explicit endpoints and scouting on or off. The
attachment is what every publication carries beside its payload: the sender id, the publish
wall time and a per-key publication counter (:class:`Attachment`); receivers count the
publications missing between two counters with :func:`seq_gap`.
"""

from __future__ import annotations

import json
import struct
from collections.abc import Sequence
from typing import Any, NamedTuple

from transport.bus import is_radio_key

__all__ = [
    "DEFAULT_SUBSCRIPTIONS",
    "KEY_ROOT",
    "RADIO_SUBSCRIPTIONS",
    "Attachment",
    "ZenohBusError",
    "decode_attachment",
    "encode_attachment",
    "publisher_qos",
    "radio_rate_limits",
    "seq_gap",
    "zenoh_config",
]

#: Every Emberline key lives under ``emberline/<swarm>/``.
KEY_ROOT = "emberline"
#: What an agent listens to: the radio keys only (it never reads truth).
RADIO_SUBSCRIPTIONS: tuple[str, ...] = ("guidance", "state/*")
#: Default subscriptions: radio keys and the truth channel.
DEFAULT_SUBSCRIPTIONS: tuple[str, ...] = ("guidance", "state/*", "truth/**")

# Attachment: sender id (uint8), the publisher's wall clock in ns since the Unix epoch (int64)
# and the publication counter of that key at that sender (uint32), little-endian. A 1-byte
# attachment (sender only) is accepted too.
_ATTACHMENT = struct.Struct("<BqI")
_SEQ_MOD = 1 << 32
_MODES = ("peer", "client", "router")


class ZenohBusError(RuntimeError):
    """The Zenoh session could not be opened or configured.

    ``str(exc)`` is one short line (``transport.zenoh_errors``); ``detail`` is Zenoh's full
    text (None when the error is ours), ``kind`` one of ``zenoh_errors.KINDS``.
    """

    def __init__(self, message: str, *, detail: str | None = None, kind: str = "other") -> None:
        super().__init__(message)
        self.detail = detail
        self.kind = kind

    @classmethod
    def from_zenoh(cls, exc: BaseException, endpoints: Sequence[str] = ()) -> ZenohBusError:
        """The short line for a Zenoh exception, keeping its full text as ``detail``."""
        from transport.zenoh_errors import friendly_zenoh_error, zenoh_error_kind

        text = str(exc)
        return cls(friendly_zenoh_error(text, endpoints), detail=text, kind=zenoh_error_kind(text))


class Attachment(NamedTuple):
    """What a publication carries beside its payload."""

    sender_id: int
    #: publish wall time, ns since the Unix epoch (None in a sender-only attachment)
    publish_ns: int | None
    #: publication counter of this key at this sender, mod 2**32 (None: not counted)
    seq: int | None


def encode_attachment(sender_id: int, publish_ns: int, seq: int = 0) -> bytes:
    """Pack the sender id (0..255), the publish wall time (ns since the Unix epoch) and the
    key's publication counter (taken mod 2**32)."""
    return _ATTACHMENT.pack(sender_id, publish_ns, seq % _SEQ_MOD)


def decode_attachment(data: bytes | None) -> Attachment | None:
    """The :class:`Attachment` of a sample, or None when it is missing or malformed."""
    if data is None:
        return None
    if len(data) == _ATTACHMENT.size:
        return Attachment(*_ATTACHMENT.unpack(data))
    if len(data) == 1:
        return Attachment(data[0], None, None)
    return None


def seq_gap(last: int, seq: int) -> int:
    """Publications missed between counter values ``last`` and ``seq`` (mod 2**32): 0 for the
    next one, k for k missing, negative when ``seq`` is not newer than ``last``."""
    delta = (seq - last) % _SEQ_MOD
    if delta >= _SEQ_MOD // 2:
        delta -= _SEQ_MOD
    return delta - 1


#: How often a session tries its ``connect`` endpoints again while they do not answer (at
#: start and after losing them): from 250 ms, doubling, at most every second. Zenoh's default
#: grows to 4 s, so a team whose router came back after a few seconds' outage could stay cut
#: off for up to 4 s more; a retry a second costs one TCP connect attempt a second.
CONNECT_RETRY = {"period_init_ms": 250, "period_max_ms": 1000, "period_increase_factor": 2}


def zenoh_config(
    *,
    mode: str = "peer",
    connect: Sequence[str] = (),
    listen: Sequence[str] = (),
    scouting: bool = False,
    tls: Any = None,
    access_control: dict | None = None,
    downsampling: list | None = None,
) -> Any:
    """A ``zenoh.Config`` with explicit endpoints and multicast scouting on or off.

    Parameters
    ----------
    mode : {"peer", "client", "router"}
    connect, listen : sequence of str
        Zenoh endpoints such as ``"tcp/127.0.0.1:7447"``. An empty ``listen`` keeps Zenoh's
        default for the mode (a peer then listens on an ephemeral port of every interface).
    scouting : bool
        Multicast scouting (off in tests: peers only find each other through the endpoints).
    tls : transport.tls.TlsIdentity, optional
        Mutual TLS on every link with this identity (``tcp/`` endpoints become ``tls/``).
    access_control : dict, optional
        A router's access-control rules (``transport.acl.access_control``).
    downsampling : list, optional
        A router's per-link rate limits (:func:`radio_rate_limits`).
    """
    import zenoh

    if mode not in _MODES:
        raise ZenohBusError(f"mode must be one of {_MODES}, not {mode!r}")
    if tls is not None:
        from transport.tls import tls_endpoint, tls_link_settings

        try:
            connect = [tls_endpoint(e) for e in connect]
            listen = [tls_endpoint(e) for e in listen]
        except ValueError as exc:
            raise ZenohBusError(str(exc)) from None
    obj: dict[str, Any] = {
        "mode": mode,
        "connect": {"endpoints": list(connect), "retry": dict(CONNECT_RETRY)},
        "scouting": {"multicast": {"enabled": bool(scouting)}},
    }
    if listen:
        obj["listen"] = {"endpoints": list(listen)}
    if tls is not None:
        obj["transport"] = {"link": {"tls": tls_link_settings(tls)}}
    if access_control is not None:
        obj["access_control"] = access_control
    if downsampling:
        obj["downsampling"] = downsampling
    try:
        return zenoh.Config.from_json5(json.dumps(obj))
    except Exception as exc:  # zenoh raises ZError for a bad endpoint string
        raise ZenohBusError.from_zenoh(exc, [*connect, *listen]) from exc


#: Per-link caps a router puts on what comes in on the radio keys, frames/s: twice the largest
#: rate the team sends (``swarm.limits``: guidance 20 Hz, beacons 50 Hz per agent).
GUIDANCE_CAP_HZ = 40.0
BEACON_CAP_HZ = 100.0


def radio_rate_limits(n_agents: int | None = None) -> list[dict]:
    """A router's ``downsampling``: ingress caps on the radio keys of every swarm, per link.

    Zenoh keeps one budget per rule and per link: a flood on one link (an intruder's, or a
    runaway process) is cut to the cap there, and the other links keep theirs. A rule's budget
    is shared by every key it matches, so each agent id's beacons get their own rule
    (``n_agents`` known), and one rule over every ``state/*`` key caps the whole at
    ``n_agents`` (else 32) times the per-agent cap (beacons under ids outside the team). The
    gate keeps a minimum interval: of two frames closer than 1/cap on one link the second is
    dropped. Limits: a link between routers carries a whole site, so its guidance budget is
    shared by everything that site lets through.
    """
    team = int(n_agents or 0)
    rules = [{"key_expr": f"{KEY_ROOT}/*/guidance", "freq": GUIDANCE_CAP_HZ}]
    for k in range(team):
        rules.append({"key_expr": f"{KEY_ROOT}/*/state/{k}", "freq": BEACON_CAP_HZ})
    rules.append({"key_expr": f"{KEY_ROOT}/*/state/*", "freq": BEACON_CAP_HZ * (team or 32)})
    return [
        {"id": "radio-caps", "flows": ["ingress"], "messages": ["put", "delete"], "rules": rules}
    ]


def publisher_qos(zenoh: Any, key: str, delivery: str) -> dict[str, Any]:
    """``declare_publisher`` keyword arguments for a swarm-relative ``key``.

    ``delivery="radio"``: guidance skips batching, jumps the queue and is dropped rather than
    block (``express``, ``INTERACTIVE_HIGH``, ``DROP``); beacons the same at ``DATA_HIGH``.
    ``delivery="reliable"``: radio keys wait for queue space (``BLOCK``, ``RELIABLE``). Truth
    is the evaluation's record, not radio traffic: it always waits for queue space, at the
    lowest priority so that it never delays the radio.
    """
    if not is_radio_key(key):
        return {
            "priority": zenoh.Priority.DATA_LOW,
            "congestion_control": zenoh.CongestionControl.BLOCK,
        }
    if delivery == "reliable":
        return {
            "priority": zenoh.Priority.DATA_HIGH,
            "congestion_control": zenoh.CongestionControl.BLOCK,
            "reliability": zenoh.Reliability.RELIABLE,
        }
    return {
        "express": True,
        "priority": zenoh.Priority.INTERACTIVE_HIGH
        if key == "guidance"
        else zenoh.Priority.DATA_HIGH,
        "congestion_control": zenoh.CongestionControl.DROP,
    }
