"""The vertex bit stream: widths, escapes, step order, and hand-built streams."""

from __future__ import annotations

import pytest

from codec import DecodeError
from codec.bits import (
    _best_width,
    _plan,
    _put_varlen,
    pack_polylines,
    polylines_bit_count,
    unpack_polylines,
    unzigzag,
    zigzag,
)


def _round_trip(polys, ox=0, oy=0):
    data = pack_polylines(polys, ox, oy)
    assert len(data) == (polylines_bit_count(polys, ox, oy) + 7) // 8
    back, used = unpack_polylines(data + b"\xff\xff", len(polys), ox, oy)
    assert used == len(data)
    assert back == [(c, list(x), list(y)) for c, x, y in polys]
    return data


def test_zigzag_maps_small_magnitudes_to_small_codes() -> None:
    assert [zigzag(d) for d in (0, -1, 1, -2, 2, -3)] == [0, 1, 2, 3, 4, 5]


def test_zigzag_round_trips_beyond_64_bits() -> None:
    for d in (2**63, -(2**63), 2**70 + 5, -(2**70) - 5):
        assert zigzag(d) >= 0
        assert unzigzag(zigzag(d)) == d


def test_best_width_escapes_a_lone_outlier_instead_of_widening() -> None:
    codes = [3, 5, 2, 6, 4, 1, 5, 3, 900]
    width, bits = _best_width(codes)
    assert width == 3  # 2**3 - 1 = 7 is the escape code
    assert bits == 9 * 3 + (4 + (900 + 1).bit_length())


def test_a_straight_front_is_coded_in_second_order() -> None:
    xs = [10 * i for i in range(20)]
    ys = [3 * i for i in range(20)]
    plan = _plan((False, xs, ys), 0, 0)
    assert plan[7] == 2  # residuals: the first step, then zeros
    _round_trip([(False, xs, ys)])


def test_streams_with_escapes_in_both_axes_and_many_polylines_round_trip() -> None:
    polys = [
        (True, [0, 3, 7, 900, 905, 903, -2000], [0, -4, 1, 2, 60000, 59990, 59980]),
        (False, [5], [-5]),
        (False, [1, 2], [3, 4]),
    ]
    _round_trip(polys, 7, -9)


def test_hand_built_stream_with_zero_widths_decodes() -> None:
    # K = 2, start (0, 0); widths 0 and 0, so the single step is two escapes: (+3, -2).
    acc = (0 << 11) | (0 << 10) | 1  # closed 0, order 1, count_m1 = 1
    acc = _put_varlen(_put_varlen(acc, 0), 0)
    acc = (acc << 10) | 0  # W_x = W_y = 0
    acc = _put_varlen(_put_varlen(acc, zigzag(3)), zigzag(-2))
    nbits = 12 + 5 + 5 + 10 + (4 + 3) + (4 + 3)
    pad = -nbits % 8
    data = (acc << pad).to_bytes((nbits + pad) // 8, "big")
    assert unpack_polylines(data, 1) == ([(False, [0, 3], [0, -2])], len(data))


def test_non_canonical_escape_and_order_two_with_two_vertices_are_rejected() -> None:
    acc = 1  # closed 0, order 1, K = 2
    acc = _put_varlen(_put_varlen(acc, 0), 0)
    acc = (acc << 10) | (2 << 5) | 2  # W = 2: escape code 3
    acc = (acc << 4) | 0b1101  # x escaped, y = 1
    acc = _put_varlen(acc, 1)  # an escaped 1 would have fitted the width
    nbits = 12 + 10 + 10 + 4 + 5 + 1
    pad = -nbits % 8
    with pytest.raises(DecodeError, match="fits the width"):
        unpack_polylines((acc << pad).to_bytes((nbits + pad) // 8, "big"), 1)
    header = (1 << 10 | 1) << 20  # order 2 with K = 2
    with pytest.raises(DecodeError, match="order 2"):
        unpack_polylines(header.to_bytes(4, "big"), 1)


def test_truncated_and_padded_streams_are_rejected() -> None:
    data = pack_polylines([(True, [0, 10, 20, 15], [0, 5, -5, 0])])
    for cut in range(len(data)):
        with pytest.raises(DecodeError):
            unpack_polylines(data[:cut], 1)
    nbits = polylines_bit_count([(True, [0, 10, 20, 15], [0, 5, -5, 0])])
    if nbits % 8:
        with pytest.raises(DecodeError, match="padding"):
            unpack_polylines(data[:-1] + bytes([data[-1] | 1]), 1)
