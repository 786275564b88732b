"""The CRC: its check value, and Hamming distance 4 at every frame length we allow."""

from __future__ import annotations

import numpy as np
import pytest

import codec


def test_crc16_ccitt_false_check_value() -> None:
    assert codec.crc16(b"123456789") == 0x29B1


def _single_bit_syndromes(nbytes: int) -> np.ndarray:
    """CRC difference caused by flipping each bit of an ``nbytes`` frame (CRC field included).

    The CRC is affine, so flipping a set of bits changes ``crc(body) ^ crc_field`` by the XOR
    of their single-bit differences, whatever the content: an error pattern goes undetected
    exactly when that XOR is zero.
    """
    body_bytes = nbytes - 2
    zero = codec.crc16(bytes(body_bytes))
    syndromes = []
    for bit in range(body_bytes * 8):
        body = bytearray(body_bytes)
        body[bit // 8] ^= 0x80 >> (bit % 8)
        syndromes.append(codec.crc16(bytes(body)) ^ zero)
    syndromes.extend(1 << (15 - b) for b in range(16))  # a flip in the CRC field itself
    return np.array(syndromes, dtype=np.uint16)


@pytest.mark.parametrize("nbytes", [36, 250, codec.MAX_FRAME_BYTES])
def test_every_one_to_three_bit_error_is_detected_at_our_lengths(nbytes: int) -> None:
    syn = _single_bit_syndromes(nbytes)
    assert np.all(syn != 0), "a 1-bit error would pass"
    assert len(np.unique(syn)) == len(syn), "a 2-bit error would pass"
    is_single = np.zeros(1 << 16, dtype=bool)
    is_single[syn] = True
    for i in range(len(syn) - 1):
        # A 3-bit error {i, j, k} passes iff syn[i] ^ syn[j] == syn[k] for some k.
        assert not is_single[syn[i] ^ syn[i + 1 :]].any(), "a 3-bit error would pass"
