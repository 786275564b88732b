"""Command-line options every networked command shares (``swarm``, ``agent``, ``router``,
``ground``, ``trials``): endpoints, the key file, durations, files to write.

Each helper checks its value before anything starts and raises :class:`OptionError` with a
message that names the option; a command prints it as one line and exits 2 (:func:`error`).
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
    "check_endpoints",
    "check_out_file",
    "error",
    "key_from_args",
    "positive",
]


class OptionError(ValueError):
    """A command-line value that cannot be used (the message names the option)."""


def error(command: str, message: str) -> int:
    """Print ``emberline COMMAND: error: MESSAGE`` on stderr; the exit status of bad input."""
    print(f"emberline {command}: error: {message}", file=sys.stderr)
    return 2


def positive(text: str) -> float:
    """An argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text!r}")
    return value


def check_endpoints(option: str, endpoints: Iterable[str]) -> None:
    """Zenoh endpoints are ``<protocol>/<address>``; refuse anything else before Zenoh does."""
    for endpoint in endpoints:
        proto, _, address = endpoint.partition("/")
        if not proto or not address:
            raise OptionError(
                f"{option} {endpoint!r}: not a Zenoh endpoint "
                "(want <protocol>/<address>, e.g. tcp/127.0.0.1:7447)"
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
    if path is None:
        return None
    try:
        return read_key_file(path)
    except KeyFileError as exc:
        raise OptionError(f"--key-file {exc}") from None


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
