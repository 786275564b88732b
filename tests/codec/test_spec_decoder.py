"""Interoperability: an independent decoder written from SPEC.md alone agrees with codec.decode.

``tests/codec/spec_decoder.py`` never imports ``codec``. Here both decoders read the same
bytes: frames ``codec.encode`` writes from random messages (unsigned and signed with the golden
key), mutations of them (truncations, flipped bits, bad versions, types and flags, each with
the CRC recomputed as SPEC.md says), random bytes, frames built bit by bit here for the
corners SPEC.md spells out (the cell limit, the extension block) and every golden vector
(including the accept and reject vectors). They must accept
exactly the same frames, and on an accepted frame give the same integers and the same floats,
compared with ``==``: SPEC.md defines every decoded float as one double operation on wire
integers (``n / s``, ``n' * (pi / 32768)``, ``c * (gsd_mm / 1000)``,
``(x_cm + 10 * dx) / 100``), so no tolerance is needed, not even the wire resolution.
"""

from __future__ import annotations

import binascii

import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import codec
from codec import golden
from tests.codec import spec_decoder as spec
from tests.codec.strategies import ROBUST, messages

GOLDEN_KEY = golden.GOLDEN_KEY
OTHER_KEY = codec.AuthKey(9, b"not the golden key")
ALL_VECTORS = getattr(golden, "ALL_VECTORS", getattr(golden, "GOLDEN_VECTORS", ()))
ACCEPT_VECTORS = getattr(golden, "ACCEPT_VECTORS", ())
REJECT_VECTORS = getattr(golden, "REJECT_VECTORS", ())
GOLDEN_FRAMES = [bytes.fromhex(v.hex) for v in ALL_VECTORS]


def _crc(data: bytes) -> bytes:
    """SPEC.md's CRC: CRC-16/CCITT-FALSE of everything before it, big-endian."""
    return binascii.crc_hqx(data, 0xFFFF).to_bytes(2, "big")


def _recrc(frame: bytes) -> bytes:
    """The frame with its last two bytes replaced by the CRC of the rest."""
    return frame[:-2] + _crc(frame[:-2]) if len(frame) >= 2 else frame


def _spec_key(key: object) -> object:
    """codec's key forms in the independent decoder's terms: (key_id, secret) pairs."""
    if isinstance(key, codec.AuthKey):
        return (key.key_id, key.secret)
    if isinstance(key, list):
        return [_spec_key(k) for k in key]
    return key


def _both(data: bytes, key: object = None) -> tuple[object, dict | None]:
    """Each decoder's verdict: codec's message or None, the spec decoder's dict or None."""
    try:
        ours = codec.decode(data, key=key)
    except codec.DecodeError:
        ours = None
    try:
        theirs = spec.decode(data, key=_spec_key(key))
    except spec.SpecDecodeError:
        theirs = None
    return ours, theirs


def _assert_pose(pose: codec.Pose, d: dict) -> None:
    assert (pose.x_m, pose.y_m, pose.z_m, pose.yaw_rad) == (
        d["x_m"],
        d["y_m"],
        d["z_m"],
        d["yaw_rad"],
    )


def assert_agree(msg: codec.Guidance | codec.State, d: dict) -> None:
    """codec's decoded message and the spec decoder's dict say the same, field by field."""
    assert d["version"] == 2
    assert (msg.sender, msg.seq, msg.ts_ms, msg.term) == (
        d["sender"],
        d["seq"],
        d["ts_ms"],
        d["term"],
    )
    body = d["body"]
    _assert_pose(msg.pose, body["pose"])
    if isinstance(msg, codec.Guidance):
        assert d["type"] == 1
        assert (msg.gsd_m, msg.eps_m, msg.v_mps) == (body["gsd_m"], body["eps_m"], body["v_mps"])
        ext = d["extension"] or {"footprint": (), "border": {}, "confidence": None}
        assert len(msg.polylines) == len(body["polylines"])
        for i, (poly, p) in enumerate(zip(msg.polylines, body["polylines"], strict=True)):
            assert poly.closed == p["closed"]
            assert tuple(poly.points) == p["points"]
            assert tuple(poly.border) == ext["border"].get(i, ())
        assert tuple(msg.footprint) == ext["footprint"]
        assert msg.confidence == ext["confidence"]
    else:
        assert isinstance(msg, codec.State)
        assert d["type"] == 2
        assert msg.leader == body["leader"]
        assert (msg.role.name, msg.mode.name, msg.gnss.name) == (
            body["role"],
            body["mode"],
            body["gnss"],
        )
        assert (msg.vx_mps, msg.vy_mps, msg.vz_mps) == (
            body["vx_mps"],
            body["vy_mps"],
            body["vz_mps"],
        )
        assert (msg.health, msg.battery_frac, msg.pos_sigma_m) == (
            body["health"],
            body["battery_frac"],
            body["pos_sigma_m"],
        )


