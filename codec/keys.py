"""The swarm secret's file format: what ``--key-file PATH`` holds.

A file holding only hexadecimal digits (an even number of them; whitespace around them and a
trailing newline are ignored) is the hex spelling of the secret, e.g. ``openssl rand -hex 16 >
swarm.key``; any other file is the secret itself, byte for byte. The secret is what
``codec.encode(..., key=)`` and ``codec.decode(..., key=)`` take.
"""

from __future__ import annotations

import string
from pathlib import Path

__all__ = ["KeyFileError", "parse_key", "read_key_file"]


class KeyFileError(ValueError):
    """A key file that cannot be read or holds no secret (the message names the file)."""


def parse_key(data: bytes) -> bytes:
    """The secret spelled by ``data``: hex digits (even count, whitespace around them ignored)
    are decoded; anything else is the secret as is. ValueError when it is empty."""
    text = data.strip()
    if not text:
        raise ValueError("the key is empty")
    if len(text) % 2 == 0 and all(chr(c) in string.hexdigits for c in text):
        return bytes.fromhex(text.decode())
    return bytes(data)


def read_key_file(path: str | Path) -> bytes:
    """The secret in the file at ``path`` (see the module doc); KeyFileError names the file."""
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise KeyFileError(f"{path}: cannot read it ({exc.strerror or exc})") from None
    try:
        return parse_key(data)
    except ValueError as exc:
        raise KeyFileError(f"{path}: {exc}") from None
