"""The swarm secret's file format (``codec.keys``): hex digits or the raw secret."""

from __future__ import annotations

import pytest

from codec.keys import KeyFileError, parse_key, read_key_file

SECRET = bytes(range(16))


def test_a_key_file_is_hex_digits_or_the_raw_secret():
    assert parse_key(b"  000102030405060708090a0b0c0d0e0f\n") == SECRET
    assert parse_key(b"\x00\xffnot hex\n") == b"\x00\xffnot hex\n"
    assert parse_key(b"abc") == b"abc"  # odd number of hex digits: a raw secret
    with pytest.raises(ValueError, match="empty"):
        parse_key(b" \n")


def test_reading_a_key_file_names_the_file_when_it_fails(tmp_path):
    path = tmp_path / "swarm.key"
    path.write_text(SECRET.hex() + "\n")
    assert read_key_file(path) == SECRET
    with pytest.raises(KeyFileError, match=r"missing\.key: cannot read it"):
        read_key_file(tmp_path / "missing.key")
    (tmp_path / "empty.key").write_text("\n")
    with pytest.raises(KeyFileError, match=r"empty\.key: the key is empty"):
        read_key_file(tmp_path / "empty.key")
