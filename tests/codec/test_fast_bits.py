"""The fast bit stream (`codec.fast_bits`, `codec.fast_lanes`) against `codec.bits`: the same
bytes for every polyline, and for every stream either the reference's polylines or None
wherever the reference raises (truncations, long unary runs, bad escapes, bad padding, cells
outside the grid), so that `codec.frame` then runs the construct path and its error."""

from __future__ import annotations

import random
import sys
from itertools import pairwise

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from codec import bits, fast_bits, fast_lanes, fast_unpack
from codec.errors import DecodeError
from codec.fast_lanes import CELL_LIMIT, zigzag_residuals
from codec.grid import from_grid, max_cell
from tests.codec.strategies import ROBUST

#: The largest cell the codec accepts anywhere (gsd 1 mm).
MAX_CELL = max_cell(0.001)


def test_every_codec_cell_fits_the_lanes() -> None:
    assert MAX_CELL < CELL_LIMIT


@st.composite
def grid_polylines(draw, max_vertices: int = 300) -> tuple[bool, list[int], list[int]]:
    """Cells: short steps, the odd jump (escapes), now and then one beyond the tables."""
    n = draw(st.integers(1, max_vertices))
    small = draw(st.integers(0, 1 << draw(st.integers(0, 12))))
    jump = draw(st.sampled_from([0, 0.02, 0.3]))
    rng = random.Random(draw(st.integers(0, 2**32)))
    x = draw(st.integers(-MAX_CELL, MAX_CELL))
    y = draw(st.integers(-MAX_CELL, MAX_CELL))
    xs, ys = [x], [y]
    for _ in range(n - 1):
        reach = MAX_CELL if rng.random() < jump else small
        x = min(MAX_CELL, max(-MAX_CELL, x + rng.randint(-reach, reach)))
        y = min(MAX_CELL, max(-MAX_CELL, y + rng.randint(-reach, reach)))
        xs.append(x)
        ys.append(y)
    return draw(st.booleans()), xs, ys


def _reference_codes(cells: list[int]) -> list[int]:
    return bits._zigzag(bits._residuals([b - a for a, b in pairwise(cells)]))


def _flat(poly):
    closed, xs, ys = poly
    flat = [0] * (2 * len(xs))
    flat[0::2], flat[1::2] = xs, ys
    return closed, flat


@settings(max_examples=300, **ROBUST)
@given(st.lists(grid_polylines(), min_size=1, max_size=3), st.integers(-1000, 1000))
def test_pack_is_the_reference(polys, origin) -> None:
    expected = bits.pack_polylines(polys, origin, -origin)
    assert fast_bits.pack_polylines_fast([_flat(p) for p in polys], origin, -origin) == expected


@settings(max_examples=300, **ROBUST)
@given(grid_polylines(max_vertices=60))
def test_lane_residuals_are_the_reference(poly) -> None:
    _, xs, ys = poly
    if len(xs) < 2:
        return
    zs = zigzag_residuals(_flat(poly)[1])
    assert zs[0::2] == _reference_codes(xs)
    assert zs[1::2] == _reference_codes(ys)


def test_lane_residuals_at_the_extremes() -> None:
    xs = [MAX_CELL, -MAX_CELL, MAX_CELL, MAX_CELL, -MAX_CELL, 0]
    ys = [-MAX_CELL, MAX_CELL, -MAX_CELL, 0, 1, -1]
    zs = zigzag_residuals(_flat((False, xs, ys))[1])
    assert zs[0::2] == _reference_codes(xs)
    assert zs[1::2] == _reference_codes(ys)


def test_lane_residuals_of_a_longest_polyline_at_the_extremes() -> None:
    # 1024 vertices jumping between the grid's extremes: the largest steps and residuals
    # of either sign in every lane, next to small ones, on both axes
    rng = random.Random(5)
    pick = [-MAX_CELL, MAX_CELL, -MAX_CELL + 1, MAX_CELL - 1, 0, 1, -1]
    xs = [rng.choice(pick) for _ in range(bits.MAX_VERTICES)]
    ys = [rng.choice(pick) for _ in range(bits.MAX_VERTICES)]
    zs = zigzag_residuals(_flat((False, xs, ys))[1])
    assert zs[0::2] == _reference_codes(xs)
    assert zs[1::2] == _reference_codes(ys)


