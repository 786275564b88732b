"""Fast path of `codec.bits`: the same polyline bit stream, fewer Python operations per vertex.

Mirrors `codec.bits.pack_polylines` and `codec.bits.unpack_polylines` bit for bit:

* the residual predictor ``floor(3 d / 4)`` and zigzag come from precomputed tables indexed
  by the signed value (a list's negative indices wrap, so ``table[-3]`` works), instead of a
  Python expression per step;
* the Rice cost of each candidate k is the reference's closed form (`codec.bits._rice_cost`)
  with escapes counted by a C-level ``filter`` rather than a generator per code;
* decoding uses the reference's own regex tokenizer and code tables, then rebuilds the cells
  with two ``itertools.accumulate`` passes instead of a Python loop.

Anything outside the tables' range or the regex fast path returns the reference's result
(encode) or ``None`` (decode: the caller then runs the construct path, which raises or
decodes exactly as the reference does).
"""

from __future__ import annotations

from itertools import accumulate, repeat
from operator import add, rshift, sub

from codec.bits import (
    _TABLE_MAX_K,
    COUNT_BITS,
    ESCAPE_ONES,
    HEADER_BITS,
    LENGTH_BITS,
    MAX_VERTICES,
    RICE_BITS,
    GridPolyline,
    _code_strings,
    _code_values,
    _escaped_residuals,
    _pair_pattern,
    _rice_string,
    _varlen_string,
    pack_polylines,
)

__all__ = ["pack_polylines_fast", "unpack_polylines_fast"]

#: Steps and residuals with |value| below this go through the tables.
_TABLE_HALF = 1 << 15
#: floor(3 d / 4) for d in -_TABLE_HALF.._TABLE_HALF-1, indexed by d itself.
_PREDICT = [(3 * d) >> 2 for d in range(_TABLE_HALF)] + [
    (3 * d) >> 2 for d in range(-_TABLE_HALF, 0)
]
#: zigzag(r), indexed by r itself.
_ZIGZAG = [r + r for r in range(_TABLE_HALF)] + [-r - r - 1 for r in range(-_TABLE_HALF, 0)]
_predict = _PREDICT.__getitem__
_zigzag = _ZIGZAG.__getitem__
_K_MAX = (1 << RICE_BITS) - 1


#: A step inside the tables: |step| < this keeps every residual |s - floor(3 s'/4)| < 7/8 of
#: _TABLE_HALF. (A list index at or beyond _TABLE_HALF would land in the negative half of a
#: table and give a wrong value silently, not an IndexError: the bound is checked, not hoped.)
_STEP_LIMIT = _TABLE_HALF // 2


def _codes_of_axis(cells: list[int]) -> list[int]:
    """zigzag of the residuals of one axis (IndexError beyond the tables)."""
    steps = list(map(sub, cells[1:], cells))
    if max(steps) >= _STEP_LIMIT or min(steps) <= -_STEP_LIMIT:
        raise IndexError("a step beyond the tables")
    return [_zigzag(steps[0]), *map(_zigzag, map(sub, steps[1:], map(_predict, steps)))]


