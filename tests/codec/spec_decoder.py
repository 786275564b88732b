"""An independent, minimal decoder of the Emberline wire format, version 2.

Written from ``codec/SPEC.md`` alone, standard library only, and deliberately without
importing or reading the ``codec`` package: ``tests/codec/test_spec_decoder.py`` checks that it
agrees with ``codec.decode``, which shows the specification is enough to build a receiver.

``decode(data, key=None)`` returns plain dicts, tuples and numbers in SI units, or raises
``SpecDecodeError`` for every frame SPEC.md says must be rejected.

Places where SPEC.md left (or, in an earlier revision, had left) a choice to the reader:

1. Input type (still open): "non-bytes input" is rejected; ``bytearray`` and ``memoryview``
   are taken as bytes-like and accepted (``GUESS 1`` below).
2. BORDER runs (still open): runs "do not overlap", so adjacent runs
   (``first == previous first + previous count``) are accepted.
3. The closed flag of a 1- or 2-vertex polyline (still open): accepted, such a polyline simply
   has K - 1 segments.

Keys: a key here is a secret (``bytes``, or ``str`` taken as UTF-8) or a ``(key_id, secret)``
pair, or a list of them; the later of two keys with one id wins (as SPEC.md says).

Guessed first and since settled by SPEC.md (the code follows the settled text): an int24 pose
of -8 388 608 is accepted; the vertex limit is symmetric, |c| <= C (first guessed as the exact
cell of -83 886.07 m, which differs for gsd_mm 4, 20, 188 and 940); a vertex is the double
product ``c * (gsd_mm / 1000)``; varlen B = 0 is rejected; a TLV running past L is rejected
even for an unknown type; L = 0 is accepted; a State's block is skipped unparsed (first guessed
as parsed with every type unknown); a BORDER run count or run of 0 is rejected; the Rice
parameters are not checked against the encoder's choice.
"""

from __future__ import annotations

import binascii
import hashlib
import hmac
import math

__all__ = ["SpecDecodeError", "crc16", "decode", "key_id_of"]

MAX_FRAME = 1400
MIN_FRAME = 13
VERSION = 2
GUIDANCE = 1
STATE = 2
HEADER = 11
GUIDANCE_FIXED = 29 - HEADER  # body bytes before the polyline stream
STATE_BODY = 34 - HEADER
AUTH_BYTES = 7
TAG_BYTES = 6
COORD_LIMIT_MM = 83_886_070  # ±83 886.07 m
YAW_STEP = math.pi / 32768  # the double pi scaled by 2^-15
ROLES = {0: "FOLLOWER", 1: "LEADER", 2: "CANDIDATE"}
MODES = {0: "NOMINAL", 1: "DEGRADED", 2: "HANDOVER", 3: "AVOID", 4: "SAFE_HOLD"}
GNSS = {0: "NOMINAL", 1: "DEGRADED", 2: "LOST"}
TLV_FOOTPRINT = 1
TLV_BORDER = 2
TLV_CONFIDENCE = 3


class SpecDecodeError(ValueError):
    """A byte string SPEC.md says a decoder must reject."""


