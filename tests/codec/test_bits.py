"""The vertex bit stream: Rice parameters, escapes, the step predictor, hand-built streams."""

from __future__ import annotations

import pytest

from codec import DecodeError
from codec.bits import (
    ESCAPE_ONES,
    _best_rice,
    _plan,
    _put_varlen,
    _residuals,
    _rice_cost,
    _steps,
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


def _frame_bits(acc: int, nbits: int) -> bytes:
    pad = -nbits % 8
    return (acc << pad).to_bytes((nbits + pad) // 8, "big")


def test_zigzag_maps_small_magnitudes_to_small_codes() -> None:
    assert [zigzag(d) for d in (0, -1, 1, -2, 2, -3)] == [0, 1, 2, 3, 4, 5]


def test_zigzag_round_trips_beyond_64_bits() -> None:
    for d in (2**63, -(2**63), 2**70 + 5, -(2**70) - 5):
        assert zigzag(d) >= 0
        assert unzigzag(zigzag(d)) == d


def test_residuals_predict_three_quarters_of_the_previous_step_and_invert() -> None:
    steps = [8, 8, -5, -5, 0, 17, -1]
    # floor(3 * 8 / 4) = 6, floor(3 * -5 / 4) = -4 (floors towards minus infinity)
    assert _residuals(steps) == [8, 2, -11, -1, 4, 17, -13]
    assert list(_steps(_residuals(steps))) == steps


def test_rice_parameter_is_the_cheapest_candidate_and_escapes_a_lone_outlier() -> None:
    codes = [3, 5, 2, 6, 4, 1, 5, 3, 9000]
    k, bits = _best_rice(codes)
    assert bits == min(_rice_cost(codes, c, max(codes)) for c in range(k - 1, k + 2) if c >= 0)
    # 9000 >> k is at least 16 for every candidate: it is escaped, not coded in unary.
    assert 9000 >> k >= ESCAPE_ONES
    assert bits < 9 * (k + 1) + (9000 >> k)


def test_a_straight_front_costs_about_one_bit_per_axis_and_step() -> None:
    xs = [8 * i for i in range(20)]
    ys = [4 * i for i in range(20)]
    plan = _plan((False, xs, ys), 0, 0)
    # residuals after the first: 8 - 6 = 2 and 4 - 3 = 1, constant: small Rice codes
    assert plan[2] < 11 + 8 + 10 + 8 + 19 * 2 * 4
    _round_trip([(False, xs, ys)])


def test_streams_with_escapes_in_both_axes_and_many_polylines_round_trip() -> None:
    polys = [
        (True, [0, 3, 7, 900, 905, 903, -2000], [0, -4, 1, 2, 60000, 59990, 59980]),
        (False, [5], [-5]),
        (False, [1, 2], [3, 4]),
    ]
    _round_trip(polys, 7, -9)


def test_hand_built_stream_decodes() -> None:
    # K = 2, start (0, 0); k_x = 1, k_y = 0; the single step (+3, -2): zigzag 6 and 3.
    acc = (0 << 10) | 1  # closed 0, count_m1 = 1
    acc = _put_varlen(_put_varlen(acc, 0), 0)
    acc = (acc << 8) | (1 << 4) | 0
    acc = (acc << 5) | 0b11100  # 6 with k = 1: q = 3 -> 1110, low bit 0
    acc = (acc << 4) | 0b1110  # 3 with k = 0: q = 3 -> 1110
    nbits = 11 + 5 + 5 + 8 + 5 + 4
    data = _frame_bits(acc, nbits)
    assert unpack_polylines(data, 1) == ([(False, [0, 3], [0, -2])], len(data))


def test_hand_built_escape_decodes_and_a_non_canonical_escape_is_rejected() -> None:
    def stream(z: int) -> bytes:
        acc = 1  # closed 0, K = 2
        acc = _put_varlen(_put_varlen(acc, 0), 0)
        acc = (acc << 8) | (2 << 4) | 0  # k_x = 2, k_y = 0
        acc = _put_varlen((acc << ESCAPE_ONES) | ((1 << ESCAPE_ONES) - 1), z)
        acc = (acc << 1) | 0  # y: zigzag 0
        nbits = 11 + 10 + 8 + ESCAPE_ONES + 4 + (z + 1).bit_length() + 1
        return _frame_bits(acc, nbits)

    data = stream(zigzag(500))
    assert unpack_polylines(data, 1) == ([(False, [0, 500], [0, 0])], len(data))
    with pytest.raises(DecodeError, match="fits the Rice code"):
        unpack_polylines(stream(zigzag(5)), 1)  # 5 >> 2 < 16: not an outlier


def test_truncated_and_padded_streams_are_rejected() -> None:
    data = pack_polylines([(True, [0, 10, 20, 15], [0, 5, -5, 0])])
    for cut in range(len(data)):
        with pytest.raises(DecodeError):
            unpack_polylines(data[:cut], 1)
    nbits = polylines_bit_count([(True, [0, 10, 20, 15], [0, 5, -5, 0])])
    if nbits % 8:
        with pytest.raises(DecodeError, match="padding"):
            unpack_polylines(data[:-1] + bytes([data[-1] | 1]), 1)


def test_long_fronts_round_trip_with_one_escape_and_with_wide_rice_parameters() -> None:
    # A small-step front with one jump: table decoding with one escaped residual patched in.
    xs = [3 * i + (i % 5) for i in range(60)] + [5000 + i for i in range(30)]
    ys = [2 * i - (i % 3) for i in range(90)]
    plan = _plan((True, xs, ys), 0, 0)
    assert max(plan[3]) >> plan[5] >= ESCAPE_ONES
    _round_trip([(True, xs, ys)])
    # Steps of ~2**13 cells: k beyond the code tables, decoded bit by bit.
    xs = [9000 * i + 37 * (i % 7) for i in range(40)]
    ys = [-7000 * i for i in range(40)]
    assert _plan((False, xs, ys), 0, 0)[5] > 10
    _round_trip([(False, xs, ys)], 5, -5)


def test_a_long_unary_run_at_the_end_of_the_stream_is_truncation_not_an_escape():
    # 24 ones then a zero (k = 0) once passed for an escape of residual -15: the 5-bit
    # length field read 31, and the 30 bits it promised were not there
    from codec import bits as codec_bits

    stream = "0" + format(1, "010b") + "00001" * 2 + "0000" * 2 + "1" * 24 + "0" + "0"
    stream += "0" * (-len(stream) % 8)
    data = int(stream, 2).to_bytes(len(stream) // 8, "big")
    with pytest.raises(DecodeError, match="truncated"):
        codec_bits.unpack_polylines(data, 1)
