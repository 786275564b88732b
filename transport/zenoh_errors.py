"""Zenoh's error text, said in one short line a person can act on.

Zenoh reports a failure as the Rust error chain with source paths (``... Address already in
use (os error 98) at .../tcp.rs:61.] at .../unicast.rs:338.``). :func:`zenoh_error_kind` sorts
it into the failures people meet (:data:`KINDS`) and :func:`friendly_zenoh_error` says each in
one line, naming the endpoint when Zenoh's text or the caller knows it. Both are pure
functions of the text; the full text stays on the exception (``ZenohBusError.detail``) for
``--verbose``.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

__all__ = ["KINDS", "friendly_zenoh_error", "strip_rust_locations", "zenoh_error_kind"]

#: The failures told apart, in the order they are tried.
KINDS = ("in_use", "unreachable", "tls", "bad_endpoint", "other")

_RUST_AT = re.compile(r"\s+at\s+\S+\.rs:\d+\.?")
_IN_USE = re.compile(r"address already in use", re.I)
_NOT_LOCAL = re.compile(r"cannot assign requested address", re.I)
_UNREACHABLE = re.compile(r"unable to connect to any of", re.I)
_TLS = re.compile(r"\btls\b", re.I)
_BAD_PORT = re.compile(r"invalid port", re.I)
_BAD_PROTOCOL = re.compile(r"not supported for (\S+) protocol", re.I)
_BAD_HOST = re.compile(r"failed to lookup address|name or service not known", re.I)
_BOUND_TO = re.compile(r"bound to (\S+?):\s*\[")
_LISTENER_ON = re.compile(r"listener on (\S+?)\.\s")
_CONNECT_TO = re.compile(r"Single\(([^)]+)\)")
_TLS_FILE = re.compile(r"Invalid TLS (\w[\w ]*?) file: ([^(]+?)\s*\(os error", re.I)
_TLS_SENTENCE = re.compile(r"listener on \S+?\.\s+(.+)", re.I)


def strip_rust_locations(text: str) -> str:
    """``text`` without Zenoh's `` at /…/file.rs:NN.`` source locations and its brackets."""
    out = _RUST_AT.sub("", text).replace("[", "").replace("]", "")
    return " ".join(out.split()).rstrip(".! ")


def zenoh_error_kind(text: str) -> str:
    """One of :data:`KINDS` for a Zenoh error text."""
    if _IN_USE.search(text):
        return "in_use"
    if _UNREACHABLE.search(text):
        return "unreachable"
    if _TLS.search(text) and re.search(r"certificate|private key|listener", text, re.I):
        return "tls"
    if any(p.search(text) for p in (_BAD_PORT, _BAD_PROTOCOL, _BAD_HOST, _NOT_LOCAL)):
        return "bad_endpoint"
    return "other"


def friendly_zenoh_error(text: str, endpoints: Sequence[str] = ()) -> str:
    """One short line for a Zenoh error text: port in use, nobody answering, a bad endpoint,
    a TLS file; anything else is Zenoh's own text without its Rust source locations.

    ``endpoints`` (those the session was given) are named when Zenoh's text names none.
    """
    named = _endpoints_named(text) or list(endpoints)
    where = ", ".join(named) if named else "the endpoint"
    kind = zenoh_error_kind(text)
    if kind == "in_use":
        return f"{where}: the port is in use by another process (another router?)"
    if kind == "unreachable":
        hint = ", and does it trust this certificate (--tls)" if "tls/" in where else ""
        return f"no router answers at {where} (is it running, at that address{hint}?)"
    if kind == "tls":
        return f"{where}: TLS: {_tls_reason(text)}"
    if kind == "bad_endpoint":
        return f"{where}: {_endpoint_reason(text)}"
    return strip_rust_locations(text)


def _endpoints_named(text: str) -> list[str]:
    for pattern in (_BOUND_TO, _CONNECT_TO):
        found = pattern.findall(text)
        if found:
            return found
    found = _LISTENER_ON.findall(text)
    proto = "tls/" if _TLS.search(text) else ""
    return [f"{proto}{e}" for e in found]


def _tls_reason(text: str) -> str:
    missing = _TLS_FILE.search(text)
    if missing:
        return f"cannot read the {missing.group(1).lower()} file ({missing.group(2).lower()})"
    sentence = _TLS_SENTENCE.search(strip_rust_locations(text))
    reason = sentence.group(1) if sentence else strip_rust_locations(text)
    return reason[:1].lower() + reason[1:]


def _endpoint_reason(text: str) -> str:
    if _BAD_PORT.search(text):
        return "not a valid endpoint: the port must be a number 0..65535 (e.g. tcp/HOST:7447)"
    protocol = _BAD_PROTOCOL.search(text)
    if protocol:
        return f"not a valid endpoint: unknown protocol {protocol.group(1)!r} (tcp, tls, udp, quic)"
    if _BAD_HOST.search(text):
        return "not a valid endpoint: the host name does not resolve"
    return "not an address of this host: listen on one of its own addresses, or 0.0.0.0"
