"""Fast path of `codec.bits.unpack_polylines`: the same polyline bit stream read with fewer
Python operations per vertex (`codec.fast_bits` writes it).

The codes are split with one regex scan (without groups when k_x = k_y), then one loop over
the (x, y) code pairs undoes the predictor (floor(3 s / 4) from a table while the codes bound
|s|), reads any escape and builds the vertex tuples in metres; the cells' range check is
skipped where the codes bound them. A polyline's header, start offsets and Rice parameters
are read from one 96-bit window. Rice parameters beyond the code tables (k > 10) and
malformed data give None, so that the caller runs the construct path (which decodes or
raises exactly as the reference does).
"""

from __future__ import annotations

import re
from functools import lru_cache
from itertools import chain
from operator import itemgetter

from codec.bits import (
    _TABLE_MAX_K,
    COUNT_BITS,
    ESCAPE_ONES,
    HEADER_BITS,
    LENGTH_BITS,
    MAX_VERTICES,
    RICE_BITS,
    _code_values,
)
from codec.fast_bits import _ESCAPE_PREFIX, _VARLEN_AT
from codec.grid import max_cell

__all__ = ["unpack_polylines_fast"]


#: `_points` reads floor(3 s / 4) from a table for |s| <= this (Python's negative indices
#: give the negative half): beyond it, two operations per value.
_PREDICT_REACH = (1 << 12) - 1
_PREDICTED = [(3 * s) >> 2 for s in range(_PREDICT_REACH + 1)] + [
    (3 * s) >> 2 for s in range(-_PREDICT_REACH - 1, 0)
]


@lru_cache(maxsize=64)
def _pair_pattern(kx: int, ky: int) -> re.Pattern[str]:
    """One (x, y) pair of Rice codes (`_code`), one group each."""
    return re.compile(f"({_code(kx)})({_code(ky)})")


def _escaped(code: str, k: int) -> int:
    """The residual of an escape code (16 ones, then varlen(z)); KeyError unless it is one
    whole canonical escape (z >> k >= 16), as `codec.bits._escaped_residuals` decides."""
    b = int(code[ESCAPE_ONES:_VARLEN_AT], 2) if len(code) >= _VARLEN_AT else 0
    if not code.startswith(_ESCAPE_PREFIX) or b == 0 or len(code) != _VARLEN_AT + b - 1:
        raise KeyError(code)
    z = int("1" + code[_VARLEN_AT:], 2) - 1
    if z >> k < ESCAPE_ONES:
        raise KeyError(code)
    return (z >> 1) ^ -(z & 1)


def _points(pairs, kx: int, ky: int, x0: int, y0: int, grid_m: float, fast: bool):
    """The vertices (metres) from the cells x0, y0 and the (x, y) pairs of residual codes, and
    the largest |residual| of each axis's escapes (0 without any); None (``fast``: floor(3 s
    / 4) from `_PREDICTED`) where an escape could take a step beyond the table (`_reach`).
    KeyError for a malformed or non-canonical escape."""
    vx, vy = _code_values(kx), _code_values(ky)
    sx = sy = 0
    cx, cy = x0, y0
    points = [(x0 * grid_m, y0 * grid_m)]
    append = points.append
    wide_x = wide_y = 0
    if not fast:
        for a, b in pairs:
            try:
                rx = vx[a]
            except KeyError:
                rx = _escaped(a, kx)
                wide_x = max(wide_x, abs(rx))
            try:
                ry = vy[b]
            except KeyError:
                ry = _escaped(b, ky)
                wide_y = max(wide_y, abs(ry))
            sx = rx + (sx * 3 >> 2)  # floor(3 s / 4), negative s included
            sy = ry + (sy * 3 >> 2)
            cx += sx
            cy += sy
            append((cx * grid_m, cy * grid_m))
        return points, wide_x, wide_y
    predicted = _PREDICTED  # the same loop, floor(3 s / 4) read from the table
    for a, b in pairs:
        try:
            rx = vx[a]
        except KeyError:
            rx = _escaped(a, kx)
            wide_x = max(wide_x, abs(rx))
            if _reach(kx, wide_x) > _PREDICT_REACH:
                return None
        try:
            ry = vy[b]
        except KeyError:
            ry = _escaped(b, ky)
            wide_y = max(wide_y, abs(ry))
            if _reach(ky, wide_y) > _PREDICT_REACH:
                return None
        sx = rx + predicted[sx]
        sy = ry + predicted[sy]
        cx += sx
        cy += sy
        append((cx * grid_m, cy * grid_m))
    return points, wide_x, wide_y


def _reach(k: int, wide: int) -> int:
    """Largest |step| from codes at ``k`` whose escapes have |r| <= wide: a plain code has
    |r| <= 8 << k, and |r| <= R for every r gives |s| <= 4 R + 3 (s = r + floor(3 s' / 4))."""
    return 4 * max(8 << k, wide) + 3


def _bounded(start: int, steps: int, reach: int, lim: int) -> bool:
    """Every cell reached from ``start`` by ``steps`` steps within ±reach is within ±lim."""
    return abs(start) + steps * (reach + 1) <= lim


def _inside(points: list[tuple[float, float]], grid_m: float, lim: int) -> bool:
    """Every vertex's cell is within ±lim: ``c * grid_m`` is strictly increasing in the
    integer c (|c| < 2**51), so comparing metres compares cells."""
    lo, hi = -lim * grid_m, lim * grid_m
    for axis in (0, 1):
        values = list(map(itemgetter(axis), points))
        if min(values) < lo or max(values) > hi:
            return False
    return True


