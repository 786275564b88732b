"""Fast path of the frame body: Guidance and State laid out without construct.

Mirrors `codec.layout` (the construct declaration, which stays the spec and the reference)
field for field: the same wire integers from the same expressions (``round(value *
per_unit)``, the same anchor cells and grid), packed with precompiled ``struct.Struct``s and
one integer for the 24-bit pose, and the polylines through `codec.fast_bits` (read back by
`codec.fast_unpack`); decoded messages are built by `codec.fast_make`.

Each function certifies only the common case: exact built-in types (``int``, ``float``, the
codec's dataclasses and enums) within range. Anything else returns ``None`` and `codec.frame`
runs the construct path, which encodes, decodes or raises exactly as the reference, so both
paths give the same bytes, the same messages and the same errors
(``tests/codec/test_fast_path.py`` checks it).
"""

from __future__ import annotations

import math
import struct
from math import floor

from codec.adapters import _STEPS_PER_RAD
from codec.errors import CodecError
from codec.extension import build_extension, parse_extension
from codec.fast_bits import pack_polylines_fast
from codec.fast_make import make_guidance, make_polyline, make_pose, make_state
from codec.fast_unpack import unpack_polylines_fast
from codec.grid import MAX_POLYLINES, max_cell
from codec.layout import FLAG_AUTH, FLAG_EXTENSION, TYPE_GUIDANCE, TYPE_STATE, VERSION
from codec.messages import GnssStatus, Guidance, Mode, Polyline, Pose, Role, State

__all__ = ["decode_body_fast", "encode_body_fast"]

#: kind flags sender seq ts_ms term: the 11 header bytes.
_HEADER = struct.Struct(">BBBHIH")
#: the header, gsd_mm and eps_mm (Guidance).
_GUIDANCE_HEAD = struct.Struct(">BBBHIHHH")
#: v_cmps polyline_count after the pose (Guidance).
_V_COUNT = struct.Struct(">hB")
#: leader status (State, after the header).
_LEADER_STATUS = struct.Struct(">BB")
#: vx vy vz health battery pos_sigma (State, after the pose).
_STATE_TAIL = struct.Struct(">hhhBBH")
_KIND_GUIDANCE = VERSION << 4 | TYPE_GUIDANCE
_KIND_STATE = VERSION << 4 | TYPE_STATE
_M24 = (1 << 24) - 1
_I24_MIN, _I24_MAX = -(1 << 23), (1 << 23) - 1
_YAW_RAD_PER_STEP = math.pi / 32768
_NUMBER = (float, int)
#: Containers the fast path reads: re-iterable, so when it declines after reading them the
#: construct path reads the same values again (a generator would reach it exhausted).
_PLAIN = frozenset((tuple, list))
_ROLES = {r.value: r for r in Role}
_MODES = {m.value: m for m in Mode}
_GNSS = {g.value: g for g in GnssStatus}


def _header_ok(msg) -> bool:
    sender, seq, ts_ms, term = msg.sender, msg.seq, msg.ts_ms, msg.term
    return (
        type(sender) is int
        and 0 <= sender <= 254
        and type(seq) is int
        and 0 <= seq <= 0xFFFF
        and type(ts_ms) is int
        and 0 <= ts_ms <= 0xFFFFFFFF
        and type(term) is int
        and 0 <= term <= 0xFFFF
    )


def _pose_fields(pose: object) -> tuple[bytes, int, int] | None:
    """The 11 pose bytes (``Fixed(Int24sb, ..., 100)`` x3, ``Angle(Int16sb)``) and the
    transmitted x_cm, y_cm; or None."""
    if type(pose) is not Pose:
        return None
    x_m, y_m, z_m, yaw = pose.x_m, pose.y_m, pose.z_m, pose.yaw_rad
    if not (
        type(x_m) in _NUMBER
        and type(y_m) in _NUMBER
        and type(z_m) in _NUMBER
        and type(yaw) in _NUMBER
    ):
        return None
    x, y, z = round(x_m * 100), round(y_m * 100), round(z_m * 100)
    if not (_I24_MIN <= x <= _I24_MAX and _I24_MIN <= y <= _I24_MAX and _I24_MIN <= z <= _I24_MAX):
        return None
    yaw_raw = ((round(yaw * _STEPS_PER_RAD) + 32768) & 0xFFFF) - 32768
    packed = (x & _M24) << 64 | (y & _M24) << 40 | (z & _M24) << 16 | (yaw_raw & 0xFFFF)
    return packed.to_bytes(11, "big"), x, y


