"""Golden vectors from the one table in codec.golden: both ways, on both paths, and SPEC.md
holds exactly their rendering."""

from __future__ import annotations

import pytest

import codec
from codec import reference
from codec.golden import (
    ACCEPT_VECTORS,
    ALL_VECTORS,
    DERIVED_SECRET,
    GOLDEN_KEY,
    REJECT_VECTORS,
)
from codec.spec_vectors import BEGIN, END, SPEC, spec_section


@pytest.mark.parametrize("vector", ALL_VECTORS, ids=lambda v: v.name)
def test_golden_message_encodes_to_its_bytes(vector) -> None:
    assert codec.encode(vector.message, key=vector.key).hex() == vector.hex
    assert reference.encode(vector.message, key=vector.key).hex() == vector.hex
    assert codec.encoded_size(vector.message, key=vector.key) == len(vector.hex) // 2


@pytest.mark.parametrize("vector", ALL_VECTORS, ids=lambda v: v.name)
def test_golden_bytes_decode_to_its_message(vector) -> None:
    data = bytes.fromhex(vector.hex)
    assert codec.decode(data, key=vector.key) == vector.message
    assert reference.decode(data, key=vector.key) == vector.message
    assert codec.decode(data) == vector.message  # a signed frame also reads without the key


def test_the_derived_key_id_is_the_first_byte_of_the_hash() -> None:
    import hashlib

    (vector,) = [v for v in ALL_VECTORS if v.secret is not None]
    frame = bytes.fromhex(vector.hex)
    expected = hashlib.sha256(b"emberline key id" + DERIVED_SECRET).digest()[0]
    assert frame[-9] == expected == codec.key_id_of(DERIVED_SECRET) == 68
    assert codec.encode(vector.message, key=DERIVED_SECRET.decode()) == frame  # str: UTF-8
    assert codec.decode(frame, key=codec.AuthKey(68, DERIVED_SECRET)) == vector.message
    with pytest.raises(codec.AuthError, match="key id 68"):
        codec.decode(frame, key=GOLDEN_KEY)


@pytest.mark.parametrize("vector", ACCEPT_VECTORS, ids=lambda v: v.name)
def test_accepted_frames_decode_but_are_not_what_the_encoder_writes(vector) -> None:
    data = bytes.fromhex(vector.hex)
    assert codec.decode(data) == reference.decode(data) == vector.message
    assert codec.encode(vector.message) != data


@pytest.mark.parametrize("vector", REJECT_VECTORS, ids=lambda v: v.name)
def test_rejected_frames_raise_the_named_error(vector) -> None:
    data = bytes.fromhex(vector.hex)
    if vector.name != "reject-bad-crc":  # the others reach the check they are about
        assert codec.crc16(data[:-2]) == int.from_bytes(data[-2:], "big")
    for decode in (codec.decode, reference.decode):
        with pytest.raises(codec.DecodeError) as info:
            decode(data, key=vector.key)
        assert type(info.value) is vector.error
        assert vector.fragment in str(info.value)
        assert getattr(info.value, "reason", None) == vector.reason


def test_vector_names_are_unique() -> None:
    names = [v.name for v in (*ALL_VECTORS, *ACCEPT_VECTORS, *REJECT_VECTORS)]
    assert len(names) == len(set(names))


def test_spec_holds_exactly_the_rendered_vectors() -> None:
    text = SPEC.read_text(encoding="utf-8")
    assert text.count(BEGIN) == text.count(END) == 1
    section = BEGIN + text.split(BEGIN, 1)[1].split(END, 1)[0] + END
    assert section == spec_section(), "run: python -m codec.golden --write"


def test_spec_quotes_the_golden_key() -> None:
    text = SPEC.read_text(encoding="utf-8")
    assert f"key id {GOLDEN_KEY.key_id}" in text
    assert GOLDEN_KEY.secret.decode() in text


@pytest.mark.parametrize("vector", [v for v in ALL_VECTORS if not v.signed], ids=lambda v: v.name)
def test_declared_layout_and_its_compiled_form_agree_on_golden_vectors(vector) -> None:
    from codec import frame
    from codec.layout import FLAG_EXTENSION

    layout, fields = frame._fields(vector.message)
    fields["flags"] = FLAG_EXTENSION if fields["extension"] else 0
    declared = layout.defersubcon  # the construct Struct before .compile()
    body = bytes.fromhex(vector.hex)[:-2]
    assert declared.build(fields) == body
    convert = frame._LAYOUTS[body[0] & 0x0F][1]
    assert convert(declared.parse(body)) == convert(layout.parse(body)) == vector.message
