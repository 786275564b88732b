"""Version, type, flags, extension block and trailing bytes: what a decoder accepts."""

from __future__ import annotations

import pytest

import codec
from codec.golden import GOLDEN_VECTORS

FRAME = bytes.fromhex(next(v.hex for v in GOLDEN_VECTORS if v.name == "guidance-two-fronts"))
STATE_FRAME = bytes.fromhex(next(v.hex for v in GOLDEN_VECTORS if v.name == "state-follower"))


def _with_crc(body: bytes) -> bytes:
    return body + codec.crc16(body).to_bytes(2, "big")


def _patched(frame: bytes, index: int, value: int) -> bytes:
    body = bytearray(frame[:-2])
    body[index] = value
    return _with_crc(bytes(body))


@pytest.mark.parametrize("version", [0, 1, 3, 15])
def test_unknown_version_is_rejected(version: int) -> None:
    with pytest.raises(codec.DecodeError, match="unknown version"):
        codec.decode(_patched(FRAME, 0, version << 4 | 1))


@pytest.mark.parametrize("message_type", [0, 3, 15])
def test_unknown_message_type_is_rejected(message_type: int) -> None:
    with pytest.raises(codec.DecodeError, match="unknown message type"):
        codec.decode(_patched(FRAME, 0, codec.VERSION << 4 | message_type))


def test_reserved_flag_bits_are_rejected() -> None:
    with pytest.raises(codec.DecodeError, match="reserved flag"):
        codec.decode(_patched(FRAME, 1, 0x04))


@pytest.mark.parametrize("frame", [FRAME, STATE_FRAME], ids=["guidance", "state"])
def test_trailing_bytes_are_rejected(frame: bytes) -> None:
    with pytest.raises(codec.DecodeError, match="trailing bytes"):
        codec.decode(_with_crc(frame[:-2] + b"\x00"))


@pytest.mark.parametrize("frame", [FRAME, STATE_FRAME], ids=["guidance", "state"])
def test_decoder_skips_an_extension_block(frame: bytes) -> None:
    # A later minor revision appends TLVs after the body and sets flag bit 1.
    body = bytearray(frame[:-2])
    body[1] |= 0x02
    extended = _with_crc(bytes(body) + bytes([5, 0x20, 3, 1, 2, 3]))
    assert codec.decode(extended) == codec.decode(frame)


def test_extension_block_longer_than_the_frame_is_rejected() -> None:
    body = bytearray(FRAME[:-2])
    body[1] |= 0x02
    with pytest.raises(codec.DecodeError):
        codec.decode(_with_crc(bytes(body) + bytes([9, 1, 2])))


def test_reserved_sender_and_status_bits_are_rejected() -> None:
    with pytest.raises(codec.DecodeError, match="sender"):
        codec.decode(_patched(FRAME, 2, 255))
    with pytest.raises(codec.DecodeError, match="reserved bit"):
        codec.decode(_patched(STATE_FRAME, 12, STATE_FRAME[12] | 1))
    with pytest.raises(codec.DecodeError, match="unknown role"):
        codec.decode(_patched(STATE_FRAME, 12, 0b11_000_00_0))


def test_zero_gsd_on_the_wire_is_rejected() -> None:
    with pytest.raises(codec.DecodeError, match="gsd_m"):
        codec.decode(_patched(_patched(FRAME, 11, 0), 12, 0))


def test_version_and_type_share_the_first_byte() -> None:
    assert FRAME[0] == codec.VERSION << 4 | 1
    assert STATE_FRAME[0] == codec.VERSION << 4 | 2
    assert len(STATE_FRAME) == codec.STATE_BYTES


FOOTPRINT = next(v for v in GOLDEN_VECTORS if v.name == "guidance-footprint")