@pytest.mark.parametrize("jumps", [1, 4, 5, 40])
def test_longest_polylines_with_jumps_at_the_grid_limit_are_the_reference(jumps) -> None:
    # 1024 vertices at the edge of the grid (1 mm cells), short steps and a few jumps of 20 m
    # away from the edge and back: k within the tables, escapes patched into the table codes
    # (up to eight per axis; a jump makes two) or coded one by one, cells at the grid's limit
    rng = random.Random(jumps)
    n = bits.MAX_VERTICES
    far = set(rng.sample(range(1, n), jumps))
    xs, ys = [MAX_CELL], [-MAX_CELL]
    for i in range(1, n):
        jump = 20_000 if i in far else 0
        x = xs[-1] + rng.randint(-9, 9) + (-jump if xs[-1] > MAX_CELL - 10_000 else jump)
        y = ys[-1] + rng.randint(-9, 9) + (jump if ys[-1] < 10_000 - MAX_CELL else -jump)
        xs.append(max(-MAX_CELL, min(MAX_CELL, x)))
        ys.append(max(-MAX_CELL, min(MAX_CELL, y)))
    polys = [(True, xs, ys), (False, xs[:2], ys[:2]), (False, xs[:1], ys[:1])]
    expected = bits.pack_polylines(polys, MAX_CELL, -MAX_CELL)
    flat = [_flat(p) for p in polys]
    assert fast_bits.pack_polylines_fast(flat, MAX_CELL, -MAX_CELL) == expected
    assert _same_decode(expected, 3, MAX_CELL, -MAX_CELL, 0.001) is not None
    one_cell_more = bits.pack_polylines([(True, [c + 1 for c in xs], ys)], 0, 0)
    assert _reference(one_cell_more, 1, 0, 0, 0.001) is None
    assert fast_unpack.unpack_polylines_fast(one_cell_more, 1, 0, 0, 0.001) is None


codes = st.one_of(
    st.lists(st.integers(0, 300), min_size=1, max_size=80),
    st.lists(st.integers(0, 2**31 - 2), min_size=1, max_size=20),
    st.builds(
        lambda base, outliers: base + outliers,
        st.lists(st.integers(0, 40), min_size=1, max_size=60),
        st.lists(st.integers(0, 2**31 - 2), max_size=12),
    ),
)


@settings(max_examples=400, **ROBUST)
@given(codes)
def test_best_rice_is_the_reference(zs) -> None:
    assert fast_bits._best_rice(zs) == (bits._best_rice(zs)[0], max(zs))


@settings(max_examples=400, **ROBUST)
@given(
    st.one_of(
        st.lists(st.integers(0, 255), min_size=1, max_size=80),
        st.lists(st.integers(0, 15), min_size=1, max_size=300),
        st.builds(
            lambda base, outliers: base + outliers,
            st.lists(st.integers(0, 20), min_size=1, max_size=60),
            st.lists(st.integers(100, 255), max_size=4),
        ),
    )
)
def test_best_rice_of_bytes_is_the_reference(zs) -> None:
    assert fast_bits._best_rice_bytes(bytes(zs)) == (bits._best_rice(zs)[0], max(zs))


def test_lanes_say_when_every_code_is_a_byte() -> None:
    for xs, ys, small in (([0, 60, 0], [0, -64, 0], True), ([0, 0, 128], [0, 0, 0], False)):
        lanes, got = fast_lanes.zigzag_lanes(_flat((False, xs, ys))[1])
        codes = fast_lanes.lane_codes(lanes)
        assert got is small is (max(codes) < 256)
        if small:
            assert list(lanes[0::8]) == codes[0::2] == _reference_codes(xs)
            assert list(lanes[4::8]) == codes[1::2] == _reference_codes(ys)


def _reference(data: bytes, count: int, ox: int, oy: int, grid_m: float):
    try:
        cells, nbytes = bits.unpack_polylines(data, count, ox, oy)
        polylines = from_grid(cells, grid_m)
    except DecodeError:
        return None
    return [(p.points, p.closed) for p in polylines], nbytes


