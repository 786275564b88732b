"""Golden vectors, both ways, from the one table in codec.golden that SPEC.md quotes."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

import codec
from codec.golden import GOLDEN_KEY, GOLDEN_VECTORS, spec_section

SPEC = Path(codec.__file__).with_name("SPEC.md")


def _key(vector):
    return GOLDEN_KEY if vector.signed else None


@pytest.mark.parametrize("vector", GOLDEN_VECTORS, ids=lambda v: v.name)
def test_golden_message_encodes_to_its_bytes(vector) -> None:
    assert codec.encode(vector.message, key=_key(vector)).hex() == vector.hex
    assert codec.encoded_size(vector.message, key=_key(vector)) == len(vector.hex) // 2


@pytest.mark.parametrize("vector", GOLDEN_VECTORS, ids=lambda v: v.name)
def test_golden_bytes_decode_to_its_message(vector) -> None:
    data = bytes.fromhex(vector.hex)
    assert codec.decode(data, key=_key(vector)) == vector.message
    assert codec.decode(data) == vector.message  # a signed frame also reads without the key


def test_spec_quotes_exactly_the_golden_table() -> None:
    text = SPEC.read_text(encoding="utf-8")
    quoted = dict(re.findall(r"^\| `([a-z0-9-]+)` \| (?:yes|no) \| `([0-9a-f]+)` \|$", text, re.M))
    assert quoted == {v.name: v.hex for v in GOLDEN_VECTORS}
    assert spec_section() in text


def test_spec_quotes_the_golden_key() -> None:
    text = SPEC.read_text(encoding="utf-8")
    assert f"key id {GOLDEN_KEY.key_id}" in text
    assert GOLDEN_KEY.secret.decode() in text


@pytest.mark.parametrize(
    "vector", [v for v in GOLDEN_VECTORS if not v.signed], ids=lambda v: v.name
)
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
