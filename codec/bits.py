"""Delta-coded vertex arrays, bit-packed with a plain integer accumulator.

Works in grid units (integers: cell indices relative to an anchor cell); the metre conversion
lives in `codec.layout`. The stream layout, per polyline, most significant bit first::

    closed     1 bit
    order      1 bit            0: codes are the steps; 1: each step minus the previous one
    count_m1   10 bits          K - 1, so K = 1..1024 vertices
    start_x    varlen           zigzag(x_0)   (cells from the anchor)
    start_y    varlen           zigzag(y_0)
    if K > 1:
      width_x  5 bits           W_x, bits per x step
      width_y  5 bits           W_y
      K-1 times: code_x  W_x bits, zigzag(r_i) where r_i = d_i (order 1) or d_i - d_{i-1}
                                 (order 2, r_1 = d_1), d_i = x_i - x_{i-1}; the all-ones code
                                 2**W_x - 1 marks an outlier (escape)
                 code_y  W_y bits, likewise
      per escape, in step order (x before y): zigzag(r_i) as varlen

then zero bits up to the next byte boundary. ``varlen(z)`` is B = bit_length(z + 1) in 5 bits
followed by the B - 1 bits of z + 1 below its leading one: 4 + B bits for any z < 2**31.

The widths are chosen per polyline and per axis to minimise the bit count: a rare long step
(a jump across a gap in the front) is escaped instead of widening every step. The outliers
follow the fixed-width block (as in patched frame-of-reference coding), so that the block
keeps a fixed stride and the decoder reads it in one pass.
"""

from __future__ import annotations

from bisect import bisect_left
from functools import lru_cache
from itertools import accumulate, repeat
from operator import and_, rshift, sub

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
#: closed (1 bit), order (1 bit), count_m1
HEADER_BITS = 2 + COUNT_BITS
MAX_VERTICES = 1 << COUNT_BITS
WIDTH_BITS = 5
LENGTH_BITS = 5

#: (closed, xs, ys): vertex cells.
GridPolyline = tuple[bool, list[int], list[int]]


def zigzag(d: int) -> int:
    """Map a signed integer to an unsigned one: 0, -1, 1, -2, ... -> 0, 1, 2, 3, ..."""
    return (d << 1) ^ -(d < 0)


def unzigzag(z: int) -> int:
    """Inverse of `zigzag`."""
    return (z >> 1) ^ -(z & 1)


@lru_cache(maxsize=16)
def _unzigzag_table(width: int) -> list[int]:
    """unzigzag of every code of ``width`` bits (width <= _TABLE_MAX_WIDTH)."""
    return [(z >> 1) ^ -(z & 1) for z in range(1 << width)]


_TABLE_MAX_WIDTH = 12


def _read_block(
    acc: int, pos: int, end: int, n: int, wy: int, step: int
) -> tuple[list[int], list[int]]:
    """The n fixed-width (x, y) code pairs in bits [end, pos) of acc, first pair highest."""
    if step == 0:
        return [0] * n, [0] * n
    chunk = (acc >> end) & ((1 << (pos - end)) - 1)
    mask = (1 << step) - 1
    pairs = [(chunk >> s) & mask for s in range(pos - end - step, -1, -step)]
    return list(map(rshift, pairs, repeat(wy))), list(map(and_, pairs, repeat((1 << wy) - 1)))


def _cells(codes: list[int], width: int, start: int, order: int) -> list[int]:
    """Cells from the start cell and the zigzag codes (escaped codes may be wider)."""
    if width <= _TABLE_MAX_WIDTH and (not codes or max(codes) < (1 << width)):
        steps = map(_unzigzag_table(width).__getitem__, codes)
    else:
        steps = [(z >> 1) ^ -(z & 1) for z in codes]
    if order == 2:
        steps = accumulate(steps)
    return list(accumulate(steps, initial=start))


def _zigzag(values) -> list[int]:
    return [d + d if d >= 0 else -d - d - 1 for d in values]