@lru_cache(maxsize=16)
def _code_pattern(k: int) -> re.Pattern[str]:
    """One Rice code at k, no group (`findall` then gives plain strings): for kx == ky."""
    return re.compile(_code(k))


def _code(k: int) -> str:
    varlen = "|".join(f"{b:05b}.{{{b - 1}}}" for b in range(1, 1 << LENGTH_BITS))
    return f"1{{0,{ESCAPE_ONES - 1}}}+0.{{{k}}}|1{{{ESCAPE_ONES}}}(?:{varlen})"


def _code_pairs(bits: str, pos: int, n: int, kx: int, ky: int) -> tuple[object, int] | None:
    """The n (x, y) code pairs from ``pos``, contiguous, and the bits they take; or None."""
    limit = min(len(bits), pos + n * 2 * (ESCAPE_ONES + LENGTH_BITS + 31))
    if kx == ky:
        codes = _code_pattern(kx).findall(bits, pos, limit)
        if len(codes) < 2 * n:
            return None
        del codes[2 * n :]
        block = "".join(codes)
        pairs = zip(codes[0::2], codes[1::2], strict=True)
    else:
        pairs = _pair_pattern(kx, ky).findall(bits, pos, limit)
        if len(pairs) < n:
            return None
        del pairs[n:]
        block = "".join(chain.from_iterable(pairs))
    if not bits.startswith(block, pos):  # the regex skipped bits: malformed
        return None
    return pairs, len(block)


#: Bits that hold a polyline's header, starts and Rice parameters: 11 + 2 (5 + 30) + 8 at most.
_HEAD_WINDOW = 96
_LENGTH_MASK = (1 << LENGTH_BITS) - 1
_RICE_MASK = (1 << RICE_BITS) - 1


def unpack_polylines_fast(
    data: bytes, count: int, ox: int, oy: int, grid_m: float
) -> tuple[list[tuple[tuple[tuple[float, float], ...], bool]], int] | None:
    """The polylines `codec.bits.unpack_polylines(data, count, ox, oy)` reads, as
    `codec.grid.from_grid(..., grid_m)` turns them into (points, closed), and the bytes read;
    ``None`` where the reference must decide (malformed data, a vertex outside the grid,
    Rice parameters beyond the code tables)."""
    total = len(data) * 8
    bits = format(int.from_bytes(data, "big"), f"0{total}b") if total else ""
    lim = max_cell(grid_m)
    pos = 0
    out = []
    for _ in range(count):
        # the header, both starts and the Rice parameters lie within the next 89 bits: read
        # them as one integer (zero bits past the data, checked against what was there)
        window = bits[pos : pos + _HEAD_WINDOW]
        if not window:
            return None
        head = int(window, 2) << (_HEAD_WINDOW - len(window))
        at = _HEAD_WINDOW - HEADER_BITS
        header = head >> at
        starts = []
        for _axis in (0, 1):
            at -= LENGTH_BITS
            b = (head >> at) & _LENGTH_MASK
            if b == 0:
                return None
            at -= b - 1
            starts.append(((head >> at) & ((1 << (b - 1)) - 1)) + (1 << (b - 1)) - 1)
        zx0, zy0 = starts
        x0 = ((zx0 >> 1) ^ -(zx0 & 1)) + ox
        y0 = ((zy0 >> 1) ^ -(zy0 & 1)) + oy
        closed = bool(header >> COUNT_BITS)
        n = header & (MAX_VERTICES - 1)
        if n == 0:
            if _HEAD_WINDOW - at > len(window) or abs(x0) > lim or abs(y0) > lim:
                return None
            pos += _HEAD_WINDOW - at
            out.append((((x0 * grid_m, y0 * grid_m),), closed))
            continue
        at -= 2 * RICE_BITS
        if _HEAD_WINDOW - at > len(window):
            return None
        pos += _HEAD_WINDOW - at
        kx = (head >> (at + RICE_BITS)) & _RICE_MASK
        ky = (head >> at) & _RICE_MASK
        if kx > _TABLE_MAX_K or ky > _TABLE_MAX_K:
            return None
        got = _code_pairs(bits, pos, n, kx, ky)
        if got is None:
            return None
        pairs, used = got
        pos += used
        fast = max(_reach(kx, 0), _reach(ky, 0)) <= _PREDICT_REACH
        try:
            got = _points(pairs, kx, ky, x0, y0, grid_m, fast)
            if got is None:  # a wide escape: again (the pairs may be single-pass), by arithmetic
                pairs = _code_pairs(bits, pos - used, n, kx, ky)[0]  # type: ignore[index]
                got = _points(pairs, kx, ky, x0, y0, grid_m, False)
        except KeyError:  # a malformed or non-canonical escape
            return None
        points, wide_x, wide_y = got
        reach_x, reach_y = _reach(kx, wide_x), _reach(ky, wide_y)
        if not (_bounded(x0, n, reach_x, lim) and _bounded(y0, n, reach_y, lim)) and not _inside(
            points, grid_m, lim
        ):
            return None
        out.append((tuple(points), closed))
    pad = -pos % 8
    if pad and "1" in bits[pos : pos + pad]:
        return None
    return out, (pos + pad) // 8
