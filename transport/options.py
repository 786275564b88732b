"""Command-line options every networked command shares (``swarm``, ``agent``, ``router``,
``ground``, ``trials``): endpoints, the key file, durations, files to write.

Each helper checks its value before anything starts and raises :class:`OptionError` with a
message that names the option; a command prints it as one line and exits 2 (:func:`error`),
as it does for what argparse refuses (``emberline.cli``). A Zenoh failure is one short line
too, with Zenoh's full text under ``--verbose`` (:func:`zenoh_failure`).
Registration stays cheap: nothing here imports Zenoh.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Iterable
from pathlib import Path

__all__ = [
    "OptionError",
    "add_key_file_option",
    "add_tls_option",
    "add_verbose_option",
    "check_endpoints",
    "check_out_file",
    "error",
    "key_from_args",
    "positive",
    "tls_from_args",
    "zenoh_failure",
]


class OptionError(ValueError):
    """A command-line value that cannot be used (the message names the option)."""


def error(command: str, message: str, *, see_help: bool = True) -> int:
    """Print ``emberline COMMAND: error: MESSAGE (see emberline COMMAND --help)`` on stderr as
    one line (without the pointer when ``see_help`` is false: a failure, not bad input); the
    exit status of an error, 2."""
    pointer = f" (see emberline {command} --help)" if see_help else ""
    print(f"emberline {command}: error: {message}{pointer}", file=sys.stderr)
    return 2


def add_verbose_option(p: argparse.ArgumentParser) -> None:
    """``--verbose``: a Zenoh failure prints Zenoh's full text under its one-line summary."""
    p.add_argument(
        "--verbose",
        action="store_true",
        help="on a Zenoh failure, print Zenoh's full error text (with its source locations) "
        "under the one-line summary",
    )


def zenoh_failure(command: str, exc: Exception, args: argparse.Namespace) -> int:
    """Print a ``ZenohBusError`` as one error line, and with ``--verbose`` Zenoh's own text on
    the next; the exit status, 2."""
    code = error(command, str(exc), see_help=False)
    detail = getattr(exc, "detail", None)
    if getattr(args, "verbose", False) and detail:
        print(f"emberline {command}: zenoh said: {detail}", file=sys.stderr)
    return code


def positive(text: str) -> float:
    """An argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text!r}")
    return value


#: Protocols whose address is HOST:PORT (a client's Zenoh only says it cannot connect).
_IP_PROTOCOLS = ("tcp", "udp", "tls", "quic")


def check_endpoints(option: str, endpoints: Iterable[str]) -> None:
    """Zenoh endpoints are ``<protocol>/<address>``, ``HOST:PORT`` for IP protocols; refuse
    anything else before Zenoh does (a client session would only say it cannot connect)."""
    for endpoint in endpoints:
        proto, _, address = endpoint.partition("/")
        if not proto or not address:
            raise OptionError(
                f"{option} {endpoint!r}: not a Zenoh endpoint "
                "(want <protocol>/<address>, e.g. tcp/127.0.0.1:7447)"
            )
        port = address.split("#", 1)[0].rpartition(":")[2]
        if proto in _IP_PROTOCOLS and not (port.isdigit() and int(port) <= 65535):
            raise OptionError(
                f"{option} {endpoint!r}: the port must be a number 0..65535 "
                f"(want {proto}/HOST:PORT, e.g. {proto}/127.0.0.1:7447)"
            )


def add_key_file_option(p: argparse.ArgumentParser) -> None:
    """``--key-file PATH``: the swarm secret (``codec.keys`` says what the file holds)."""
    p.add_argument(
        "--key-file",
        default=None,
        metavar="PATH",
        help="authenticate every frame with the secret in PATH (hex digits, or raw bytes); "
        "frames failing it count as malformed (default: no authentication)",
    )


def key_from_args(args: argparse.Namespace) -> bytes | None:
    """The secret of ``--key`` / ``--key-file`` (None without either)."""
    from codec.keys import KeyFileError, parse_key, read_key_file

    text = getattr(args, "key", None)
    path = getattr(args, "key_file", None)
    if text is not None and path is not None:
        raise OptionError("give --key or --key-file, not both")
    if text is not None:
        try:
            return parse_key(text.encode())
        except ValueError as exc:
            raise OptionError(f"--key: {exc}") from None
    if path is None and getattr(args, "tls", None) is not None:
        # a secure team signs every frame: the key directory's secret
        secret = Path(args.tls) / "swarm.key"
        if not secret.is_file():
            raise OptionError(f"--tls {args.tls}: swarm.key is missing (emberline keys init DIR)")
        try:
            return read_key_file(secret)
        except KeyFileError as exc:
            raise OptionError(f"--tls {exc}") from None
    if path is None:
        return None
    try:
        return read_key_file(path)
    except KeyFileError as exc:
        raise OptionError(f"--key-file {exc}") from None


def add_tls_option(p: argparse.ArgumentParser) -> None:
    """``--tls DIR``: mutual TLS with the certificates of a key directory."""
    p.add_argument(
        "--tls",
        default=None,
        metavar="DIR",
        help="mutual TLS on every Zenoh link with the certificates in DIR (made by 'emberline "
        "keys init DIR'): only holders of a swarm certificate can connect, and the router "
        "enforces who may publish what; implies signed frames with DIR/swarm.key unless "
        "--key-file names another secret",
    )


def tls_from_args(args: argparse.Namespace, name: str):
    """``(TlsIdentity, manifest)`` of ``--tls DIR`` for identity ``name``; ``(None, None)``
    without ``--tls``."""
    from transport.pki import KeysError, read_manifest
    from transport.tls import identity

    directory = getattr(args, "tls", None)
    if directory is None:
        return None, None
    try:
        manifest = read_manifest(directory)
        return identity(directory, name), manifest
    except KeysError as exc:
        raise OptionError(str(exc) if str(exc).startswith("--tls") else f"--tls {exc}") from None


def tls_swarm(args: argparse.Namespace, manifest: dict | None, default: str) -> str:
    """The swarm name with ``--tls``: the key directory's, unless ``--swarm`` says the same."""
    given = getattr(args, "swarm", None)
    if manifest is None:
        return given or default
    if given not in (None, default, manifest["swarm"]):
        raise OptionError(
            f"--swarm {given!r}: the keys in --tls {args.tls} are for swarm {manifest['swarm']!r}"
        )
    return manifest["swarm"]


def check_out_file(option: str, path: str) -> None:
    """A file a command will (re)write: its directory must exist and be writable."""
    out = Path(path)
    if out.is_dir():
        raise OptionError(f"{option} {path}: is a directory; give a file path")
    parent = out.parent
    if not parent.is_dir():
        raise OptionError(f"{option} {path}: the directory {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OptionError(f"{option} {path}: the directory {parent} is not writable")