def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, no final XOR."""
    return binascii.crc_hqx(data, 0xFFFF)


def key_id_of(secret: bytes | str) -> int:
    """The key id of a bare secret: the first byte of SHA-256("emberline key id" + secret)."""
    return hashlib.sha256(b"emberline key id" + _secret_bytes(secret)).digest()[0]


def _secret_bytes(secret: bytes | str) -> bytes:
    return secret.encode("utf-8") if isinstance(secret, str) else bytes(secret)


def _keys(key: object) -> list[tuple[int, bytes]]:
    """Normalise a key, a (key_id, secret) pair or a list of either to (key_id, secret) pairs."""
    if isinstance(key, bytes | bytearray | str):
        return [(key_id_of(key), _secret_bytes(key))]
    if isinstance(key, tuple) and len(key) == 2 and isinstance(key[0], int):
        return [(key[0], _secret_bytes(key[1]))]
    if isinstance(key, list | tuple):
        return [pair for k in key for pair in _keys(k)]
    raise TypeError(f"unsupported key: {key!r}")


def _int(data: bytes, start: int, size: int, *, signed: bool = False) -> int:
    return int.from_bytes(data[start : start + size], "big", signed=signed)


# --- bit stream -------------------------------------------------------------------------------


class _Bits:
    """MSB-first reader over a byte string; running out is a truncated stream."""

    def __init__(self, data: bytes) -> None:
        self.value = int.from_bytes(data, "big")
        self.size = 8 * len(data)
        self.pos = 0

    def read(self, n: int) -> int:
        if n == 0:
            return 0
        if self.pos + n > self.size:
            raise SpecDecodeError("truncated polyline stream")
        self.pos += n
        return (self.value >> (self.size - self.pos)) & ((1 << n) - 1)

    def varlen(self) -> int:
        b = self.read(5)
        if b == 0:  # z + 1 >= 1 always has a leading one
            raise SpecDecodeError("varlen with B = 0")
        return ((1 << (b - 1)) | self.read(b - 1)) - 1

    def rice(self, k: int) -> int:
        q = 0
        while q < 16 and self.read(1):
            q += 1
        if q == 16:
            z = self.varlen()
            if z >> k < 16:
                raise SpecDecodeError("non-canonical escape")
            return z
        return (q << k) | self.read(k)


def _unzigzag(z: int) -> int:
    return z >> 1 if z % 2 == 0 else -((z + 1) >> 1)


# --- fields -----------------------------------------------------------------------------------


def _pose(data: bytes, at: int) -> tuple[dict, dict]:
    x_cm = _int(data, at, 3, signed=True)
    y_cm = _int(data, at + 3, 3, signed=True)
    z_cm = _int(data, at + 6, 3, signed=True)
    yaw = _int(data, at + 9, 2, signed=True)
    raw = {"x_cm": x_cm, "y_cm": y_cm, "z_cm": z_cm, "yaw": yaw}
    pose = {
        "x_m": x_cm / 100,
        "y_m": y_cm / 100,
        "z_m": z_cm / 100,
        "yaw_rad": yaw * YAW_STEP,
    }
    return pose, raw


def _cell_limit(gsd_mm: int) -> int:
    """C = (2 * 83 886 070 + gsd_mm) div (2 * gsd_mm): a cell is accepted when |c| <= C."""
    return (2 * COORD_LIMIT_MM + gsd_mm) // (2 * gsd_mm)


def _polylines(stream: bytes, count: int, gsd_mm: int, x_cm: int, y_cm: int) -> tuple:
    """The polyline bit stream; returns (polylines, bytes consumed)."""
    bits = _Bits(stream)
    ax = (x_cm * 10) // gsd_mm
    ay = (y_cm * 10) // gsd_mm
    limit = _cell_limit(gsd_mm)
    g = gsd_mm / 1000  # the double of the transmitted gsd_m; a vertex is c * g

    def check(c: int) -> int:
        if abs(c) > limit:
            raise SpecDecodeError("vertex outside the range")
        return c

    out = []
    for _ in range(count):
        closed = bool(bits.read(1))
        k = bits.read(10) + 1
        x = check(ax + _unzigzag(bits.varlen()))
        y = check(ay + _unzigzag(bits.varlen()))
        cells = [(x, y)]
        rice = None
        if k > 1:
            kx, ky = bits.read(4), bits.read(4)
            rice = (kx, ky)
            dx = dy = 0
            for i in range(1, k):
                rx = _unzigzag(bits.rice(kx))
                ry = _unzigzag(bits.rice(ky))
                if i == 1:
                    dx, dy = rx, ry
                else:
                    dx, dy = rx + (3 * dx) // 4, ry + (3 * dy) // 4
                x, y = check(x + dx), check(y + dy)
                cells.append((x, y))
        out.append(
            {
                "closed": closed,
                "cells": tuple(cells),
                "points": tuple((cx * g, cy * g) for cx, cy in cells),
                "rice": rice,
            }
        )
    pad = -bits.pos % 8
    if bits.read(pad):
        raise SpecDecodeError("non-zero padding")
    return tuple(out), bits.pos // 8


def _segments(poly: dict) -> int:
    n = len(poly["cells"])
    return n if poly["closed"] and n >= 3 else n - 1


def _tlvs(block: bytes) -> list[tuple[int, bytes]]:
    out = []
    pos = 0
    while pos < len(block):
        if pos + 2 > len(block):
            raise SpecDecodeError("TLV header runs past the extension block")
        t, n = block[pos], block[pos + 1]
        if pos + 2 + n > len(block):
            raise SpecDecodeError("TLV value runs past the extension block")
        out.append((t, block[pos + 2 : pos + 2 + n]))
        pos += 2 + n
    return out


def _extension(block: bytes, guidance: dict, raw_pose: dict) -> dict:
    ext: dict = {"footprint": (), "border": {}, "confidence": None, "unknown": []}
    seen: set[int] = set()
    for t, value in _tlvs(block):
        if t not in (TLV_FOOTPRINT, TLV_BORDER, TLV_CONFIDENCE):
            ext["unknown"].append((t, value))
            continue
        if t in seen:
            raise SpecDecodeError(f"TLV type {t} twice in a block")
        seen.add(t)
        if t == TLV_FOOTPRINT:
            ext["footprint"] = _footprint(value, raw_pose)
        elif t == TLV_BORDER:
            ext["border"] = _border(value, guidance["polylines"])
        else:
            if len(value) != 1:
                raise SpecDecodeError("CONFIDENCE length is not 1")
            ext["confidence"] = value[0] / 255
    ext["unknown"] = tuple(ext["unknown"])
    return ext


def _footprint(value: bytes, raw_pose: dict) -> tuple:
    if not value:
        raise SpecDecodeError("empty FOOTPRINT")
    n = value[0]
    if not 3 <= n <= 8:
        raise SpecDecodeError("FOOTPRINT corner count outside 3..8")
    if len(value) != 1 + 4 * n:
        raise SpecDecodeError("FOOTPRINT length does not match")
    corners = []
    for i in range(n):
        dx = _int(value, 1 + 4 * i, 2, signed=True)
        dy = _int(value, 3 + 4 * i, 2, signed=True)
        corners.append(((raw_pose["x_cm"] + 10 * dx) / 100, (raw_pose["y_cm"] + 10 * dy) / 100))
    return tuple(corners)


def _border(value: bytes, polylines: tuple) -> dict:
    border: dict[int, tuple[tuple[int, int], ...]] = {}
    pos = 0
    last = -1
    while pos < len(value):
        if pos + 2 > len(value):
            raise SpecDecodeError("BORDER length does not match")
        index, r = value[pos], value[pos + 1]
        pos += 2
        if index >= len(polylines):
            raise SpecDecodeError("BORDER polyline index not in the message")
        if index <= last:
            raise SpecDecodeError("BORDER polyline index repeated or out of order")
        last = index
        if r < 1:
            raise SpecDecodeError("BORDER run count 0")
        if pos + 4 * r > len(value):
            raise SpecDecodeError("BORDER length does not match")
        n_seg = _segments(polylines[index])
        runs = []
        end = 0
        for j in range(r):
            first = _int(value, pos + 4 * j, 2)
            count = _int(value, pos + 4 * j + 2, 2)
            if count < 1:
                raise SpecDecodeError("BORDER run of no segments")
            if first < end:
                raise SpecDecodeError("BORDER run out of order or overlapping")
            if first + count > n_seg:
                raise SpecDecodeError("BORDER run beyond the polyline's segments")
            end = first + count
            runs.append((first, count))
        pos += 4 * r
        border[index] = tuple(runs)
    return border


# --- frame ------------------------------------------------------------------------------------


def decode(data: object, key: object = None) -> dict:
    """Decode one frame to plain data, or raise SpecDecodeError."""
    if not isinstance(data, bytes | bytearray | memoryview):  # GUESS 1
        raise SpecDecodeError("not bytes")
    data = bytes(data)
    if not MIN_FRAME <= len(data) <= MAX_FRAME:
        raise SpecDecodeError(f"length {len(data)} outside {MIN_FRAME}..{MAX_FRAME}")
    crc = _int(data, len(data) - 2, 2)
    if crc16(data[:-2]) != crc:
        raise SpecDecodeError("CRC mismatch")
    version, msg_type = data[0] >> 4, data[0] & 0x0F
    if version != VERSION:
        raise SpecDecodeError(f"unknown version {version}")
    if msg_type not in (GUIDANCE, STATE):
        raise SpecDecodeError(f"unknown type {msg_type}")
    flags = data[1]
    if flags & 0xFC:
        raise SpecDecodeError("reserved flag bits set")
    signed, has_ext = bool(flags & 1), bool(flags & 2)
    sender = data[2]
    if sender == 255:
        raise SpecDecodeError("sender 255")
    header = {
        "version": version,
        "type": msg_type,
        "flags": flags,
        "sender": sender,
        "seq": _int(data, 3, 2),
        "ts_ms": _int(data, 5, 4),
        "term": _int(data, 9, 2),
    }

    end = len(data) - 2 - (AUTH_BYTES if signed else 0)  # body + extension: data[11:end]
    if end < HEADER:
        raise SpecDecodeError("frame too short for its trailer")
    region = data[HEADER:end]

    key_id = tag = None
    verified = False
    if signed:
        key_id = data[end]
        tag = data[end + 1 : end + 1 + TAG_BYTES]
    if key is not None:
        if not signed:
            raise SpecDecodeError("unsigned frame")
        secrets = dict(_keys(key))  # a later key with the same id replaces an earlier one
        if key_id not in secrets:
            raise SpecDecodeError(f"unknown key id {key_id}")
        expected = hmac.new(secrets[key_id], data[: end + 1], hashlib.sha256).digest()
        if not hmac.compare_digest(expected[:TAG_BYTES], tag or b""):
            raise SpecDecodeError("tag mismatch")
        verified = True

    if msg_type == GUIDANCE:
        body, raw, used = _guidance(region)
        guidance = body
    else:
        body, raw, used = _state(region)
        guidance = None

    extension = None
    if has_ext:
        if used >= len(region):
            raise SpecDecodeError("extension block longer than the frame")
        length = region[used]
        if used + 1 + length > len(region):
            raise SpecDecodeError("extension block longer than the frame")
        block = region[used + 1 : used + 1 + length]
        if guidance is None:  # a State's block is length-checked and skipped whole
            extension = {"skipped": block}
        else:
            extension = _extension(block, guidance, raw["pose"])
        used += 1 + length
    if used != len(region):
        raise SpecDecodeError("trailing bytes")

    return {
        **header,
        "kind": "guidance" if msg_type == GUIDANCE else "state",
        "body": body,
        "raw": raw,
        "extension": extension,
        "key_id": key_id,
        "tag": tag,
        "verified": verified,
        "crc": crc,
    }


def _guidance(region: bytes) -> tuple[dict, dict, int]:
    if len(region) < GUIDANCE_FIXED:
        raise SpecDecodeError("body shorter than the fixed part")
    gsd_mm = _int(region, 0, 2)
    if gsd_mm == 0:
        raise SpecDecodeError("gsd_m 0")
    eps_mm = _int(region, 2, 2)
    pose, raw_pose = _pose(region, 4)
    v = _int(region, 15, 2, signed=True)
    count = region[17]
    polylines, used = _polylines(
        region[GUIDANCE_FIXED:], count, gsd_mm, raw_pose["x_cm"], raw_pose["y_cm"]
    )
    body = {
        "gsd_m": gsd_mm / 1000,
        "eps_m": eps_mm / 1000,
        "pose": pose,
        "v_mps": v / 100,
        "polylines": polylines,
    }
    raw = {"gsd_mm": gsd_mm, "eps_mm": eps_mm, "pose": raw_pose, "v_cmps": v}
    return body, raw, GUIDANCE_FIXED + used


def _state(region: bytes) -> tuple[dict, dict, int]:
    if len(region) < STATE_BODY:
        raise SpecDecodeError("body shorter than the fixed part")
    leader = region[0]
    status = region[1]
    role, mode, gnss = status >> 6, (status >> 3) & 7, (status >> 1) & 3
    if status & 1:
        raise SpecDecodeError("status reserved bit set")
    if role not in ROLES or mode not in MODES or gnss not in GNSS:
        raise SpecDecodeError("unknown role, mode or gnss")
    pose, raw_pose = _pose(region, 2)
    vx = _int(region, 13, 2, signed=True)
    vy = _int(region, 15, 2, signed=True)
    vz = _int(region, 17, 2, signed=True)
    health, battery = region[19], region[20]
    sigma = _int(region, 21, 2)
    body = {
        "leader": leader,
        "role": ROLES[role],
        "mode": MODES[mode],
        "gnss": GNSS[gnss],
        "pose": pose,
        "vx_mps": vx / 100,
        "vy_mps": vy / 100,
        "vz_mps": vz / 100,
        "health": health / 255,
        "battery_frac": battery / 255,
        "pos_sigma_m": sigma / 100,
    }
    raw = {
        "status": status,
        "pose": raw_pose,
        "v_cmps": (vx, vy, vz),
        "health": health,
        "battery": battery,
        "sigma_cm": sigma,
    }
    return body, raw, STATE_BODY