def _same_decode(data: bytes, count: int, ox: int, oy: int, grid_m: float) -> object:
    expected = _reference(data, count, ox, oy, grid_m)
    got = fast_unpack.unpack_polylines_fast(data, count, ox, oy, grid_m)
    if got is not None:
        assert got == expected
        assert repr(got) == repr(expected)  # True is not 1, 1.0 is not 1, -0.0 is not 0.0
    return got


@settings(max_examples=300, **ROBUST)
@given(
    st.lists(grid_polylines(), min_size=1, max_size=3),
    st.sampled_from([0.001, 0.004, 0.15, 1.0, 65.535]),
    st.binary(max_size=3),
)
def test_unpack_of_valid_streams_is_the_reference(polys, grid_m, tail) -> None:
    data = bits.pack_polylines(polys, 7, -3) + tail
    got = _same_decode(data, len(polys), 7, -3, grid_m)
    lim = max_cell(grid_m)
    inside = all(max(map(abs, p[1] + p[2])) <= lim for p in polys)
    plain_k = all(
        len(xs) == 1 or max(bits._best_rice(_reference_codes(c))[0] for c in (xs, ys)) <= 10
        for _, xs, ys in polys
    )
    if inside and plain_k:  # the fast path takes escapes and every cell the grid holds
        assert got is not None


@settings(max_examples=400, **ROBUST)
@given(st.lists(grid_polylines(max_vertices=40), min_size=1, max_size=2), st.data())
def test_unpack_of_damaged_streams_is_the_reference_or_declines(polys, data) -> None:
    stream = bytearray(bits.pack_polylines(polys, 0, 0))
    for at in data.draw(st.lists(st.integers(0, len(stream) - 1), max_size=3)):
        stream[at] ^= 1 << data.draw(st.integers(0, 7))
    cut = data.draw(st.integers(0, len(stream)))
    count = len(polys) + data.draw(st.integers(-1, 1))
    _same_decode(bytes(stream[:cut]), max(count, 0), 0, 0, 0.15)


@settings(max_examples=300, **ROBUST)
@given(st.binary(max_size=40), st.integers(0, 3))
def test_unpack_of_random_bytes_is_the_reference_or_declines(data, count) -> None:
    _same_decode(data, count, 0, 0, 0.004)