def _best_rice_fast(zs: list[int]) -> int:
    """`codec.bits._best_rice`'s k: same candidates, same costs, same tie rule."""
    top = max(zs)
    n = len(zs)
    b = ((sum(zs) - top) // (n - 1) if n > 1 else top).bit_length()
    best_k, best_bits = -1, 0
    for k in range(min(max(0, b - 2), _K_MAX), min(b, _K_MAX) + 1):
        bits = n * (k + 1) + sum(map(rshift, zs, repeat(k)))
        if top >> k >= ESCAPE_ONES:  # escaped codes cost 20 + bit_length(z + 1) instead
            for z in filter((ESCAPE_ONES << k).__le__, zs):
                bits += ESCAPE_ONES + 4 + (z + 1).bit_length() - (k + 1) - (z >> k)
        if best_k < 0 or bits < best_bits:
            best_k, best_bits = k, bits
    return best_k


def _rice_codes(zs: list[int], k: int) -> list[str]:
    table = _code_strings(k)
    try:
        return list(map(table.__getitem__, zs))
    except IndexError:  # an escape among them
        limit = ESCAPE_ONES << k
        return [table[z] if z < limit else _rice_string(z, k) for z in zs]


def pack_polylines_fast(polys: list[GridPolyline], ox: int = 0, oy: int = 0) -> bytes:
    """Exactly `codec.bits.pack_polylines(polys, ox, oy)`."""
    try:
        pieces = []
        for closed, xs, ys in polys:
            x0 = xs[0] - ox
            y0 = ys[0] - oy
            pieces.append(format((bool(closed) << COUNT_BITS) | (len(xs) - 1), "011b"))
            pieces.append(_varlen_string(x0 + x0 if x0 >= 0 else -x0 - x0 - 1))
            pieces.append(_varlen_string(y0 + y0 if y0 >= 0 else -y0 - y0 - 1))
            if len(xs) == 1:
                continue
            zx = _codes_of_axis(xs)
            zy = _codes_of_axis(ys)
            kx = _best_rice_fast(zx)
            ky = _best_rice_fast(zy)
            if kx > _TABLE_MAX_K or ky > _TABLE_MAX_K:
                return pack_polylines(polys, ox, oy)
            pieces.append(format((kx << RICE_BITS) | ky, "08b"))
            pieces.append("".join(map(add, _rice_codes(zx, kx), _rice_codes(zy, ky))))
    except IndexError:  # a step or residual beyond the tables
        return pack_polylines(polys, ox, oy)
    stream = "".join(pieces)
    nbits = len(stream)
    if not nbits:
        return b""
    pad = -nbits % 8
    return (int(stream, 2) << pad).to_bytes((nbits + pad) // 8, "big")


def _step(prev: int, r: int) -> int:
    return r + ((prev + prev + prev) >> 2)


def unpack_polylines_fast(
    data: bytes, count: int, ox: int = 0, oy: int = 0
) -> tuple[list[GridPolyline], int] | None:
    """`codec.bits.unpack_polylines(data, count, ox, oy)` when its regex fast path decodes
    every polyline; ``None`` otherwise (malformed data, parameters beyond the code tables,
    or codes the regex does not match), for the caller to run the reference."""
    total = len(data) * 8
    bits = format(int.from_bytes(data, "big"), f"0{total}b") if total else ""
    pos = 0
    out: list[GridPolyline] = []
    for _ in range(count):
        end = pos + HEADER_BITS
        if end > total:
            return None
        header = int(bits[pos:end], 2)
        starts = []
        pos = end
        for _axis in (0, 1):
            mid = pos + LENGTH_BITS
            if mid > total:
                return None
            b = int(bits[pos:mid], 2)
            pos = mid + b - 1
            if b == 0 or pos > total:
                return None
            starts.append(int("1" + bits[mid:pos], 2) - 1)
        zx0, zy0 = starts
        x0 = ((zx0 >> 1) ^ -(zx0 & 1)) + ox
        y0 = ((zy0 >> 1) ^ -(zy0 & 1)) + oy
        closed = bool(header >> COUNT_BITS)
        n = header & (MAX_VERTICES - 1)
        if n == 0:
            out.append((closed, [x0], [y0]))
            continue
        end = pos + 2 * RICE_BITS
        if end > total:
            return None
        params = int(bits[pos:end], 2)
        pos = end
        kx = params >> RICE_BITS
        ky = params & ((1 << RICE_BITS) - 1)
        if kx > _TABLE_MAX_K or ky > _TABLE_MAX_K:
            return None
        limit = min(total, pos + n * 2 * (ESCAPE_ONES + LENGTH_BITS + 31))
        pairs = _pair_pattern(kx, ky).findall(bits, pos, limit)
        if len(pairs) < n:
            return None
        del pairs[n:]
        cx, cy = zip(*pairs, strict=True)
        block = "".join(map(add, cx, cy))
        rx = list(map(_code_values(kx).get, cx))
        ry = list(map(_code_values(ky).get, cy))
        if not (
            bits.startswith(block, pos)
            and (None not in rx or _escaped_residuals(rx, cx, kx))
            and (None not in ry or _escaped_residuals(ry, cy, ky))
        ):
            return None
        pos += len(block)
        out.append(
            (
                closed,
                list(accumulate(accumulate(rx, _step), add, initial=x0)),
                list(accumulate(accumulate(ry, _step), add, initial=y0)),
            )
        )
    pad = -pos % 8
    if pad and "1" in bits[pos : pos + pad]:
        return None
    return out, (pos + pad) // 8