def assert_same_verdict(data: bytes, key: object = None) -> bool:
    """Both decoders accept (and agree) or both reject; returns whether they accepted."""
    ours, theirs = _both(data, key)
    assert (ours is None) == (theirs is None), (
        f"codec {'rejects' if ours is None else 'accepts'}, spec decoder "
        f"{'rejects' if theirs is None else 'accepts'}: {data.hex()} (key {key!r})"
    )
    if ours is not None:
        assert theirs is not None
        assert_agree(ours, theirs)
    return ours is not None


# --- valid frames -----------------------------------------------------------------------------


@settings(max_examples=200, **ROBUST)
@given(messages, st.booleans())
def test_the_spec_decoder_reads_what_codec_writes(msg, signed: bool) -> None:
    key = GOLDEN_KEY if signed else None
    assume(codec.encoded_size(msg, key=key) <= codec.MAX_FRAME_BYTES)
    frame = codec.encode(msg, key=key)
    d = spec.decode(frame)
    assert_agree(codec.decode(frame), d)
    assert d["crc"] == int.from_bytes(frame[-2:], "big")
    if signed:
        assert d["key_id"] == GOLDEN_KEY.key_id == frame[-9]
        assert d["tag"] == frame[-8:-2]
        verified = spec.decode(frame, key=_spec_key(GOLDEN_KEY))
        assert verified["verified"]
        assert_agree(codec.decode(frame, key=GOLDEN_KEY), verified)
        rotated = [OTHER_KEY, GOLDEN_KEY]
        assert spec.decode(frame, key=_spec_key(rotated))["verified"]
        assert_same_verdict(frame, key=OTHER_KEY)  # both: bad_tag, an id not held
    else:
        assert d["key_id"] is None
        assert_same_verdict(frame, key=GOLDEN_KEY)  # both: unsigned


# --- mutated and random frames ----------------------------------------------------------------


@st.composite
def encoded_frames(draw) -> bytes:
    """codec.encode of a random message that fits a frame, signed with the golden key or not."""
    msg = draw(messages)
    key = GOLDEN_KEY if draw(st.booleans()) else None
    assume(codec.encoded_size(msg, key=key) <= codec.MAX_FRAME_BYTES)
    return codec.encode(msg, key=key)


frames = st.one_of(encoded_frames(), st.sampled_from(GOLDEN_FRAMES))


# Generating a random message dominates these tests' time: each mutates its frame several ways.
MUTATIONS = 4


@settings(max_examples=100, **ROBUST)
@given(frames, st.data())
def test_truncated_frames(frame: bytes, data) -> None:
    for n in data.draw(st.lists(st.integers(0, len(frame) - 1), min_size=1, max_size=MUTATIONS)):
        assert_same_verdict(frame[:n])  # the old CRC bytes: almost always a mismatch
        cut = frame[: max(n - 2, 0)]
        cut += _crc(cut)  # a CRC made for the cut frame
        assert_same_verdict(cut)
        assert_same_verdict(cut, key=GOLDEN_KEY)