def _best_width(zs: list[int]) -> tuple[int, int]:
    """The fixed width W minimising ``len(zs) * W + sum(4 + B for escaped z)``; (W, bits).

    A component z is escaped at width W when z >= 2**W - 1, i.e. when B = bit_length(z + 1)
    exceeds W, and then costs W + 4 + B bits.
    """
    s = sorted(zs)
    n = len(s)
    widest = (s[-1] + 1).bit_length()
    best_w, best_bits = widest, n * widest
    escape_bits = 0
    hi = n
    # Lower W step by step; the components with B == w + 1 become escapes.
    for w in range(widest - 1, -1, -1):
        lo = bisect_left(s, (1 << w) - 1, 0, hi)
        escape_bits += (hi - lo) * (5 + w)
        hi = lo
        bits = n * w + escape_bits
        if bits < best_bits:
            best_w, best_bits = w, bits
    return best_w, best_bits


def _plan(
    poly: GridPolyline, ox: int, oy: int
) -> tuple[int, int, int, list[int], list[int], int, int, int]:
    """Codes and widths of one polyline: (sx, sy, bits, zx, zy, wx, wy, order).

    Order 1 codes the steps; order 2 codes each step minus the previous one (the first step
    as is), which is cheaper along a front whose consecutive segments are alike. The encoder
    takes the order whose residuals have the smaller total magnitude (order 1 on a tie).
    """
    _, xs, ys = poly
    x0 = xs[0] - ox
    y0 = ys[0] - oy
    sx = x0 + x0 if x0 >= 0 else -x0 - x0 - 1
    sy = y0 + y0 if y0 >= 0 else -y0 - y0 - 1
    bits = HEADER_BITS + 8 + (sx + 1).bit_length() + (sy + 1).bit_length()
    if len(xs) == 1:
        return sx, sy, bits, [], [], 0, 0, 1
    dx = list(map(sub, xs[1:], xs))
    dy = list(map(sub, ys[1:], ys))
    order = 1
    if len(dx) > 1:
        rx = [dx[0], *map(sub, dx[1:], dx)]
        ry = [dy[0], *map(sub, dy[1:], dy)]
        # Choose by total magnitude: as good as comparing exact bit counts on every front of
        # the benchmark, at a quarter of the cost.
        if sum(map(abs, rx)) + sum(map(abs, ry)) < sum(map(abs, dx)) + sum(map(abs, dy)):
            dx, dy, order = rx, ry, 2
    zx = _zigzag(dx)
    zy = _zigzag(dy)
    wx, bx = _best_width(zx)
    wy, by = _best_width(zy)
    return sx, sy, bits + 2 * WIDTH_BITS + bx + by, zx, zy, wx, wy, order


def polylines_bit_count(polys: list[GridPolyline], ox: int = 0, oy: int = 0) -> int:
    """Bits the polylines occupy, before padding to a byte boundary (origin cell ox, oy)."""
    return sum(_plan(p, ox, oy)[2] for p in polys)


def _put_varlen(acc: int, z: int) -> int:
    z1 = z + 1
    b = z1.bit_length()
    return (((acc << LENGTH_BITS) | b) << (b - 1)) | (z1 - (1 << (b - 1)))


