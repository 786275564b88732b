"""The optional 48-bit HMAC-SHA256 tag: signed frames verify; unsigned, altered or wrongly
keyed frames are rejected when a key is required."""

from __future__ import annotations

import pytest

import codec
from codec.golden import GOLDEN_VECTORS

MSG = GOLDEN_VECTORS[1].message
KEY = codec.AuthKey(3, b"team secret")


def _resign_crc(body: bytes) -> bytes:
    return body + codec.crc16(body).to_bytes(2, "big")


def test_signed_frame_round_trips_and_is_seven_bytes_longer() -> None:
    signed = codec.encode(MSG, key=KEY)
    assert len(signed) == len(codec.encode(MSG)) + 7
    assert signed[1] & 0x01  # the auth flag
    assert signed[-9] == KEY.key_id
    assert codec.decode(signed, key=KEY) == codec.decode(codec.encode(MSG))


def test_unsigned_frame_is_rejected_when_a_key_is_required() -> None:
    with pytest.raises(codec.DecodeError, match="not signed"):
        codec.decode(codec.encode(MSG), key=KEY)


def test_wrong_secret_with_the_same_key_id_is_rejected() -> None:
    signed = codec.encode(MSG, key=codec.AuthKey(3, b"another secret"))
    with pytest.raises(codec.DecodeError, match="tag mismatch"):
        codec.decode(signed, key=KEY)


def test_unknown_key_id_is_rejected() -> None:
    signed = codec.encode(MSG, key=codec.AuthKey(4, b"team secret"))
    with pytest.raises(codec.DecodeError, match="key id 4"):
        codec.decode(signed, key=KEY)


def test_altered_frame_with_a_recomputed_crc_is_rejected() -> None:
    signed = codec.encode(MSG, key=KEY)
    for index in range(len(signed) - 2):  # every byte of body, key id and tag
        body = bytearray(signed[:-2])
        body[index] ^= 0x10
        with pytest.raises(codec.DecodeError):
            codec.decode(_resign_crc(bytes(body)), key=KEY)


def test_stripping_the_tag_is_rejected() -> None:
    signed = codec.encode(MSG, key=KEY)
    body = bytearray(signed[:-9])
    body[1] &= ~0x01
    with pytest.raises(codec.DecodeError, match="not signed"):
        codec.decode(_resign_crc(bytes(body)), key=KEY)


def test_bare_secret_gets_a_derived_key_id_and_rotation_accepts_any_listed_key() -> None:
    signed = codec.encode(MSG, key=b"bare")
    assert signed[-9] == codec.key_id_of(b"bare")
    assert codec.decode(signed, key="bare") == codec.decode(signed, key=[KEY, b"bare"])
    with pytest.raises(codec.DecodeError):
        codec.decode(signed, key=[KEY])


def test_bad_key_argument_is_a_type_error() -> None:
    for bad in (42, b"", codec.AuthKey(300, b"x")):
        with pytest.raises(TypeError):
            codec.encode(MSG, key=bad)  # type: ignore[arg-type]


def test_authentication_failures_name_their_reason() -> None:
    cases = {
        "unsigned": codec.encode(MSG),
        "bad_tag": codec.encode(MSG, key=codec.AuthKey(3, b"another secret")),
    }
    cases["unknown key id"] = codec.encode(MSG, key=codec.AuthKey(4, b"team secret"))
    reasons = {}
    for name, frame in cases.items():
        with pytest.raises(codec.AuthError) as info:
            codec.decode(frame, key=KEY)
        reasons[name] = info.value.reason
        assert isinstance(info.value, codec.DecodeError)  # the decode contract still holds
    assert reasons == {"unsigned": "unsigned", "bad_tag": "bad_tag", "unknown key id": "bad_tag"}
    # a frame that is not a frame is no authentication failure
    bad_crc = bytearray(codec.encode(MSG, key=KEY))
    bad_crc[-1] ^= 1
    with pytest.raises(codec.DecodeError) as info:
        codec.decode(bytes(bad_crc), key=KEY)
    assert not isinstance(info.value, codec.AuthError)