def _stream(bit_text: str) -> bytes:
    """Bits as written (a polyline header first), zero-padded to whole bytes."""
    bit_text += "0" * (-len(bit_text) % 8)
    return int(bit_text, 2).to_bytes(len(bit_text) // 8, "big")


#: open, 2 vertices, start (0, 0), k_x 0, k_y 0
_HEAD_K0 = "0" + "0000000001" + "00001" + "00001" + "0000" + "0000"
_BAD_STREAMS = {
    "truncated header": "0000",
    "truncated unary run": _HEAD_K0 + "111",
    "sixteen ones, no varlen": _HEAD_K0 + "1" * 16,
    "long unary run": _HEAD_K0 + "1" * 24 + "0" + "0",
    "non-canonical escape": _HEAD_K0 + "1" * 16 + "00010" + "0" + "0",
    "escape with B = 0": _HEAD_K0 + "1" * 16 + "00000" + "0",
    "escape beyond the data": _HEAD_K0 + "1" * 16 + "11111" + "0101",
    "varlen of B = 0": "0" + "0000000000" + "00000" + "00001",
    "non-zero padding": "0" + "0000000000" + "00001" + "00001" + "101",
}


@pytest.mark.parametrize("text", _BAD_STREAMS.values(), ids=_BAD_STREAMS.keys())
def test_malformed_streams_decline(text) -> None:
    data = _stream(text)
    assert _reference(data, 1, 0, 0, 0.15) is None
    assert fast_unpack.unpack_polylines_fast(data, 1, 0, 0, 0.15) is None


def test_a_canonical_escape_decodes_on_the_fast_path() -> None:
    z = 40  # k 0: 40 >> 0 >= 16, so it must escape
    text = _HEAD_K0 + "1" * 16 + bits._varlen_string(z) + "0"
    data = _stream(text)
    got = _same_decode(data, 1, 0, 0, 0.5)
    assert got is not None
    assert got[0][0][0] == ((0.0, 0.0), (bits.unzigzag(z) * 0.5, 0.0))


def test_a_vertex_just_outside_the_grid_declines() -> None:
    lim = max_cell(65.535)
    polys = [(False, [lim, lim + 1], [0, 0])]
    data = bits.pack_polylines(polys, 0, 0)
    assert _reference(data, 1, 0, 0, 65.535) is None
    assert fast_unpack.unpack_polylines_fast(data, 1, 0, 0, 65.535) is None
    ok = bits.pack_polylines([(False, [lim - 1, lim], [-lim, -lim])], 0, 0)
    assert _same_decode(ok, 1, 0, 0, 65.535) is not None


def test_lane_residuals_do_not_depend_on_the_host_byte_order(monkeypatch) -> None:
    # the lanes once came out through an array in the host's order, read from bytes written
    # in sys.byteorder: on a big-endian host, lane 0 (the first code) came out last
    xs, ys = [0, 3, -7, 100], [5, 5, 6, -2]
    expected = zigzag_residuals(_flat((False, xs, ys))[1])
    monkeypatch.setattr(sys, "byteorder", "big" if sys.byteorder == "little" else "little")
    fast_lanes._constants.cache_clear()
    assert zigzag_residuals(_flat((False, xs, ys))[1]) == expected
    assert expected[0::2] == _reference_codes(xs)
    assert expected[1::2] == _reference_codes(ys)


def _pairs(values: list[tuple[int, int]], kx: int, ky: int) -> list[tuple[str, str]]:
    """The steps' (x, y) codes as `codec.fast_unpack._code_pairs` splits them."""
    return [(bits._rice_string(bits.zigzag(a), kx), bits._rice_string(bits.zigzag(b), ky))
            for a, b in values]  # fmt: skip


@pytest.mark.parametrize("sign", [1, -1])
def test_predictor_table_at_its_reach_is_the_arithmetic(sign) -> None:
    # escapes of the largest magnitude the table path admits (at k = 6) drive |s| to its edge
    # (4 R + 3 at most, R = |r|), where a wrong index would read the other half of the table
    reach = fast_unpack._PREDICT_REACH
    r = (reach - 3) // 4
    assert fast_unpack._reach(6, r) <= reach < fast_unpack._reach(6, r + 1)
    values = [(sign * r, -sign * r)] * 60 + [(-sign * r, sign * (r - 1))] * 60
    pairs = _pairs(values, 6, 6)
    table = fast_unpack._points(pairs, 6, 6, 5, -5, 1.0, True)
    arithmetic = fast_unpack._points(pairs, 6, 6, 5, -5, 1.0, False)
    assert table is not None
    assert table == arithmetic
    assert table[1:] == (r, r)
    steps = [b[0] - a[0] for a, b in pairwise(table[0])]
    assert max(map(abs, steps)) >= reach - 8  # the walk reached the table's edge
    # and both are the reference's recurrence (codec.bits)
    assert [p[0] for p in table[0]] == [float(c) for c in bits._cells([a for a, _ in values], 5)]
    # one more and the table path declines (the caller then runs the arithmetic)
    wider = _pairs([(sign * (r + 1), 0), *values], 6, 6)
    assert fast_unpack._points(wider, 6, 6, 5, -5, 1.0, True) is None
    assert fast_unpack._points(wider, 6, 6, 5, -5, 1.0, False) is not None


def test_a_wide_escape_decodes_by_arithmetic_when_k_is_equal() -> None:
    # k_x = k_y: the code pairs are a single-pass zip, so the retry must split them again
    r = fast_unpack._PREDICT_REACH  # an escape this wide takes the arithmetic
    values = [(1, -1), (r, -2), (3, 3), (-r, 0), (0, 1)]
    text = "0" + format(len(values), "010b") + "00001" + "00001" + "0011" + "0011"
    text += "".join(a + b for a, b in _pairs(values, 3, 3))
    data = _stream(text)
    got = _same_decode(data, 1, 0, 0, 0.5)
    assert got is not None
    assert len(got[0][0][0]) == len(values) + 1