def pack_polylines(polys: list[GridPolyline], ox: int = 0, oy: int = 0) -> bytes:
    """Bit-pack polylines (see the module docstring), padded with zeros to whole bytes.

    The start vertices are coded relative to the origin cell ``(ox, oy)``.
    """
    acc = 0
    nbits = 0
    for poly in polys:
        closed, xs, _ = poly
        sx, sy, bits, zx, zy, wx, wy, order = _plan(poly, ox, oy)
        nbits += bits
        acc = (acc << 2) | (bool(closed) << 1) | (order == 2)
        acc = (acc << COUNT_BITS) | (len(xs) - 1)
        acc = _put_varlen(_put_varlen(acc, sx), sy)
        if not zx:
            continue
        acc = (((acc << WIDTH_BITS) | wx) << WIDTH_BITS) | wy
        ex = (1 << wx) - 1
        ey = (1 << wy) - 1
        wxy = wx + wy
        if max(zx) < ex and max(zy) < ey:
            for a, b in zip(zx, zy, strict=True):
                acc = (acc << wxy) | (a << wy) | b
            continue
        # The block holds the escape code in place of an outlier; the outliers follow the
        # block as varlens, in step order (x before y), so the block keeps a fixed stride.
        outliers = []
        for a, b in zip(zx, zy, strict=True):
            if a >= ex:
                outliers.append(a)
                a = ex
            if b >= ey:
                outliers.append(b)
                b = ey
            acc = (acc << wxy) | (a << wy) | b
        for z in outliers:
            acc = _put_varlen(acc, z)
    pad = -nbits % 8
    return (acc << pad).to_bytes((nbits + pad) // 8, "big")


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
    acc = int.from_bytes(data, "big")
    pos = total  # the next field occupies bits [pos - width, pos)
    out: list[GridPolyline] = []

    def varlen() -> int:
        nonlocal pos
        pos -= LENGTH_BITS
        if pos < 0:
            raise DecodeError("polyline data truncated")
        b = (acc >> pos) & 31
        if b == 0:
            raise DecodeError("polyline varlen with zero length")
        pos -= b - 1
        if pos < 0:
            raise DecodeError("polyline data truncated")
        return ((1 << (b - 1)) | ((acc >> pos) & ((1 << (b - 1)) - 1))) - 1

    for index in range(count):
        pos -= HEADER_BITS
        if pos < 0:
            raise DecodeError(f"polyline {index}: header truncated")
        header = (acc >> pos) & ((1 << HEADER_BITS) - 1)
        closed = bool(header >> (COUNT_BITS + 1))
        order = 2 if (header >> COUNT_BITS) & 1 else 1
        k = (header & (MAX_VERTICES - 1)) + 1
        if order == 2 and k < 3:
            raise DecodeError(f"polyline {index}: order 2 with {k} vertices")
        x0 = unzigzag(varlen()) + ox
        y0 = unzigzag(varlen()) + oy
        if k == 1:
            out.append((closed, [x0], [y0]))
            continue
        pos -= 2 * WIDTH_BITS
        if pos < 0:
            raise DecodeError(f"polyline {index}: widths truncated")
        widths = (acc >> pos) & 1023
        wx = widths >> WIDTH_BITS
        wy = widths & 31
        if pos < (k - 1) * (wx + wy):
            raise DecodeError(f"polyline {index}: {k} vertices do not fit in the data")
        ex = (1 << wx) - 1
        ey = (1 << wy) - 1
        step = wx + wy
        end = pos - (k - 1) * step
        if end < 0:
            raise DecodeError(f"polyline {index}: {k} vertices do not fit in the data")
        codes_x, codes_y = _read_block(acc, pos, end, k - 1, wy, step)
        pos = end
        if ex in codes_x or ey in codes_y:
            # Patch the escape codes with the outliers that follow the block, in step order.
            slots = sorted(
                [(i, 0) for i, c in enumerate(codes_x) if c == ex]
                + [(i, 1) for i, c in enumerate(codes_y) if c == ey]
            )
            for i, axis in slots:
                z = varlen()
                if z < (ey if axis else ex):
                    raise DecodeError(f"polyline {index}: escaped step fits the width")
                (codes_y if axis else codes_x)[i] = z
        out.append((closed, _cells(codes_x, wx, x0, order), _cells(codes_y, wy, y0, order)))
    used = total - pos
    pad = -used % 8
    if pad and (acc >> (pos - pad)) & ((1 << pad) - 1):
        raise DecodeError("non-zero padding after the polylines")
    return out, (used + pad) // 8
