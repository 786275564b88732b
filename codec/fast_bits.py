"""Fast path of `codec.bits`: the same polyline bit stream, fewer Python operations per vertex.

Mirrors `codec.bits.pack_polylines` and `codec.bits.unpack_polylines` bit for bit, with both
axes of a polyline interleaved (x0, y0, x1, y1, ...):

* the residual codes of a whole polyline come from lane arithmetic on one integer
  (`codec.fast_lanes`), not an expression per step;
* the Rice parameter of each axis (the same candidates, costs and tie rule as
  `codec.bits._best_rice`) comes from the lanes' bytes when every code is below 256 (C passes
  over bytes), else from one table of packed costs summed in one C-level pass per axis;
* the codes are looked up in the reference's code tables and joined in one pass, a few
  escapes found with C passes (``max``, ``index``) and patched in;
* the header, starts and Rice parameters of a polyline are written as one integer and read
  from one 96-bit window;
* decoding splits the codes with one regex scan (without groups when k_x = k_y), then one
  loop over the (x, y) code pairs undoes the predictor (floor(3 s / 4) from a table while
  the codes bound |s|), reads any escape and builds the vertex tuples in metres; the cells'
  range check is skipped where the codes bound them.

Rice parameters beyond the code tables (k > 10) and malformed data take the reference:
`codec.bits.pack_polylines` for encoding; for decoding, None, so that the caller runs the
construct path (which decodes or raises exactly as the reference does).
"""

from __future__ import annotations

import re
from functools import lru_cache
from itertools import chain
from operator import getitem, itemgetter

from codec.bits import (
    _TABLE_MAX_K,
    COUNT_BITS,
    ESCAPE_ONES,
    HEADER_BITS,
    LENGTH_BITS,
    MAX_VERTICES,
    RICE_BITS,
    _code_strings,
    _code_values,
    _rice_string,
    pack_polylines,
)
from codec.fast_lanes import lane_codes, zigzag_lanes
from codec.grid import max_cell

__all__ = ["FlatPolyline", "pack_polylines_fast", "unpack_polylines_fast"]

#: (closed, cells): both axes interleaved, x0, y0, x1, y1, ...
FlatPolyline = tuple[bool, list[int]]

_K_MAX = (1 << RICE_BITS) - 1
#: Bits per candidate in a packed cost: 1024 codes of at most 51 bits each stay below 2**16.
_COST_BITS = 21
_COST_MASK = (1 << _COST_BITS) - 1
#: Smallest candidate k with a packed cost table (its table has 16 << (k + 2) entries).
_COST_MAX_K = _TABLE_MAX_K - 2
_ESCAPE_PREFIX = "1" * ESCAPE_ONES
_VARLEN_AT = ESCAPE_ONES + LENGTH_BITS


def _rice_bits(z: int, k: int) -> int:
    """Bits of rice(z, k), escapes included (as `codec.bits._rice_cost` counts them)."""
    q = z >> k
    return k + 1 + q if q < ESCAPE_ONES else ESCAPE_ONES + 4 + (z + 1).bit_length()


def _packed_costs(k: int) -> list[int]:
    """For every z below 16 << (k + 2): its Rice bits at k, k + 1 and k + 2, packed in
    `_COST_BITS`-bit fields (k + j in field j), so that one sum gives all three totals."""
    table = _PACKED[k]
    if table is None:
        table = _PACKED[k] = [
            sum(_rice_bits(z, k + j) << (_COST_BITS * j) for j in range(3))
            for z in range(ESCAPE_ONES << (k + 2))
        ]
    return table


_PACKED: list[list[int] | None] = [None] * (_COST_MAX_K + 1)


#: More outliers than this in one axis: the per-value loops are cheaper than finding them.
_MAX_OUTLIERS = 8


def _outliers(lane: list[int], limit: int, top: int) -> dict[int, int] | None:
    """{index: value} of the values >= limit in ``lane`` (``top`` = max(lane)), each set to 0
    there, found with C passes; None if there are more than `_MAX_OUTLIERS`."""
    found: dict[int, int] = {}
    while top >= limit:
        if len(found) == _MAX_OUTLIERS:
            return None
        at = lane.index(top)
        found[at] = top
        lane[at] = 0
        top = max(lane)
    return found


