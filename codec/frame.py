"""Framing: ``encode``, ``decode`` and ``encoded_size``; the CRC and the authentication tag.

A frame is ``body [key_id tag] crc``: the body is laid out by `codec.layout`, the optional
trailer is a key id byte and the first 48 bits of HMAC-SHA256(secret, body + key_id), and the
CRC-16/CCITT-FALSE of everything before it closes the frame. ``decode`` checks the length and
the CRC on the raw bytes first, then version, type, flags and the tag, and only then parses.
"""

from __future__ import annotations

import binascii
import hashlib
import hmac
from collections.abc import Iterable
from functools import lru_cache

from construct import ConstructError, TerminatedError

from codec.adapters import quantize
from codec.bits import polylines_bit_count
from codec.errors import AuthError, DecodeError, EncodeError
from codec.extension import build_extension, parse_extension
from codec.fast import decode_body_fast, encode_body_fast
from codec.grid import MAX_POLYLINES, anchor_cell, to_grid
from codec.layout import (
    FLAG_AUTH,
    FLAG_EXTENSION,
    FLAGS_KNOWN,
    GUIDANCE_V2,
    HEADER_BYTES,
    STATE_V2,
    TYPE_GUIDANCE,
    TYPE_STATE,
    VERSION,
)
from codec.messages import AuthKey, Guidance, Pose, State

__all__ = [
    "CRC_BYTES",
    "GUIDANCE_FIXED_BYTES",
    "MAX_FRAME_BYTES",
    "STATE_BYTES",
    "TAG_BYTES",
    "Key",
    "crc16",
    "decode",
    "decode_construct",
    "encode",
    "encode_construct",
    "encoded_size",
    "key_id_of",
]

#: Largest frame the codec builds or accepts: one UDP datagram on a 1500-byte MTU, and well
#: inside the length up to which CRC-16/CCITT-FALSE keeps Hamming distance 4 (SPEC.md).
MAX_FRAME_BYTES = 1400
CRC_BYTES = 2
TAG_BYTES = 6
AUTH_BYTES = 1 + TAG_BYTES
#: A Guidance without polyline bits: header, gsd, eps, pose, v, count, CRC.
GUIDANCE_FIXED_BYTES = HEADER_BYTES + 2 + 2 + 11 + 2 + 1 + CRC_BYTES
#: A State frame (fixed size).
STATE_BYTES = HEADER_BYTES + 1 + 1 + 11 + 6 + 1 + 1 + 2 + CRC_BYTES
_MIN_FRAME_BYTES = HEADER_BYTES + CRC_BYTES

#: What ``key=`` accepts: an AuthKey, or the secret alone (its key id is then derived).
Key = AuthKey | bytes | str


