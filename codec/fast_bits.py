"""Fast path of `codec.bits`: the same polyline bit stream, fewer Python operations per vertex.

Mirrors `codec.bits.pack_polylines` bit for bit (`codec.fast_unpack` reads the stream back),
with both axes of a polyline interleaved (x0, y0, x1, y1, ...):

* the residual codes of a whole polyline come from lane arithmetic on one integer
  (`codec.fast_lanes`), not an expression per step;
* the Rice parameter of each axis (the same candidates, costs and tie rule as
  `codec.bits._best_rice`) comes from the lanes' bytes when every code is below 256 (C passes
  over bytes), else from one table of packed costs summed in one C-level pass per axis;
* the codes are looked up in the reference's code tables and joined in one pass, a few
  escapes found with C passes (``max``, ``index``) and patched in;
* the header, starts and Rice parameters of a polyline are written as one integer.

Rice parameters beyond the code tables (k > 10) take the reference, `codec.bits.pack_polylines`.
"""

from __future__ import annotations

from operator import getitem

from codec.bits import (
    _TABLE_MAX_K,
    COUNT_BITS,
    ESCAPE_ONES,
    HEADER_BITS,
    LENGTH_BITS,
    RICE_BITS,
    _code_strings,
    _rice_string,
    pack_polylines,
)
from codec.fast_lanes import lane_codes, zigzag_lanes

__all__ = ["FlatPolyline", "pack_polylines_fast"]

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