def test_the_footprint_and_border_runs_round_trip_and_cost_what_spec_says() -> None:
    msg = FOOTPRINT.message
    frame = codec.encode(msg)
    assert codec.decode(frame) == msg
    bare = codec.encode(
        codec.Guidance(
            *(getattr(msg, f) for f in ("sender", "seq", "ts_ms", "term", "gsd_m", "eps_m")),
            msg.pose,
            msg.v_mps,
            (codec.Polyline(msg.polylines[0].points, True),),
        )
    )
    # 1 length byte, the 4-corner footprint (2 + 1 + 16), one run (2 + 2 + 4), confidence (3)
    assert len(frame) - len(bare) == 1 + 19 + 8 + 3
    assert codec.encoded_size(msg) == len(frame)


def _with_tlvs(tlvs: bytes) -> bytes:
    frame = bytes.fromhex(FOOTPRINT.hex)
    body = bytearray(frame[:-2])
    cut = len(body) - 31  # this vector's block (length byte + 30) ends its body
    body = body[:cut]
    return _with_crc(bytes(body) + bytes([len(tlvs)]) + tlvs)


@pytest.mark.parametrize(
    ("tlvs", "match"),
    [
        (bytes([1, 5, 1, 0, 0, 0, 0]), "corner count"),
        (bytes([1, 4, 3, 0, 0, 0]), "length does not match"),
        (bytes([2, 6, 1, 1, 0, 0, 0, 1]), "polyline 1"),  # no polyline 1
        (bytes([2, 6, 0, 1, 0, 4, 0, 2]), "run"),  # segments 4..5 of 5
        (bytes([2, 10, 0, 2, 0, 2, 0, 1, 0, 1, 0, 1]), "run"),  # out of order
        (bytes([2, 3, 0, 1, 0]), "truncated runs"),
        (bytes([2, 4, 0, 1, 0]), "announces 4 bytes"),
        (bytes([1]), "truncated TLV header"),
        (bytes([3, 2, 1, 2]), "confidence TLV"),
        (bytes([3, 1, 9, 3, 1, 9]), "appears twice"),
    ],
)
def test_a_known_tlv_that_does_not_parse_is_rejected(tlvs: bytes, match: str) -> None:
    with pytest.raises(codec.DecodeError, match=match):
        codec.decode(_with_tlvs(tlvs))


def test_an_unknown_tlv_beside_known_ones_is_skipped() -> None:
    frame = bytes.fromhex(FOOTPRINT.hex)
    block = frame[-2 - 30 : -2]
    assert codec.decode(_with_tlvs(bytes([0x30, 2, 9, 9]) + block)) == FOOTPRINT.message


@pytest.mark.parametrize(
    ("border", "field"),
    [
        (((4, 2),), "polylines[0].border[0]"),  # beyond the 5 segments
        (((2, 1), (1, 1)), "polylines[0].border[1]"),  # out of order
        (((0, 0),), "polylines[0].border[0]"),  # empty run
    ],
)
def test_bad_border_runs_are_named_when_encoding(border, field) -> None:
    msg = FOOTPRINT.message
    bad = codec.Polyline(msg.polylines[0].points, True, border)
    import dataclasses

    with pytest.raises(codec.EncodeError) as info:
        codec.encode(dataclasses.replace(msg, polylines=(bad,)))
    assert info.value.field == field


def test_a_footprint_far_from_the_pose_is_named_when_encoding() -> None:
    import dataclasses

    far = ((5000.0, 0.0), (5100.0, 0.0), (5100.0, 100.0))
    with pytest.raises(codec.EncodeError) as info:
        codec.encode(dataclasses.replace(FOOTPRINT.message, footprint=far))
    assert info.value.field == "footprint[0]"


def test_a_confidence_outside_0_1_is_named_when_encoding() -> None:
    import dataclasses

    with pytest.raises(codec.EncodeError) as info:
        codec.encode(dataclasses.replace(FOOTPRINT.message, confidence=1.5))
    assert info.value.field == "confidence"
