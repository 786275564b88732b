"""The step tables of `codec.fast_pairs`: the stream and the decoded polylines do not depend on
what the tables hold (empty, full, or capped), and the tables stop growing at their cap."""

from __future__ import annotations

import random

import pytest
from hypothesis import given, settings

from codec import bits, fast_bits, fast_pairs
from codec.fast_lanes import zigzag_residuals
from tests.codec.strategies import ROBUST
from tests.codec.test_fast_bits import _flat, _same_decode, grid_polylines


@pytest.fixture
def fresh_tables():
    """Empty tables before and after the test (the module's tables are process-wide)."""
    fast_pairs.pair_codes.cache_clear()
    fast_pairs.pair_residuals.cache_clear()
    yield
    fast_pairs.pair_codes.cache_clear()
    fast_pairs.pair_residuals.cache_clear()


def _walk(n: int, reach: int, seed: int) -> tuple[bool, list[int], list[int]]:
    rng = random.Random(seed)
    xs, ys = [0], [0]
    for _ in range(n - 1):
        xs.append(xs[-1] + rng.randint(-reach, reach))
        ys.append(ys[-1] + rng.randint(-reach, reach))
    return True, xs, ys


def _round_trip(polys) -> None:
    expected = bits.pack_polylines(polys, 3, -4)
    assert fast_bits.pack_polylines_fast([_flat(p) for p in polys], 3, -4) == expected
    assert _same_decode(expected, len(polys), 3, -4, 0.15) is not None


@pytest.mark.parametrize("cap", [0, 1, 5])
def test_capped_tables_give_the_same_streams(fresh_tables, monkeypatch, cap) -> None:
    monkeypatch.setattr(fast_pairs, "MAX_ENTRIES", cap)
    polys = [_walk(300, 40, 1), _walk(50, 3, 2)]
    for _ in range(2):  # the second time from whatever the first left in the tables
        _round_trip(polys)
    for closed, xs, ys in polys:
        kx, ky = _ks(closed, xs, ys)
        for table in (fast_pairs.pair_codes(kx, ky), fast_pairs.pair_residuals(kx, ky)):
            assert len(table) == cap  # filled up to the cap, not beyond


def test_tables_hold_plain_steps_only(fresh_tables) -> None:
    # one jump of 5000 cells: escapes on both axes, which are coded and read but not kept
    closed, xs, ys = _walk(40, 2, 3)
    xs[20:] = [x + 5000 for x in xs[20:]]
    ys[20:] = [y - 5000 for y in ys[20:]]
    _round_trip([(closed, xs, ys)])
    zs = zigzag_residuals(_flat((closed, xs, ys))[1])
    kx, ky = _ks(closed, xs, ys)
    assert max(zs[0::2]) >= 16 << kx and max(zs[1::2]) >= 16 << ky  # the jump escapes
    codes, residuals = fast_pairs.pair_codes(kx, ky), fast_pairs.pair_residuals(kx, ky)
    assert 0 < len(codes) < 39 and 0 < len(residuals) < 39
    assert all(key & 0xFFFFFFFF < 16 << kx and key >> 32 < 16 << ky for key in codes)
    assert not any(token.startswith("1" * 16) for token in residuals)
    assert sorted(codes.values()) == sorted(residuals)


def _ks(closed: bool, xs: list[int], ys: list[int]) -> tuple[int, int]:
    """The Rice parameters the encoder takes for the polyline."""
    zs = zigzag_residuals(_flat((closed, xs, ys))[1])
    return fast_bits._best_rice(zs[0::2])[0], fast_bits._best_rice(zs[1::2])[0]


@settings(max_examples=100, **ROBUST)
@given(grid_polylines(max_vertices=80))
def test_streams_from_empty_tables_are_the_reference(poly) -> None:
    fast_pairs.pair_codes.cache_clear()
    fast_pairs.pair_residuals.cache_clear()
    expected = bits.pack_polylines([poly], 0, 0)
    assert fast_bits.pack_polylines_fast([_flat(poly)], 0, 0) == expected
    _same_decode(expected, 1, 0, 0, 0.001)
