"""``python -m codec``: decode, encode, explain and stream frames, for a person at a ground station.

* ``decode HEX|FILE|-`` prints the message as JSON (``--key-file`` checks a signed frame);
* ``encode JSON|FILE|-`` prints the frame in hex (``--key-file`` signs it);
* ``explain HEX|FILE|-`` prints every field with its bit offset, width, raw and SI value;
* ``stream FILE|-`` decodes a capture, one JSON line per frame: ``--format hex`` (one frame in
  hex per line, ``#`` comments and blank lines skipped) or ``--format len16`` (binary, each
  frame after its big-endian 16-bit length). A bad frame is a JSON line with its error and
  where it was; the stream goes on; the exit status is 1 when any frame was bad.

A frame argument is hex (spaces and a ``0x`` prefix allowed), or a file holding hex or raw
bytes, or ``-`` for standard input. Bad input is one line on stderr naming what is wrong, and
exit status 2.
"""

from __future__ import annotations

import argparse
import json
import string
import sys
from pathlib import Path

__all__ = ["main"]

_PROG = "python -m codec"


class InputError(ValueError):
    """Bad input for the inspector (the text says what and where)."""


def _read_arg(arg: str) -> bytes:
    """The bytes ``arg`` names: ``-`` (stdin), an existing file, or the text itself."""
    if arg == "-":
        return sys.stdin.buffer.read()
    path = Path(arg)
    if len(arg) < 4096 and path.is_file():
        return path.read_bytes()
    return arg.encode()


def _frame_bytes(data: bytes, where: str) -> bytes:
    """Hex text (spaces, newlines and a 0x prefix allowed) → bytes; other data is raw bytes."""
    text = data.strip()
    if text.lower().startswith(b"0x"):
        text = text[2:]
    compact = b"".join(text.split())
    if compact and all(chr(c) in string.hexdigits for c in compact):
        if len(compact) % 2:
            raise InputError(f"{where}: {len(compact)} hex digits, an odd count")
        return bytes.fromhex(compact.decode())
    if data and all(chr(c) in string.printable for c in data):
        bad = next(i for i, c in enumerate(compact) if chr(c) not in string.hexdigits)
        raise InputError(f"{where}: not hex at character {bad} ({chr(compact[bad])!r})")
    return data


def _key(args):
    if not args.key_file:
        return None
    from codec.keys import KeyFileError, read_key_file

    try:
        secret = read_key_file(args.key_file)
    except KeyFileError as exc:
        raise InputError(f"--key-file {exc}") from None
    if args.key_id is None:
        return secret
    from codec.messages import AuthKey

    if not 0 <= args.key_id <= 255:
        raise InputError(f"--key-id {args.key_id}: want 0..255")
    return AuthKey(args.key_id, secret)


def _decode(args) -> int:
    from codec import decode
    from codec.jsonio import to_dict

    msg = decode(_frame_bytes(_read_arg(args.frame), "frame"), key=_key(args))
    print(json.dumps(to_dict(msg), indent=None if args.compact else 2))
    return 0


def _encode(args) -> int:
    from codec import encode
    from codec.jsonio import from_dict

    raw = _read_arg(args.message)
    try:
        obj = json.loads(raw)
    except json.JSONDecodeError as exc:
        raise InputError(f"message: not JSON at line {exc.lineno} column {exc.colno}") from None
    print(encode(from_dict(obj), key=_key(args)).hex())
    return 0


def _explain(args) -> int:
    from codec.explain import explain, format_rows

    frame = _frame_bytes(_read_arg(args.frame), "frame")
    msg, rows = explain(frame, key=_key(args))
    print(f"{type(msg).__name__}, {len(frame)} bytes ({len(frame) * 8} bits)")
    print(format_rows(rows))
    return 0


