"""Delta-coded vertex arrays, Rice-coded and bit-packed with a plain integer accumulator.

Works in grid units (integers: cell indices relative to an anchor cell); the metre conversion
lives in `codec.layout`. The stream layout, per polyline, most significant bit first::

    closed     1 bit
    count_m1   10 bits          K - 1, so K = 1..1024 vertices
    start_x    varlen           zigzag(x_0)   (cells from the anchor)
    start_y    varlen           zigzag(y_0)
    if K > 1:
      rice_x   4 bits           k_x, the Rice parameter of the x residuals
      rice_y   4 bits           k_y
      K-1 times: rice(zigzag(rx_i), k_x), then rice(zigzag(ry_i), k_y)

then zero bits up to the next byte boundary. The residuals predict each step from the
previous one: with d_i = x_i - x_{i-1} (i = 1..K-1), r_1 = d_1 and
r_i = d_i - floor(3 * d_{i-1} / 4). ``rice(z, k)``: q = z >> k; when q < 16, q one bits, a
zero bit, then the k low bits of z; otherwise (an outlier step) 16 one bits, then varlen(z).
``varlen(z)`` is B = bit_length(z + 1) in 5 bits followed by the B - 1 bits of z + 1 below
its leading one: 4 + B bits, for 0 <= z <= 2**31 - 2 (B at most 31).

The Rice parameters are chosen per polyline and per axis to minimise the bit count (among the
candidates of `_best_rice`). Consecutive segments of a simplified fire front tend to be alike
but shorter or longer, so three quarters of the previous step predicts the next one better
than none or all of it, and the residuals are near-geometric, which is what Rice codes fit.
"""

from __future__ import annotations

import re
from functools import lru_cache
from itertools import accumulate, repeat
from operator import add, rshift, sub

from codec.errors import DecodeError

__all__ = [
    "COUNT_BITS",
    "MAX_VERTICES",
    "GridPolyline",
    "pack_polylines",
    "polylines_bit_count",
    "unpack_polylines",
    "unzigzag",
    "zigzag",
]

COUNT_BITS = 10
#: closed (1 bit), count_m1
HEADER_BITS = 1 + COUNT_BITS
MAX_VERTICES = 1 << COUNT_BITS
RICE_BITS = 4
LENGTH_BITS = 5
#: A quotient of this many one bits marks an escape (the value follows as a varlen).
ESCAPE_ONES = 16
_ESCAPE = (1 << ESCAPE_ONES) - 1

#: (closed, xs, ys): vertex cells.
GridPolyline = tuple[bool, list[int], list[int]]


def zigzag(d: int) -> int:
    """Map a signed integer to an unsigned one: 0, -1, 1, -2, ... -> 0, 1, 2, 3, ..."""
    return (d << 1) ^ -(d < 0)


def unzigzag(z: int) -> int:
    """Inverse of `zigzag`."""
    return (z >> 1) ^ -(z & 1)


def _zigzag(values) -> list[int]:
    return [d + d if d >= 0 else -d - d - 1 for d in values]


def _residuals(steps: list[int]) -> list[int]:
    """r_1 = d_1, r_i = d_i - floor(3 d_{i-1} / 4) (``>> 2`` floors for negatives too)."""
    return [steps[0], *map(sub, steps[1:], [(d + d + d) >> 2 for d in steps[:-1]])]


def _steps(residuals) -> accumulate:
    """Inverse of `_residuals`."""
    return accumulate(residuals, lambda prev, r: r + ((prev + prev + prev) >> 2))


def _cells(residuals: list[int], start: int) -> list[int]:
    """Cells from the start cell and the residuals (`_steps`, then the running sum)."""
    step = 0
    cell = start
    out = [start]
    append = out.append
    for r in residuals:
        step = r + ((step + step + step) >> 2)
        cell += step
        append(cell)
    return out