def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no xor-out)."""
    return binascii.crc_hqx(data, 0xFFFF)


@lru_cache(maxsize=64)
def key_id_of(secret: bytes) -> int:
    """The key id used for a bare secret: the first byte of SHA-256("emberline key id" + secret)."""
    return hashlib.sha256(b"emberline key id" + secret).digest()[0]


def _as_key(key: object) -> AuthKey:
    if isinstance(key, AuthKey):
        if not (isinstance(key.key_id, int) and 0 <= key.key_id <= 255):
            raise TypeError(f"AuthKey.key_id must be an int 0..255, got {key.key_id!r}")
        if not isinstance(key.secret, bytes | bytearray) or not key.secret:
            raise TypeError("AuthKey.secret must be non-empty bytes")
        return AuthKey(key.key_id, bytes(key.secret))
    if isinstance(key, str):
        key = key.encode()
    if isinstance(key, bytes | bytearray | memoryview) and len(key):
        secret = bytes(key)
        return AuthKey(key_id_of(secret), secret)
    raise TypeError(f"key must be a codec.AuthKey or non-empty bytes or str, got {key!r}")


def _key_table(key: object) -> dict[int, bytes]:
    """Key id -> secret, from one key or an iterable of keys (key rotation)."""
    if isinstance(key, AuthKey | bytes | bytearray | memoryview | str):
        keys: Iterable[object] = (key,)
    elif isinstance(key, Iterable):
        keys = key
    else:
        raise TypeError(f"key must be a codec.AuthKey, bytes, str or a list of them: {key!r}")
    return {k.key_id: k.secret for k in map(_as_key, keys)}


def _tag(secret: bytes, signed_part: bytes) -> bytes:
    return hmac.digest(secret, signed_part, "sha256")[:TAG_BYTES]


def _pose_fields(pose: object) -> dict[str, object]:
    if not isinstance(pose, Pose):
        raise EncodeError("pose", f"must be a codec.Pose, got {type(pose).__name__}")
    return {"x_m": pose.x_m, "y_m": pose.y_m, "z_m": pose.z_m, "yaw_rad": pose.yaw_rad}


def _pose_cm(pose: object) -> tuple[int, int]:
    """The pose's transmitted east and north positions, in 1 cm integers."""
    fields = _pose_fields(pose)
    lim = (1 << 23) - 1
    x_cm = quantize(fields["x_m"], "pose.x_m", 100, -lim - 1, lim, "m")
    y_cm = quantize(fields["y_m"], "pose.y_m", 100, -lim - 1, lim, "m")
    return x_cm, y_cm


def _fields(msg: object):
    """The construct layout and its input dict for a message."""
    if isinstance(msg, Guidance):
        if not isinstance(msg.polylines, tuple | list):
            raise EncodeError("polylines", "must be a tuple of codec.Polyline")
        if len(msg.polylines) > MAX_POLYLINES:
            n = len(msg.polylines)
            raise EncodeError("polylines", f"has {n} polylines; allowed 0..{MAX_POLYLINES}")
        x_cm, y_cm = _pose_cm(msg.pose)
        extension = build_extension(msg.footprint, msg.polylines, x_cm, y_cm, msg.confidence)
        return GUIDANCE_V2, {
            "sender": msg.sender,
            "seq": msg.seq,
            "ts_ms": msg.ts_ms,
            "term": msg.term,
            "gsd_m": msg.gsd_m,
            "eps_m": msg.eps_m,
            "pose": _pose_fields(msg.pose),
            "v_mps": msg.v_mps,
            "polylines": msg.polylines,
            "extension": extension,
        }
    if isinstance(msg, State):
        return STATE_V2, {
            "sender": msg.sender,
            "seq": msg.seq,
            "ts_ms": msg.ts_ms,
            "term": msg.term,
            "leader": msg.leader,
            "status": (msg.role, msg.mode, msg.gnss),
            "pose": _pose_fields(msg.pose),
            "vx_mps": msg.vx_mps,
            "vy_mps": msg.vy_mps,
            "vz_mps": msg.vz_mps,
            "health": msg.health,
            "battery_frac": msg.battery_frac,
            "pos_sigma_m": msg.pos_sigma_m,
            "extension": None,
        }
    raise EncodeError("message", f"must be a codec.Guidance or codec.State, got {msg!r}")


def encode(msg: Guidance | State, *, key: Key | None = None) -> bytes:
    """The frame for ``msg``, signed when ``key`` is given.

    The body comes from the fast path (`codec.fast`) when it certifies the message, else from
    the construct layout (`codec.layout`, the reference); both give the same bytes and raise
    the same errors (`encode_construct` is the construct path alone).

    Raises
    ------
    EncodeError
        A field is of the wrong type, NaN or out of range (the message names it and its
        range), or the frame would exceed `MAX_FRAME_BYTES`.
    TypeError
        ``key`` is not a key.
    """
    auth = None if key is None else _as_key(key)
    body = encode_body_fast(msg, auth is not None)
    return _close(_construct_body(msg, auth) if body is None else body, auth)


def encode_construct(msg: Guidance | State, *, key: Key | None = None) -> bytes:
    """`encode` through the construct layout only: the reference the fast path mirrors."""
    auth = None if key is None else _as_key(key)
    return _close(_construct_body(msg, auth), auth)