def _frames(data: bytes, fmt: str):
    """(where, frame bytes or an InputError) for every frame of a capture."""
    if fmt == "hex":
        for n, line in enumerate(data.decode(errors="replace").splitlines(), 1):
            text = line.split("#", 1)[0].strip()
            if not text:
                continue
            try:
                yield f"line {n}", _frame_bytes(text.encode(), f"line {n}")
            except InputError as exc:
                yield f"line {n}", exc
        return
    at = 0
    while at < len(data):
        if at + 2 > len(data):
            yield f"byte {at}", InputError(f"byte {at}: a length prefix cut short")
            return
        size = int.from_bytes(data[at : at + 2], "big")
        if at + 2 + size > len(data):
            yield f"byte {at}", InputError(f"byte {at}: frame of {size} bytes cut short")
            return
        yield f"byte {at}", data[at + 2 : at + 2 + size]
        at += 2 + size


def _stream(args) -> int:
    from codec import CodecError, decode
    from codec.jsonio import to_dict

    key = _key(args)
    bad = good = 0
    for where, frame in _frames(_read_arg(args.capture), args.format):
        if isinstance(frame, InputError):
            bad += 1
            print(json.dumps({"at": where, "error": str(frame)}))
            continue
        try:
            line = {"at": where, **to_dict(decode(frame, key=key))}
            good += 1
        except CodecError as exc:
            bad += 1
            line = {"at": where, "error": f"{type(exc).__name__}: {exc}", "hex": frame.hex()}
        print(json.dumps(line))
    print(f"{_PROG} stream: {good} frames decoded, {bad} bad", file=sys.stderr)
    return 1 if bad else 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=_PROG,
        description="Inspect Emberline codec frames: decode to JSON, encode JSON, explain every "
        "field with its bit offset, or decode a capture. A frame is hex text, a file of hex or "
        "raw bytes, or '-' for standard input.",
    )
    sub = p.add_subparsers(dest="command", metavar="COMMAND", required=True)

    def key_option(q):
        q.add_argument(
            "--key-file",
            metavar="PATH",
            help="the swarm secret (hex digits or raw bytes): a signed frame's tag is checked "
            "(decode, explain, stream) or a tag is added (encode)",
        )
        q.add_argument(
            "--key-id",
            type=int,
            metavar="N",
            help="the key id the secret goes by, 0..255 (default: derived from the secret, "
            "the first byte of SHA-256('emberline key id' + secret))",
        )

    q = sub.add_parser("decode", help="a frame as JSON", description="Print a frame as JSON.")
    q.add_argument("frame", help="hex, a file of hex or raw bytes, or - for stdin")
    q.add_argument("--compact", action="store_true", help="one line of JSON")
    key_option(q)
    q.set_defaults(func=_decode)
    q = sub.add_parser(
        "encode",
        help="JSON to a frame in hex",
        description="Encode a message given as JSON (what decode prints) and print it in hex.",
    )
    q.add_argument("message", help="JSON text, a file of it, or - for stdin")
    key_option(q)
    q.set_defaults(func=_encode)
    q = sub.add_parser(
        "explain",
        help="every field with its bit offset, width, raw and SI value",
        description="Decode a frame, then print every field in wire order: bit offset from the "
        "frame's first bit, width in bits, raw bits or bytes, and the value in SI units.",
    )
    q.add_argument("frame", help="hex, a file of hex or raw bytes, or - for stdin")
    key_option(q)
    q.set_defaults(func=_explain)
    q = sub.add_parser(
        "stream",
        help="decode a capture, one JSON line per frame",
        description="Decode every frame of a capture and print one JSON line per frame; a bad "
        "frame is a line with its error and where it was, and the stream goes on (exit 1 when "
        "any frame was bad).",
    )
    q.add_argument("capture", help="a capture file, or - for stdin")
    q.add_argument(
        "--format",
        choices=("hex", "len16"),
        default="hex",
        help="hex: one frame in hex per line (# comments, blank lines skipped); len16: binary, "
        "each frame after its big-endian 16-bit length (default: hex)",
    )
    key_option(q)
    q.set_defaults(func=_stream)
    return p


def main(argv=None) -> int:
    from codec.errors import CodecError
    from codec.jsonio import JsonMessageError

    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (InputError, JsonMessageError, CodecError) as exc:
        name = "" if isinstance(exc, InputError | JsonMessageError) else f"{type(exc).__name__}: "
        print(f"{_PROG} {args.command}: error: {name}{exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"{_PROG} {args.command}: error: {exc}", file=sys.stderr)
        return 2
