"""decode raises nothing but DecodeError on any bytes; every 1-3-bit flip is detected."""

from __future__ import annotations

import itertools

import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import codec
from codec.golden import GOLDEN_KEY, GOLDEN_VECTORS
from tests.codec.strategies import ROBUST, messages

GOLDEN_FRAMES = [bytes.fromhex(v.hex) for v in GOLDEN_VECTORS]


def _decode_or_decode_error(data: bytes, **kwargs) -> object:
    """decode's whole contract on arbitrary input: a message, or DecodeError."""
    try:
        msg = codec.decode(data, **kwargs)
    except codec.DecodeError:
        return None
    assert isinstance(msg, codec.Guidance | codec.State)
    return msg


@settings(max_examples=2000, **ROBUST)
@given(st.binary(max_size=1500))
def test_arbitrary_bytes_raise_only_decode_error(data: bytes) -> None:
    _decode_or_decode_error(data)
    _decode_or_decode_error(data, key=GOLDEN_KEY)


@settings(max_examples=250, **ROBUST)
@given(st.sampled_from(GOLDEN_FRAMES), st.binary(min_size=1, max_size=40), st.integers(0, 60))
def test_spliced_frames_with_a_valid_crc_raise_only_decode_error(
    frame: bytes, junk: bytes, at: int
) -> None:
    # Bytes that pass the CRC but are garbage inside: exercises the parser, not the CRC.
    body = frame[:-2]
    at = min(at, len(body))
    body = body[:at] + junk + body[at + len(junk) :]
    data = body + codec.crc16(body).to_bytes(2, "big")
    _decode_or_decode_error(data)


@settings(max_examples=300, **ROBUST)
@given(messages, st.data())
def test_every_truncation_raises_decode_error(msg, data) -> None:
    assume(codec.encoded_size(msg) <= codec.MAX_FRAME_BYTES)
    frame = codec.encode(msg)
    cut = data.draw(st.integers(0, len(frame) - 1))
    with pytest.raises(codec.DecodeError):
        codec.decode(frame[:cut])


@settings(max_examples=250, **ROBUST)
@given(messages, st.booleans(), st.data())
def test_one_to_three_flipped_bits_raise_decode_error(msg, signed, data) -> None:
    assume(codec.encoded_size(msg) <= codec.MAX_FRAME_BYTES)
    key = GOLDEN_KEY if signed else None
    frame = bytearray(codec.encode(msg, key=key))
    nbits = len(frame) * 8
    flips = data.draw(st.sets(st.integers(0, nbits - 1), min_size=1, max_size=3))
    for bit in flips:
        frame[bit // 8] ^= 0x80 >> (bit % 8)
    with pytest.raises(codec.DecodeError):
        codec.decode(bytes(frame), key=key)
    with pytest.raises(codec.DecodeError):
        codec.decode(bytes(frame))


@pytest.mark.parametrize("vector", GOLDEN_VECTORS, ids=lambda v: v.name)
def test_every_single_and_double_bit_flip_of_a_golden_frame_is_detected(vector) -> None:
    frame = bytes.fromhex(vector.hex)
    nbits = len(frame) * 8
    as_int = int.from_bytes(frame, "big")
    positions = range(nbits)
    pairs = itertools.combinations(positions, 2) if nbits <= 400 else ()
    for flips in itertools.chain(((p,) for p in positions), pairs):
        flipped = as_int
        for p in flips:
            flipped ^= 1 << p
        with pytest.raises(codec.DecodeError):
            codec.decode(flipped.to_bytes(len(frame), "big"))


def test_non_bytes_input_raises_decode_error() -> None:
    for junk in (None, "11000000", 42, 3.5, [1, 2, 3], object()):
        with pytest.raises(codec.DecodeError):
            codec.decode(junk)  # type: ignore[arg-type]