@settings(max_examples=100, **ROBUST)
@given(frames, st.data())
def test_flipped_bits_with_the_crc_recomputed(frame: bytes, data) -> None:
    positions = st.integers(0, 8 * (len(frame) - 2) - 1)
    for _ in range(MUTATIONS):
        bits = data.draw(st.lists(positions, min_size=1, max_size=3, unique=True))
        mutated = bytearray(frame)
        for bit in bits:
            mutated[bit // 8] ^= 0x80 >> (bit % 8)
        assert not assert_same_verdict(bytes(mutated))  # 1-3 flips under the old CRC (HD 4)
        fixed = _recrc(bytes(mutated))
        assert_same_verdict(fixed)
        assert_same_verdict(fixed, key=GOLDEN_KEY)


@settings(max_examples=100, **ROBUST)
@given(frames, st.data())
def test_bad_versions_types_and_flags(frame: bytes, data) -> None:
    for _ in range(MUTATIONS):
        where = data.draw(st.integers(0, 1))
        value = data.draw(st.integers(0, 255))
        mutated = bytearray(frame)
        mutated[where] = value  # kind (version, type) or flags
        accepted = assert_same_verdict(_recrc(bytes(mutated)))
        if where == 0 and (value >> 4 != 2 or value & 0x0F not in (1, 2)):
            assert not accepted
        if where == 1 and value & 0xFC:
            assert not accepted


@settings(max_examples=200, **ROBUST)
@given(st.binary(max_size=1500), st.booleans())
def test_random_bytes(data: bytes, with_crc: bool) -> None:
    if with_crc:
        data += _crc(data)  # reaches the parser instead of stopping at the CRC
    assert_same_verdict(data)
    assert_same_verdict(data, key=GOLDEN_KEY)


@settings(max_examples=200, **ROBUST)
@given(st.sampled_from(GOLDEN_FRAMES), st.binary(min_size=1, max_size=40), st.data())
def test_spliced_frames_with_the_crc_recomputed(frame: bytes, junk: bytes, data) -> None:
    at = data.draw(st.integers(0, len(frame) - 2))
    drop = data.draw(st.integers(0, 8))
    body = frame[:-2]
    assert_same_verdict(_recrc(body[:at] + junk + body[at + drop :] + b"\0\0"))


# --- hand-built frames: the cell limit, the extension block, the corners SPEC.md spells out ---

HEADER = bytes.fromhex("2100000001000003e80001")  # Guidance, no flags, sender 0, seq 1, ...
FIXED = bytes.fromhex("00fa02ee002710001388001f40000004e2")  # gsd 0.25, pose (100, 50): anchor
ANCHOR = (400, 200)  # (10000 * 10 div 250, 5000 * 10 div 250)
STATE = bytes.fromhex("22000300070000ea600002010afff7fe000cfd0017708000015effe70000cc9900fa")


def _varlen(z: int) -> str:
    b = (z + 1).bit_length()
    return format(b, "05b") + format(z + 1, "b")[1:]


def _zigzag(d: int) -> int:
    return 2 * d if d >= 0 else -2 * d - 1


def _rice(z: int, k: int) -> str:
    assert z >> k < 16  # no escapes needed here
    return "1" * (z >> k) + "0" + (format(z & ((1 << k) - 1), f"0{k}b") if k else "")


def _poly(closed: bool, cells: list[tuple[int, int]], anchor: tuple[int, int] = ANCHOR) -> str:
    """One polyline's bits, from SPEC.md's table (Rice parameter 3 on both axes)."""
    bits = ("1" if closed else "0") + format(len(cells) - 1, "010b")
    bits += _varlen(_zigzag(cells[0][0] - anchor[0])) + _varlen(_zigzag(cells[0][1] - anchor[1]))
    if len(cells) > 1:
        bits += "0011" * 2
        (px, py), (dpx, dpy) = cells[0], (0, 0)
        for i, (x, y) in enumerate(cells[1:], 1):
            dx, dy = x - px, y - py
            rx, ry = (dx, dy) if i == 1 else (dx - 3 * dpx // 4, dy - 3 * dpy // 4)
            bits += _rice(_zigzag(rx), 3) + _rice(_zigzag(ry), 3)
            px, py, dpx, dpy = x, y, dx, dy
    return bits


def _guidance(polys=(), ext=None, *, flags=None, fixed=FIXED) -> bytes:
    bits = "".join(polys)
    bits += "0" * (-len(bits) % 8)
    stream = int(bits, 2).to_bytes(len(bits) // 8, "big") if bits else b""
    kind_flags = bytes([HEADER[0], (2 if ext is not None else 0) if flags is None else flags])
    frame = kind_flags + HEADER[2:] + fixed + bytes([len(polys)]) + stream
    if ext is not None:
        frame += bytes([len(ext)]) + ext
    return frame + _crc(frame)


def _state(flags: int, tail: bytes) -> bytes:
    frame = STATE[:1] + bytes([flags]) + STATE[2:] + tail
    return frame + _crc(frame)


def _tlv(t: int, value: bytes) -> bytes:
    return bytes([t, len(value)]) + value


def _runs(index: int, runs: list[tuple[int, int]]) -> bytes:
    pairs = b"".join(a.to_bytes(2, "big") + c.to_bytes(2, "big") for a, c in runs)
    return bytes([index, len(runs)]) + pairs


def _one_vertex_frame(gsd_mm: int, cx: int, cy: int) -> bytes:
    """A Guidance with pose (0, 0) and one one-vertex polyline at cell (cx, cy)."""
    fixed = gsd_mm.to_bytes(2, "big") + bytes(2 + 9 + 2 + 2)
    return _guidance([_poly(False, [(cx, cy)], anchor=(0, 0))], fixed=fixed)


@pytest.mark.parametrize("gsd_mm", [1, 4, 20, 150, 188, 940, 65535])
def test_the_vertex_cell_limit_is_symmetric(gsd_mm: int) -> None:
    limit = (2 * 83_886_070 + gsd_mm) // (2 * gsd_mm)  # SPEC.md's C
    for c in (limit, -limit):
        assert assert_same_verdict(_one_vertex_frame(gsd_mm, c, -c))
    for c in (limit + 1, -limit - 1):
        assert not assert_same_verdict(_one_vertex_frame(gsd_mm, c, 0))
        assert not assert_same_verdict(_one_vertex_frame(gsd_mm, 0, c))


C1 = _poly(True, [(400, 200)])
C2 = _poly(True, [(400, 200), (404, 201)])  # closed but K < 3: K - 1 = 1 segment
C3 = _poly(True, [(400, 200), (404, 201), (410, 190)])  # 3 segments, the last 2 -> 0
O3 = _poly(False, [(400, 200), (404, 201), (410, 190)])  # 2 segments
FP3 = bytes([3]) + bytes(12)

#: (name, frame, accepted) from SPEC.md's text; "guess" marks a case it leaves open.
EDGE_CASES = [
    ("closed one-vertex polyline (guess)", _guidance([C1]), True),
    ("closed two-vertex polyline (guess)", _guidance([C2]), True),
    ("closed K=2: run (0, 1)", _guidance([C2], _tlv(2, _runs(0, [(0, 1)]))), True),
    ("closed K=2: run (1, 1) beyond", _guidance([C2], _tlv(2, _runs(0, [(1, 1)]))), False),
    ("closed K=3: the closing segment", _guidance([C3], _tlv(2, _runs(0, [(2, 1)]))), True),
    ("open K=3: run (2, 1) beyond", _guidance([O3], _tlv(2, _runs(0, [(2, 1)]))), False),
    ("adjacent runs (guess)", _guidance([O3], _tlv(2, _runs(0, [(0, 1), (1, 1)]))), True),
    ("overlapping runs", _guidance([O3], _tlv(2, _runs(0, [(0, 2), (1, 1)]))), False),
    ("run count R 0", _guidance([O3], _tlv(2, bytes([0, 0]))), False),
    ("a run of count 0", _guidance([O3], _tlv(2, _runs(0, [(0, 0)]))), False),
    ("index not in the message", _guidance([O3], _tlv(2, _runs(1, [(0, 1)]))), False),
    ("index repeated", _guidance([O3, O3], _tlv(2, _runs(0, [(0, 1)]) * 2)), False),
    (
        "indices decreasing",
        _guidance([O3, O3], _tlv(2, _runs(1, [(0, 1)]) + _runs(0, [(1, 1)]))),
        False,
    ),
    (
        "indices increasing",
        _guidance([O3, O3], _tlv(2, _runs(0, [(0, 1)]) + _runs(1, [(1, 1)]))),
        True,
    ),
    ("BORDER entry cut short", _guidance([O3], _tlv(2, _runs(0, [(0, 1)])[:-1])), False),
    ("empty BORDER", _guidance([], _tlv(2, b"")), True),
    ("FOOTPRINT of 2 corners", _guidance([], _tlv(1, bytes([2]) + bytes(8))), False),
    ("FOOTPRINT of 9 corners", _guidance([], _tlv(1, bytes([9]) + bytes(36))), False),
    ("FOOTPRINT of 3 corners", _guidance([], _tlv(1, FP3)), True),
    ("FOOTPRINT one byte long", _guidance([], _tlv(1, FP3 + b"\0")), False),
    ("empty FOOTPRINT", _guidance([], _tlv(1, b"")), False),
    ("empty CONFIDENCE", _guidance([], _tlv(3, b"")), False),
    ("CONFIDENCE of 2 bytes", _guidance([], _tlv(3, b"\1\2")), False),
    ("TLVs out of order", _guidance([], _tlv(3, b"\x80") + _tlv(1, FP3)), True),
    ("unknown TLV twice", _guidance([], _tlv(200, b"") + _tlv(200, b"ab")), True),
    ("half a TLV header", _guidance([], b"\x09"), False),
    ("FOOTPRINT twice", _guidance([], _tlv(1, FP3) * 2), False),
    ("flag bit 1, no length byte", _guidance([], None, flags=2), False),
    ("flag bit 0, trailer eats the body", _guidance([], None, flags=1), False),
    ("State block of junk, skipped", _state(2, b"\x01\x01"), True),
    ("State block L = 0", _state(2, b"\x00"), True),
    ("State block overrun", _state(2, b"\x05\x01"), False),
    ("State block and a byte more", _state(2, b"\x00\x00"), False),
    ("State block, no length byte", _state(2, b""), False),
    ("State and a byte more", _state(0, b"\x00"), False),
]


@pytest.mark.parametrize(
    ("frame", "accepted"), [c[1:] for c in EDGE_CASES], ids=[c[0] for c in EDGE_CASES]
)
def test_edge_cases_from_the_spec(frame: bytes, accepted: bool) -> None:
    assert assert_same_verdict(frame) == accepted


def test_a_later_key_with_the_same_id_replaces_an_earlier_one() -> None:
    (signed,) = [v for v in ALL_VECTORS if v.name == "guidance-signed"] or [None]
    if signed is None:
        pytest.skip("no guidance-signed vector")
    frame = bytes.fromhex(signed.hex)
    wrong = codec.AuthKey(GOLDEN_KEY.key_id, b"wrong secret")
    assert assert_same_verdict(frame, key=[wrong, GOLDEN_KEY])
    assert not assert_same_verdict(frame, key=[GOLDEN_KEY, wrong])


def test_bytes_like_input() -> None:
    frame = GOLDEN_FRAMES[0]
    for data in (bytearray(frame), memoryview(frame)):  # "non-bytes": read as bytes-like (guess)
        assert_agree(codec.decode(data), spec.decode(data))


# --- golden vectors ---------------------------------------------------------------------------


@pytest.mark.parametrize("vector", ALL_VECTORS, ids=lambda v: v.name)
def test_golden_vectors(vector) -> None:
    data = bytes.fromhex(vector.hex)
    key = getattr(vector, "key", None)
    for k in (None,) if key is None else (None, key):
        assert assert_same_verdict(data, key=k)
        assert_agree(vector.message, spec.decode(data, key=_spec_key(k)))
    if key is not None:
        assert spec.decode(data, key=_spec_key(key))["verified"]


@pytest.mark.parametrize("vector", ACCEPT_VECTORS, ids=lambda v: v.name)
def test_accept_vectors(vector) -> None:
    data = bytes.fromhex(vector.hex)
    assert assert_same_verdict(data)
    assert_agree(vector.message, spec.decode(data))


@pytest.mark.parametrize("vector", REJECT_VECTORS, ids=lambda v: v.name)
def test_reject_vectors(vector) -> None:
    data = bytes.fromhex(vector.hex)
    key = getattr(vector, "key", None)
    with pytest.raises(spec.SpecDecodeError):
        spec.decode(data, key=_spec_key(key))
    assert not assert_same_verdict(data, key=key)


def test_non_bytes_input_is_rejected() -> None:
    for bad in (None, "21000000", 42, [0x21, 0]):
        with pytest.raises(spec.SpecDecodeError):
            spec.decode(bad)
        with pytest.raises(codec.DecodeError):
            codec.decode(bad)


def test_the_crc_check_value() -> None:
    assert spec.crc16(b"123456789") == 0x29B1