def _best_rice(zs: list[int]) -> tuple[int, int]:
    """`codec.bits._best_rice`'s k (same candidates, same costs, same tie rule), and max(zs)."""
    top = max(zs)
    n = len(zs)
    b = ((sum(zs) - top) // (n - 1) if n > 1 else top).bit_length()
    lo, hi = min(max(0, b - 2), _K_MAX), min(b, _K_MAX)
    if lo == hi:
        return lo, top
    costs = None
    if lo <= _COST_MAX_K:
        table = _packed_costs(lo)
        if top < len(table):
            packed = sum(map(table.__getitem__, zs))
            c0, c1 = packed & _COST_MASK, (packed >> _COST_BITS) & _COST_MASK
            if hi == lo + 1:
                return (lo + 1 if c1 < c0 else lo), top
            c2 = packed >> 2 * _COST_BITS
            return (lo + 2 if c2 < min(c0, c1) else lo + 1 if c1 < c0 else lo), top
        lane = zs.copy()
        big = _outliers(lane, len(table), top)
        if big is not None:
            # beyond the table every candidate escapes, with the same bits at each k
            packed = sum(map(table.__getitem__, lane))
            costs = [
                ((packed >> (_COST_BITS * j)) & _COST_MASK)
                + sum(_rice_bits(z, lo + j) - _rice_bits(0, lo + j) for z in big.values())
                for j in range(hi - lo + 1)
            ]
    if costs is None:
        costs = [sum(_rice_bits(z, k) for z in zs) for k in range(lo, hi + 1)]
    return lo + costs.index(min(costs)), top


#: Byte z -> bit j of z, z >> k, and the bits of rice(z, k), for `bytes.translate`.
_BIT = [bytes((z >> j) & 1 for z in range(256)) for j in range(8)]
_SHIFTED = [bytes(z >> k for z in range(256)) for k in range(9)]
_BYTE_COSTS = [bytes(_rice_bits(z, k) for z in range(256)) for k in range(9)]


def _best_rice_bytes(zs: bytes) -> tuple[int, int]:
    """`_best_rice`'s k and max(zs) for codes below 256 given as bytes, with C passes only
    (``max``, ``sum``, then ``translate`` and ``count`` or ``sum``).

    Without escapes the cost at k is n (k + 1) + S_k, S_k = sum(z >> k), and
    S_(k+1) = (S_k - #{z: bit k of z set}) / 2. With one at some candidate, each candidate's
    cost is the sum of a byte table of costs."""
    top = max(zs)
    n = len(zs)
    total = sum(zs)
    b = ((total - top) // (n - 1) if n > 1 else top).bit_length()
    lo, hi = max(0, b - 2), b  # b <= 8: no clipping at 15
    if lo == hi:
        return lo, top
    if top >= ESCAPE_ONES << lo:
        costs = [sum(zs.translate(_BYTE_COSTS[k])) for k in range(lo, hi + 1)]
        return lo + costs.index(min(costs)), top
    s = sum(zs.translate(_SHIFTED[lo])) if lo else total
    best_k, best_bits = lo, n * (lo + 1) + s
    for k in range(lo + 1, hi + 1):
        s = (s - zs.translate(_BIT[k - 1]).count(1)) >> 1
        bits = n * (k + 1) + s
        if bits < best_bits:
            best_k, best_bits = k, bits
    return best_k, top


def _codes(zs: list[int], kx: int, ky: int, top_x: int, top_y: int) -> str:
    """The Rice codes of interleaved x and y values (largest top_x and top_y), joined."""
    n = len(zs) // 2
    tables = [_code_strings(kx), _code_strings(ky)]
    if top_x < ESCAPE_ONES << kx and top_y < ESCAPE_ONES << ky:
        return "".join(map(getitem, tables * n, zs))
    plain = zs.copy()  # the escapes replaced by 0, then their codes patched in
    escaped = {}
    for axis, k, top in ((0, kx, top_x), (1, ky, top_y)):
        if top < ESCAPE_ONES << k:
            continue
        found = _outliers(zs[axis::2], ESCAPE_ONES << k, top)
        if found is None:
            return "".join(map(_rice_string, zs, [kx, ky] * n))
        for i, z in found.items():
            plain[2 * i + axis] = 0
            escaped[2 * i + axis] = _rice_string(z, k)
    codes = list(map(getitem, tables * n, plain))
    for i, code in escaped.items():
        codes[i] = code
    return "".join(codes)


def pack_polylines_fast(polys: list[FlatPolyline], ox: int = 0, oy: int = 0) -> bytes:
    """Exactly `codec.bits.pack_polylines` of the same polylines (axes interleaved here).

    Every cell must lie within ±`codec.fast_lanes.CELL_LIMIT` (the codec's cells always do:
    the caller has checked them against `codec.grid.max_cell`)."""
    stream = nbits = 0
    for closed, flat in polys:
        n = len(flat) // 2 - 1
        x0 = flat[0] - ox
        y0 = flat[1] - oy
        # closed, count_m1 and the two varlen starts as one integer: B = bit_length(z + 1)
        # in 5 bits, then the B - 1 bits of z + 1 below its leading one
        x1 = (x0 + x0 if x0 >= 0 else -x0 - x0 - 1) + 1
        y1 = (y0 + y0 if y0 >= 0 else -y0 - y0 - 1) + 1
        bx, by = x1.bit_length(), y1.bit_length()
        head = ((bool(closed) << COUNT_BITS | n) << LENGTH_BITS | bx) << (bx - 1)
        head = ((head | (x1 ^ (1 << (bx - 1)))) << LENGTH_BITS | by) << (by - 1)
        head |= y1 ^ (1 << (by - 1))
        width = HEADER_BITS + 2 * LENGTH_BITS - 2 + bx + by
        if not n:
            stream = stream << width | head
            nbits += width
            continue
        lanes, small = zigzag_lanes(flat)
        zs = lane_codes(lanes)
        if small:
            kx, top_x = _best_rice_bytes(lanes[0::8])
            ky, top_y = _best_rice_bytes(lanes[4::8])
        else:
            kx, top_x = _best_rice(zs[0::2])
            ky, top_y = _best_rice(zs[1::2])
        if kx > _TABLE_MAX_K or ky > _TABLE_MAX_K:
            return _reference(polys, ox, oy)
        codes = _codes(zs, kx, ky, top_x, top_y)
        head = head << 2 * RICE_BITS | kx << RICE_BITS | ky
        width += 2 * RICE_BITS
        stream = (stream << width | head) << len(codes) | int(codes, 2)
        nbits += width + len(codes)
    if not nbits:
        return b""
    pad = -nbits % 8
    return (stream << pad).to_bytes((nbits + pad) // 8, "big")


def _reference(polys: list[FlatPolyline], ox: int, oy: int) -> bytes:
    return pack_polylines([(closed, flat[0::2], flat[1::2]) for closed, flat in polys], ox, oy)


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