def _construct_body(msg: object, auth: AuthKey | None) -> bytes:
    layout, fields = _fields(msg)
    fields["flags"] = (FLAG_AUTH if auth else 0) | (FLAG_EXTENSION if fields["extension"] else 0)
    try:
        return layout.build(fields)
    except ConstructError as exc:  # not expected: the adapters check every field first
        raise EncodeError("message", str(exc)) from exc


def _close(body: bytes, auth: AuthKey | None) -> bytes:
    """The frame from its body: key id and tag when signed, the size cap, then the CRC."""
    if auth is not None:
        body += bytes((auth.key_id,))
        body += _tag(auth.secret, body)
    size = len(body) + CRC_BYTES
    if size > MAX_FRAME_BYTES:
        raise EncodeError(
            "message", f"{size} bytes exceeds the {MAX_FRAME_BYTES}-byte cap; send fewer vertices"
        )
    return body + crc16(body).to_bytes(CRC_BYTES, "big")


def encoded_size(msg: Guidance | State, *, key: Key | None = None) -> int:
    """``len(encode(msg, key=key))`` without building the bytes (sizes above the cap included).

    Cheap enough to call in a loop that raises eps_m until a Guidance fits a byte budget: it
    quantizes the polylines and sums the bit widths, but writes no bits. It validates the
    message type, gsd_m, the pose position and the polylines; other fields only at `encode`.
    """
    extra = 0 if key is None else AUTH_BYTES
    if isinstance(msg, State):
        return STATE_BYTES + extra
    if not isinstance(msg, Guidance):
        raise EncodeError("message", f"must be a codec.Guidance or codec.State, got {msg!r}")
    gsd_m = quantize(msg.gsd_m, "gsd_m", 1000, 1, 0xFFFF, "m") / 1000
    x_cm, y_cm = _pose_cm(msg.pose)
    cells = to_grid(msg.polylines, gsd_m)
    bits = polylines_bit_count(
        cells, anchor_cell(x_cm / 100, gsd_m), anchor_cell(y_cm / 100, gsd_m)
    )
    extension = build_extension(msg.footprint, msg.polylines, x_cm, y_cm, msg.confidence)
    extra += 0 if extension is None else 1 + len(extension)
    return GUIDANCE_FIXED_BYTES + (bits + 7) // 8 + extra


def _pose(p) -> Pose:
    return Pose(p["x_m"], p["y_m"], p["z_m"], p["yaw_rad"])


def _guidance(c) -> Guidance:
    # Item access: construct's Container attribute lookup is several times slower.
    pose = _pose(c["pose"])
    footprint, polylines, confidence = (), c["polylines"], None
    if c["extension"]:
        x_cm, y_cm = round(pose.x_m * 100), round(pose.y_m * 100)
        footprint, polylines, confidence = parse_extension(c["extension"], polylines, x_cm, y_cm)
    return Guidance(
        c["sender"],
        c["seq"],
        c["ts_ms"],
        c["term"],
        c["gsd_m"],
        c["eps_m"],
        pose,
        c["v_mps"],
        polylines,
        footprint,
        confidence,
    )


def _state(c) -> State:
    role, mode, gnss = c["status"]
    return State(
        c["sender"],
        c["seq"],
        c["ts_ms"],
        c["term"],
        c["leader"],
        role,
        mode,
        _pose(c["pose"]),
        c["vx_mps"],
        c["vy_mps"],
        c["vz_mps"],
        c["health"],
        gnss,
        c["battery_frac"],
        c["pos_sigma_m"],
    )


#: type -> (layout, converter, shortest body): construct's compiled parsers do not all notice
#: a short read, so the fixed part's length is checked before parsing.
_LAYOUTS = {
    TYPE_GUIDANCE: (GUIDANCE_V2, _guidance, GUIDANCE_FIXED_BYTES - CRC_BYTES),
    TYPE_STATE: (STATE_V2, _state, STATE_BYTES - CRC_BYTES),
}