def _plain_pairs(items) -> bool:
    """``items`` and every item of it are plain tuples or lists (see `_PLAIN`)."""
    return type(items) in _PLAIN and _PLAIN.issuperset(map(type, items))


def _grid(polylines, gsd_m: float) -> list | None:
    """`codec.grid.to_grid` for plain tuples/lists of float pairs, both axes of a polyline
    interleaved (x0, y0, x1, y1, ...); None for anything else."""
    out = []
    lim = max_cell(gsd_m)
    for poly in polylines:
        points = poly.points
        if type(points) not in _PLAIN or not 1 <= len(points) <= 1024:
            return None
        if not _PLAIN.issuperset(map(type, points)):
            return None
        flat: list[int] = []
        append = flat.append
        for x, y in points:  # ValueError unless every point is a pair
            append(floor(x / gsd_m + 0.5))
            append(floor(y / gsd_m + 0.5))
        if min(flat) < -lim or max(flat) > lim:
            return None
        out.append((bool(poly.closed), flat))
    return out


def _guidance_body(msg: Guidance, signed: bool) -> bytes | None:
    polylines = msg.polylines
    if type(polylines) not in _PLAIN or len(polylines) > MAX_POLYLINES:
        return None
    gsd_m, eps_m, v_mps = msg.gsd_m, msg.eps_m, msg.v_mps
    if not (
        _header_ok(msg)
        and type(gsd_m) in _NUMBER
        and type(eps_m) in _NUMBER
        and type(v_mps) in _NUMBER
    ):
        return None
    pose = _pose_fields(msg.pose)
    gsd_mm, eps_mm, v_cmps = round(gsd_m * 1000), round(eps_m * 1000), round(v_mps * 100)
    if pose is None or not (
        1 <= gsd_mm <= 0xFFFF and 0 <= eps_mm <= 0xFFFF and -32768 <= v_cmps <= 32767
    ):
        return None
    pose_bytes, x_cm, y_cm = pose
    # build_extension and _grid iterate the footprint, the border runs and the points: only
    # plain tuples and lists, checked before anything is read, so that a decline after that
    # hands the construct path the same values (a generator, read here and then again there,
    # would reach it exhausted: border runs dropped silently, or another error).
    footprint, confidence = msg.footprint, msg.confidence
    if footprint and not _plain_pairs(footprint):
        return None
    borders = False
    for poly in polylines:
        if type(poly) is not Polyline:
            return None
        if poly.border:
            if not _plain_pairs(poly.border):
                return None
            borders = True
    extension = None
    if footprint or borders or confidence is not None:
        extension = build_extension(footprint, polylines, x_cm, y_cm, confidence)
        if extension is not None and len(extension) > 255:
            return None
    grid_m = gsd_mm / 1000  # DeltaPolylines._grid: gsd_m as it travels
    cells = _grid(polylines, grid_m)
    if cells is None:
        return None
    # `codec.grid.anchor_cell` of the pose, from the same wire integers
    stream = pack_polylines_fast(cells, (x_cm * 10) // gsd_mm, (y_cm * 10) // gsd_mm)
    flags = (FLAG_AUTH if signed else 0) | (FLAG_EXTENSION if extension else 0)
    body = b"".join(
        (
            _GUIDANCE_HEAD.pack(
                _KIND_GUIDANCE, flags, msg.sender, msg.seq, msg.ts_ms, msg.term, gsd_mm, eps_mm
            ),
            pose_bytes,
            _V_COUNT.pack(v_cmps, len(polylines)),
            stream,
        )
    )
    if extension:
        body += bytes((len(extension),)) + extension
    return body


def _state_body(msg: State, signed: bool) -> bytes | None:
    leader, role, mode, gnss = msg.leader, msg.role, msg.mode, msg.gnss
    if not (_header_ok(msg) and type(leader) is int and 0 <= leader <= 255):
        return None
    if not (type(role) is Role and type(mode) is Mode and type(gnss) is GnssStatus):
        return None
    values = (msg.vx_mps, msg.vy_mps, msg.vz_mps, msg.health, msg.battery_frac, msg.pos_sigma_m)
    if any(type(v) not in _NUMBER for v in values):
        return None
    pose = _pose_fields(msg.pose)
    vx, vy, vz = (round(v * 100) for v in values[:3])
    health, battery = round(values[3] * 255), round(values[4] * 255)
    sigma = round(values[5] * 100)
    if pose is None or not (
        -32768 <= vx <= 32767
        and -32768 <= vy <= 32767
        and -32768 <= vz <= 32767
        and 0 <= health <= 255
        and 0 <= battery <= 255
        and 0 <= sigma <= 0xFFFF
    ):
        return None
    status = (role.value << 6) | (mode.value << 3) | (gnss.value << 1)
    flags = FLAG_AUTH if signed else 0
    return b"".join(
        (
            _HEADER.pack(_KIND_STATE, flags, msg.sender, msg.seq, msg.ts_ms, msg.term),
            _LEADER_STATUS.pack(leader, status),
            pose[0],
            _STATE_TAIL.pack(vx, vy, vz, health, battery, sigma),
        )
    )


def encode_body_fast(msg: object, signed: bool) -> bytes | None:
    """The frame body (before key id, tag and CRC) that ``GUIDANCE_V2`` / ``STATE_V2.build``
    would produce, or None where the construct path must decide (including every error).
    """
    try:
        if type(msg) is Guidance:
            return _guidance_body(msg, signed)
        if type(msg) is State:
            return _state_body(msg, signed)
    except (CodecError, TypeError, ValueError, OverflowError):
        return None
    return None


def _pose_at(body: bytes, at: int) -> tuple[Pose, int, int]:
    """The pose at ``at`` and its wire x_cm, y_cm."""
    x_cm = int.from_bytes(body[at : at + 3], "big", signed=True)
    y_cm = int.from_bytes(body[at + 3 : at + 6], "big", signed=True)
    pose = make_pose(
        x_cm / 100,
        y_cm / 100,
        int.from_bytes(body[at + 6 : at + 9], "big", signed=True) / 100,
        int.from_bytes(body[at + 9 : at + 11], "big", signed=True) * _YAW_RAD_PER_STEP,
    )
    return pose, x_cm, y_cm


def _guidance(body: bytes) -> Guidance | None:
    _, flags, sender, seq, ts_ms, term, gsd_mm, eps_mm = _GUIDANCE_HEAD.unpack_from(body)
    if sender > 254 or gsd_mm < 1:
        return None
    pose, x_cm, y_cm = _pose_at(body, 15)
    v_cmps, count = _V_COUNT.unpack_from(body, 26)
    gsd_m = gsd_mm / 1000  # also the grid step: round(gsd_m * 1000) / 1000 is gsd_m again
    # `codec.grid.anchor_cell` of the decoded pose: round(x_m * 100) is x_cm again
    got = unpack_polylines_fast(
        body[29:], count, (x_cm * 10) // gsd_mm, (y_cm * 10) // gsd_mm, gsd_m
    )
    if got is None:
        return None
    decoded, nbytes = got
    at = 29 + nbytes
    polylines = tuple(make_polyline(points, closed) for points, closed in decoded)
    footprint, confidence = (), None
    if flags & FLAG_EXTENSION:
        if at >= len(body):
            return None
        block = body[at + 1 : at + 1 + body[at]]
        at += 1 + body[at]
        if at > len(body):
            return None
        if block:
            footprint, polylines, confidence = parse_extension(block, polylines, x_cm, y_cm)
    if at != len(body):
        return None
    return make_guidance(
        sender,
        seq,
        ts_ms,
        term,
        gsd_m,
        eps_mm / 1000,
        pose,
        v_cmps / 100,
        polylines,
        footprint,
        confidence,
    )


def _state(body: bytes) -> State | None:
    _, flags, sender, seq, ts_ms, term = _HEADER.unpack_from(body)
    leader, status = _LEADER_STATUS.unpack_from(body, 11)
    if sender > 254 or status & 1 or len(body) != 34 or flags & FLAG_EXTENSION:
        return None
    role, mode, gnss = (
        _ROLES.get(status >> 6),
        _MODES.get((status >> 3) & 7),
        _GNSS.get((status >> 1) & 3),
    )
    if role is None or mode is None or gnss is None:
        return None
    vx, vy, vz, health, battery, sigma = _STATE_TAIL.unpack_from(body, 24)
    return make_state(
        sender,
        seq,
        ts_ms,
        term,
        leader,
        role,
        mode,
        _pose_at(body, 13)[0],
        vx / 100,
        vy / 100,
        vz / 100,
        health / 255,
        gnss,
        battery / 255,
        sigma / 100,
    )


def decode_body_fast(body: bytes, message_type: int) -> Guidance | State | None:
    """The message ``GUIDANCE_V2`` / ``STATE_V2.parse(body)`` gives (after `codec.frame`'s
    checks of length, CRC, version, type, flags and tag), or None where the construct path
    must decide (including every error)."""
    try:
        if message_type == TYPE_GUIDANCE:
            return _guidance(body)
        if message_type == TYPE_STATE:
            return _state(body)
    except (CodecError, ValueError, IndexError, struct.error):
        return None
    return None