def _rice_cost(zs: list[int], k: int, top: int) -> int:
    """Bits of ``rice(z, k)`` for every z in zs (``top`` = max(zs))."""
    if top >> k < ESCAPE_ONES:
        return len(zs) * (k + 1) + sum(map(rshift, zs, repeat(k)))
    return sum(
        k + 1 + (z >> k) if z >> k < ESCAPE_ONES else ESCAPE_ONES + 4 + (z + 1).bit_length()
        for z in zs
    )


def _best_rice(zs: list[int]) -> tuple[int, int]:
    """The Rice parameter k and its bit count: the cheapest of k = B - 2, B - 1, B (clipped
    to 0..15), B = bit_length of the mean of zs without its largest element, rounded down
    (of that element alone when there is one); ties go to the smaller k.

    For a geometric distribution of mean m the best k is near log2(m) - 0.5, so the three
    candidates bracket it; trying all sixteen would cost five times as much for the same
    result on the benchmark's fronts.
    """
    top = max(zs)
    n = len(zs)
    # The mean without the largest code, so that one outlier (a jump across a gap) is
    # escaped instead of raising k for every step.
    b = ((sum(zs) - top) // (n - 1) if n > 1 else top).bit_length()
    best_k, best_bits = -1, 0
    k_max = (1 << RICE_BITS) - 1
    for k in range(min(max(0, b - 2), k_max), min(b, k_max) + 1):
        bits = _rice_cost(zs, k, top)
        if best_k < 0 or bits < best_bits:
            best_k, best_bits = k, bits
    return best_k, best_bits


def _plan(
    poly: GridPolyline, ox: int, oy: int
) -> tuple[int, int, int, list[int], list[int], int, int]:
    """Codes and Rice parameters of one polyline: (sx, sy, bits, zx, zy, kx, ky)."""
    _, xs, ys = poly
    x0 = xs[0] - ox
    y0 = ys[0] - oy
    sx = x0 + x0 if x0 >= 0 else -x0 - x0 - 1
    sy = y0 + y0 if y0 >= 0 else -y0 - y0 - 1
    bits = HEADER_BITS + 8 + (sx + 1).bit_length() + (sy + 1).bit_length()
    if len(xs) == 1:
        return sx, sy, bits, [], [], 0, 0
    zx = _zigzag(_residuals(list(map(sub, xs[1:], xs))))
    zy = _zigzag(_residuals(list(map(sub, ys[1:], ys))))
    kx, bx = _best_rice(zx)
    ky, by = _best_rice(zy)
    return sx, sy, bits + 2 * RICE_BITS + bx + by, zx, zy, kx, ky


def polylines_bit_count(polys: list[GridPolyline], ox: int = 0, oy: int = 0) -> int:
    """Bits the polylines occupy, before padding to a byte boundary (origin cell ox, oy)."""
    return sum(_plan(p, ox, oy)[2] for p in polys)


#: Largest Rice parameter with precomputed code tables (16 << 10 codes each).
_TABLE_MAX_K = 10


@lru_cache(maxsize=2 * (_TABLE_MAX_K + 1))
def _code_strings(k: int) -> list[str]:
    """The bit string of rice(z, k) for every z below the escape threshold 16 << k."""
    if k == 0:
        return ["1" * z + "0" for z in range(ESCAPE_ONES)]
    low = f"0{k}b"
    return ["1" * (z >> k) + "0" + format(z & ((1 << k) - 1), low) for z in range(ESCAPE_ONES << k)]


@lru_cache(maxsize=2 * (_TABLE_MAX_K + 1))
def _code_values(k: int) -> dict[str, int]:
    """Inverse of `_code_strings`, straight to the signed residual (unzigzag applied)."""
    return {code: (z >> 1) ^ -(z & 1) for z, code in enumerate(_code_strings(k))}


@lru_cache(maxsize=64)
def _pair_pattern(kx: int, ky: int) -> re.Pattern[str]:
    """One (x, y) pair of unescaped Rice codes; the unary part ends at the first zero."""
    # The stream holds only '0' and '1', so '.' is any bit. An escape is 16 ones and a varlen
    # (its 5-bit length B, then B - 1 bits); a malformed one matches as a long unary run,
    # which is in no code table, so the caller falls back on the bit-by-bit decoder.
    varlen = "|".join(f"{b:05b}.{{{b - 1}}}" for b in range(1, 1 << LENGTH_BITS))
    escape = f"1{{{ESCAPE_ONES}}}(?:{varlen})"
    return re.compile(f"({escape}|1*0.{{{kx}}})({escape}|1*0.{{{ky}}})")


def _escaped_residuals(values: list[int | None], codes: tuple[str, ...], k: int) -> bool:
    """Fill in the escaped residuals (None) from their codes; False if one is not a whole,
    canonical escape. A code the regex matched as a long unary run (the stream ended before
    an escape's length field could be satisfied) is not an escape: False, and the caller's
    bit-by-bit decoder says the stream is truncated."""
    head = ESCAPE_ONES + LENGTH_BITS
    for i, v in enumerate(values):
        if v is None:
            code = codes[i]
            b = int(code[ESCAPE_ONES:head], 2) if len(code) >= head else 0
            if not code.startswith("1" * ESCAPE_ONES) or b == 0 or len(code) != head + b - 1:
                return False
            z = int("1" + code[head:], 2) - 1
            if z >> k < ESCAPE_ONES:
                return False
            values[i] = (z >> 1) ^ -(z & 1)
    return True


def _varlen_string(z: int) -> str:
    z1 = format(z + 1, "b")
    return format(len(z1), "05b") + z1[1:]


def _put_varlen(acc: int, z: int) -> int:
    z1 = z + 1
    b = z1.bit_length()
    return (((acc << LENGTH_BITS) | b) << (b - 1)) | (z1 - (1 << (b - 1)))


def _rice_string(z: int, k: int) -> str:
    q = z >> k
    if q >= ESCAPE_ONES:
        return "1" * ESCAPE_ONES + _varlen_string(z)
    return "1" * q + "0" + (format(z & ((1 << k) - 1), f"0{k}b") if k else "")


def _code_list(zs: list[int], k: int):
    """The Rice code strings of zs (k <= _TABLE_MAX_K): table look-ups, escapes computed."""
    table = _code_strings(k)
    if max(zs) < ESCAPE_ONES << k:
        return map(table.__getitem__, zs)
    limit = ESCAPE_ONES << k
    return [table[z] if z < limit else _rice_string(z, k) for z in zs]


def pack_polylines(polys: list[GridPolyline], ox: int = 0, oy: int = 0) -> bytes:
    """Bit-pack polylines (see the module docstring), padded with zeros to whole bytes.

    The start vertices are coded relative to the origin cell ``(ox, oy)``. The stream is
    built as a string of '0'/'1' (codes joined from cached tables, in C) and converted once.
    """
    pieces = []
    nbits = 0
    for poly in polys:
        closed, xs, _ = poly
        sx, sy, bits, zx, zy, kx, ky = _plan(poly, ox, oy)
        nbits += bits
        pieces.append(format((bool(closed) << COUNT_BITS) | (len(xs) - 1), f"0{HEADER_BITS}b"))
        pieces.append(_varlen_string(sx))
        pieces.append(_varlen_string(sy))
        if not zx:
            continue
        pieces.append(format((kx << RICE_BITS) | ky, f"0{2 * RICE_BITS}b"))
        if kx <= _TABLE_MAX_K and ky <= _TABLE_MAX_K:
            pieces.append("".join(map(add, _code_list(zx, kx), _code_list(zy, ky))))
        else:  # parameters beyond the tables
            for a, b in zip(zx, zy, strict=True):
                pieces.append(_rice_string(a, kx))
                pieces.append(_rice_string(b, ky))
    if not nbits:
        return b""
    pad = -nbits % 8
    return (int("".join(pieces), 2) << pad).to_bytes((nbits + pad) // 8, "big")


def unpack_polylines(
    data: bytes, count: int, ox: int = 0, oy: int = 0
) -> tuple[list[GridPolyline], int]:
    """Read ``count`` polylines from the start of ``data`` (origin cell ``ox, oy``).

    Returns
    -------
    polylines : list of (closed, xs, ys)
    nbytes : int
        Bytes consumed, padding included.

    Raises
    ------
    DecodeError
        Truncated stream, non-canonical escape, or non-zero padding.
    """
    total = len(data) * 8
    # The stream as a string of '0'/'1': str.find locates the end of a unary run in C.
    bits = format(int.from_bytes(data, "big"), f"0{total}b") if total else ""
    find = bits.find
    pos = 0  # index of the next unread bit
    out: list[GridPolyline] = []

    def varlen() -> int:
        nonlocal pos
        mid = pos + LENGTH_BITS
        if mid > total:
            raise DecodeError("polyline data truncated")
        b = int(bits[pos:mid], 2)
        if b == 0:
            raise DecodeError("polyline varlen with zero length")
        pos = mid + b - 1
        if pos > total:
            raise DecodeError("polyline data truncated")
        return int("1" + bits[mid:pos], 2) - 1

    for index in range(count):
        end = pos + HEADER_BITS
        if end > total:
            raise DecodeError(f"polyline {index}: header truncated")
        header = int(bits[pos:end], 2)
        pos = end
        closed = bool(header >> COUNT_BITS)
        k = (header & (MAX_VERTICES - 1)) + 1
        x0 = unzigzag(varlen()) + ox
        y0 = unzigzag(varlen()) + oy
        if k == 1:
            out.append((closed, [x0], [y0]))
            continue
        end = pos + 2 * RICE_BITS
        if end > total:
            raise DecodeError(f"polyline {index}: Rice parameters truncated")
        params = int(bits[pos:end], 2)
        pos = end
        kx = params >> RICE_BITS
        ky = params & ((1 << RICE_BITS) - 1)
        n = k - 1
        if kx <= _TABLE_MAX_K and ky <= _TABLE_MAX_K:
            # Fast path: match the n pairs with one regex scan and look the codes up in a
            # table. It applies when they run contiguously from pos (no escape among them),
            # which the startswith test checks; otherwise the loop below decodes them.
            limit = min(total, pos + n * 2 * (ESCAPE_ONES + LENGTH_BITS + 31))
            pairs = _pair_pattern(kx, ky).findall(bits, pos, limit)[:n]
            if len(pairs) == n:
                cx, cy = zip(*pairs, strict=True)
                block = "".join(map(add, cx, cy))
                rx = list(map(_code_values(kx).get, cx))
                ry = list(map(_code_values(ky).get, cy))
                if (
                    bits.startswith(block, pos)
                    and (None not in rx or _escaped_residuals(rx, cx, kx))
                    and (None not in ry or _escaped_residuals(ry, cy, ky))
                ):
                    pos += len(block)
                    out.append((closed, _cells(rx, x0), _cells(ry, y0)))
                    continue
        codes = []
        append = codes.append
        for kk in (kx, ky) * n:
            ones = find("0", pos, pos + ESCAPE_ONES)
            if ones < 0:
                if pos + ESCAPE_ONES > total:
                    raise DecodeError(f"polyline {index}: {k} vertices do not fit in the data")
                pos += ESCAPE_ONES
                z = varlen()
                if z >> kk < ESCAPE_ONES:
                    raise DecodeError(f"polyline {index}: escaped value fits the Rice code")
                append(z)
                continue
            end = ones + 1 + kk
            if end > total:
                raise DecodeError(f"polyline {index}: {k} vertices do not fit in the data")
            append(((ones - pos) << kk) | int(bits[ones + 1 : end], 2) if kk else ones - pos)
            pos = end
        rx = [(z >> 1) ^ -(z & 1) for z in codes[0::2]]
        ry = [(z >> 1) ^ -(z & 1) for z in codes[1::2]]
        out.append((closed, _cells(rx, x0), _cells(ry, y0)))
    pad = -pos % 8
    if pad and "1" in bits[pos : pos + pad]:
        raise DecodeError("non-zero padding after the polylines")
    return out, (pos + pad) // 8