def decode(data: bytes, *, key: Key | Iterable[Key] | None = None) -> Guidance | State:
    """The message in ``data``.

    With ``key`` (one key or several, for rotation) the frame must carry a valid tag from one
    of them. Without ``key`` a signed frame is accepted unverified.

    The frame checks (length, CRC, version, type, flags, tag) are shared; the body is parsed
    by the fast path (`codec.fast`) when it certifies it, else by the construct layout, which
    gives the same message or raises the same error (`decode_construct`: construct only).

    Raises
    ------
    DecodeError
        For any byte string that is not a valid frame, and for nothing else.
    TypeError
        ``key`` is not a key (a programming error, checked before ``data`` is looked at).
    """
    return _decode_with(data, key, fast=True)


def decode_construct(data: bytes, *, key: Key | Iterable[Key] | None = None) -> Guidance | State:
    """`decode` through the construct layout only: the reference the fast path mirrors."""
    return _decode_with(data, key, fast=False)


def _decode_with(data: object, key: object, fast: bool) -> Guidance | State:
    keys = None if key is None else _key_table(key)
    try:
        body, message_type = _checked_body(data, keys)
        if fast:
            msg = decode_body_fast(body, message_type)
            if msg is not None:
                return msg
        layout, convert, _ = _LAYOUTS[message_type]
        return convert(layout.parse(body))
    except DecodeError:
        raise
    except TerminatedError:
        raise DecodeError("trailing bytes after the body") from None
    except ConstructError as exc:
        raise DecodeError(f"malformed body: {exc}") from None
    except Exception as exc:  # the contract: nothing but DecodeError, whatever the bytes
        raise DecodeError(f"malformed frame ({type(exc).__name__}: {exc})") from None


def _checked_body(data: object, keys: dict[int, bytes] | None) -> tuple[bytes, int]:
    """The body of a frame that passes the raw-byte checks, and its message type."""
    if not isinstance(data, bytes | bytearray | memoryview):
        raise DecodeError(f"expected bytes, got {type(data).__name__}")
    data = bytes(data)
    n = len(data)
    if n < _MIN_FRAME_BYTES:
        raise DecodeError(f"{n} bytes is shorter than the {_MIN_FRAME_BYTES}-byte minimum")
    if n > MAX_FRAME_BYTES:
        raise DecodeError(f"{n} bytes is over the {MAX_FRAME_BYTES}-byte cap")
    end = n - CRC_BYTES
    if crc16(data[:end]) != int.from_bytes(data[end:], "big"):
        raise DecodeError("CRC mismatch")
    version, message_type = data[0] >> 4, data[0] & 0x0F
    if version != VERSION:
        raise DecodeError(f"unknown version {version} (this decoder reads {VERSION})")
    entry = _LAYOUTS.get(message_type)
    if entry is None:
        raise DecodeError(f"unknown message type {message_type}")
    flags = data[1]
    if flags & ~FLAGS_KNOWN:
        raise DecodeError(f"reserved flag bits set: {flags:#04x}")
    if flags & FLAG_AUTH:
        end -= AUTH_BYTES
        if end < HEADER_BYTES:
            raise DecodeError("frame too short for its auth trailer")
        if keys is not None:
            key_id = data[end]
            secret = keys.get(key_id)
            if secret is None:
                raise AuthError("bad_tag", f"signed with key id {key_id}, which is not ours")
            tag = data[end + 1 : end + AUTH_BYTES]
            if not hmac.compare_digest(tag, _tag(secret, data[: end + 1])):
                raise AuthError("bad_tag", "authentication tag mismatch")
    elif keys is not None:
        raise AuthError("unsigned", "message is not signed")
    shortest = entry[2]
    if end < shortest:
        raise DecodeError(f"body of {end} bytes is shorter than the {shortest}-byte minimum")
    return data[:end], message_type
