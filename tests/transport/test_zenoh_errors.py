"""Zenoh's failures said in one short line (``transport.zenoh_errors``), on errors Zenoh really
raises: a port in use, nobody listening, a malformed endpoint, a TLS file missing; the full
text is kept (``ZenohBusError.detail``) and printed under ``--verbose``."""

from __future__ import annotations

import socket
import subprocess
import sys

import pytest

from transport.router import free_tcp_endpoint
from transport.tls import TlsIdentity
from transport.zenoh_bus import ZenohBus
from transport.zenoh_config import ZenohBusError
from transport.zenoh_errors import friendly_zenoh_error, strip_rust_locations, zenoh_error_kind


@pytest.fixture
def taken_endpoint():
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        sock.listen()
        yield f"tcp/127.0.0.1:{sock.getsockname()[1]}"


def _failure(**kwargs) -> ZenohBusError:
    with pytest.raises(ZenohBusError) as exc:
        ZenohBus(1, "errors", liveliness=False, subscriptions=(), **kwargs).close()
    return exc.value


def _is_short(exc: ZenohBusError) -> None:
    line = str(exc)
    assert "\n" not in line and ".rs:" not in line and len(line) < 160, line
    assert exc.detail and ".rs:" in exc.detail  # Zenoh's own text, kept for --verbose


def test_a_port_in_use_says_so_and_names_the_endpoint(taken_endpoint):
    exc = _failure(mode="peer", listen=[taken_endpoint])
    _is_short(exc)
    assert exc.kind == "in_use"
    assert str(exc) == f"{taken_endpoint}: the port is in use by another process (another router?)"
    assert "Address already in use" in exc.detail


def test_no_router_listening_says_so_and_names_the_endpoint():
    endpoint = free_tcp_endpoint()
    exc = _failure(mode="client", connect=[endpoint])
    _is_short(exc)
    assert exc.kind == "unreachable"
    assert str(exc).startswith(f"no router answers at {endpoint} (is it running")


@pytest.mark.parametrize(
    ("endpoint", "says"),
    [
        ("tcp/127.0.0.1:abc", "the port must be a number"),
        ("foo/127.0.0.1:7447", "unknown protocol 'foo'"),
        ("tcp/no-such-host.invalid:7447", "the host name does not resolve"),
        ("tcp/192.0.2.1:7447", "not an address of this host"),
    ],
)
def test_a_malformed_or_foreign_endpoint_says_what_is_wrong_with_it(endpoint, says):
    exc = _failure(mode="peer", listen=[endpoint])
    _is_short(exc)
    assert exc.kind == "bad_endpoint"
    assert str(exc).startswith(f"{endpoint}: ") and says in str(exc)


def test_a_missing_tls_file_is_a_tls_line(tmp_path):
    missing = TlsIdentity("router", *(str(tmp_path / n) for n in ("ca.pem", "r.pem", "r.key")))
    endpoint = free_tcp_endpoint()
    exc = _failure(mode="peer", listen=[endpoint], tls=missing)
    _is_short(exc)
    assert exc.kind == "tls"
    port = endpoint.rsplit(":", 1)[1]
    assert str(exc).startswith(f"tls/127.0.0.1:{port}: TLS: cannot read the private key file")


def test_unknown_text_loses_only_its_rust_source_locations():
    text = "Something odd [x at /r/.cargo/zenoh/src/a.rs:12.] at /r/.cargo/zenoh/src/b.rs:3."
    assert zenoh_error_kind(text) == "other"
    assert friendly_zenoh_error(text) == strip_rust_locations(text) == "Something odd x"


def test_the_caller_names_the_endpoint_when_zenoh_does_not():
    text = "invalid port value at /r/zenoh-link-commons/src/lib.rs:62."
    assert friendly_zenoh_error(text, ["tcp/h:x"]).startswith("tcp/h:x: not a valid endpoint")


def _router(*argv: str) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "emberline", "router", *argv]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=60)


def test_the_router_says_a_port_in_use_in_one_line_and_verbose_adds_zenohs_text(taken_endpoint):
    plain = _router("--listen", taken_endpoint)
    assert plain.returncode == 2
    assert plain.stderr.splitlines() == [
        f"emberline router: error: {taken_endpoint}: the port is in use by another process "
        "(another router?)"
    ]
    verbose = _router("--listen", taken_endpoint, "--verbose")
    assert verbose.returncode == 2
    first, second = verbose.stderr.splitlines()
    assert first == plain.stderr.strip()
    assert (
        second.startswith("emberline router: zenoh said: ") and "Address already in use" in second
    )
