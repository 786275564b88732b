"""Version, type, flags, extension block and trailing bytes: what a decoder accepts."""

from __future__ import annotations

import pytest

import codec
from codec.golden import GOLDEN_VECTORS

FRAME = bytes.fromhex(GOLDEN_VECTORS[1].hex)
STATE_FRAME = bytes.fromhex(GOLDEN_VECTORS[3].hex)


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
