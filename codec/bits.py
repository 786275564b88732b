"""Delta-coded vertex arrays, bit-packed with a plain integer accumulator.

Works in grid units (integers: cell indices relative to an anchor cell); the metre conversion
lives in `codec.layout`. The stream layout, per polyline, most significant bit first::

    closed     1 bit
    count_m1   10 bits          K - 1, so K = 1..1024 vertices
    start_x    varlen           zigzag(x_0)   (cells from the anchor)
    start_y    varlen           zigzag(y_0)
    if K > 1:
      width_x  5 bits           W_x, bits per x step
      width_y  5 bits           W_y
      K-1 times: step_x  W_x bits, zigzag(x_i - x_{i-1}); the all-ones code 2**W_x - 1
                                 is an escape followed by the step as varlen
                 step_y  W_y bits, likewise

then zero bits up to the next byte boundary. ``varlen(z)`` is B = bit_length(z + 1) in 5 bits
followed by the B - 1 bits of z + 1 below its leading one: 4 + B bits for any z < 2**31.

The widths are chosen per polyline and per axis to minimise the bit count: a rare long step
(a jump across a gap in the front) is escaped instead of widening every step.
"""

from __future__ import annotations

from collections import Counter
from itertools import accumulate
from operator import sub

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
MAX_VERTICES = 1 << COUNT_BITS
WIDTH_BITS = 5
LENGTH_BITS = 5
#: Largest zigzag value a varlen carries (B fits in 5 bits).
MAX_ZIGZAG = (1 << 31) - 2

#: (closed, xs, ys): vertex cells relative to the anchor cell.
GridPolyline = tuple[bool, list[int], list[int]]


def zigzag(d: int) -> int:
    """Map a signed integer to an unsigned one: 0, -1, 1, -2, ... -> 0, 1, 2, 3, ..."""
    return (d << 1) ^ (d >> 63)


def unzigzag(z: int) -> int:
    """Inverse of `zigzag`."""
    return (z >> 1) ^ -(z & 1)


def _zigzag_steps(v: list[int]) -> list[int]:
    # d >> 63 is 0 or -1 for every |d| < 2**63, far beyond our coordinate range.
    return [(d << 1) ^ (d >> 63) for d in map(sub, v[1:], v)]


def _best_width(zs: list[int]) -> tuple[int, int]:
    """The fixed width W minimising ``len(zs) * W + sum(4 + B for escaped z)``; (W, bits)."""
    counts = Counter([(z + 1).bit_length() for z in zs])
    widest = max(counts)
    n = len(zs)
    best_w, best_bits = widest, n * widest
    escape_bits = 0
    # Lower W step by step; the components needing width w + 1 become escapes.
    for w in range(widest - 1, -1, -1):
        c = counts.get(w + 1)
        if c:
            escape_bits += c * (5 + w)
        bits = n * w + escape_bits
        if bits < best_bits:
            best_w, best_bits = w, bits
    return best_w, best_bits


def _plan(poly: GridPolyline) -> tuple[int, int, int, list[int], list[int], int, int]:
    """Zigzag steps and widths of one polyline: (sx, sy, bits, zx, zy, wx, wy)."""
    _, xs, ys = poly
    sx = zigzag(xs[0])
    sy = zigzag(ys[0])
    bits = 1 + COUNT_BITS + 8 + (sx + 1).bit_length() + (sy + 1).bit_length()
    if len(xs) == 1:
        return sx, sy, bits, [], [], 0, 0
    zx = _zigzag_steps(xs)
    zy = _zigzag_steps(ys)
    wx, bx = _best_width(zx)
    wy, by = _best_width(zy)
    return sx, sy, bits + 2 * WIDTH_BITS + bx + by, zx, zy, wx, wy


def polylines_bit_count(polys: list[GridPolyline]) -> int:
    """Bits the polylines occupy, before padding to a byte boundary."""
    return sum(_plan(p)[2] for p in polys)


def _put_varlen(acc: int, z: int) -> int:
    z1 = z + 1
    b = z1.bit_length()
    return (((acc << LENGTH_BITS) | b) << (b - 1)) | (z1 - (1 << (b - 1)))


def pack_polylines(polys: list[GridPolyline]) -> bytes:
    """Bit-pack polylines (see the module docstring), padded with zeros to whole bytes."""
    acc = 0
    nbits = 0
    for poly in polys:
        closed, xs, _ = poly
        sx, sy, bits, zx, zy, wx, wy = _plan(poly)
        nbits += bits
        acc = (acc << 1) | bool(closed)
        acc = (acc << COUNT_BITS) | (len(xs) - 1)
        acc = _put_varlen(_put_varlen(acc, sx), sy)
        if not zx:
            continue
        acc = (((acc << WIDTH_BITS) | wx) << WIDTH_BITS) | wy
        ex = (1 << wx) - 1
        ey = (1 << wy) - 1
        if max(zx) < ex and max(zy) < ey:
            # No escapes: one shift per vertex.
            wxy = wx + wy
            for a, b in zip(zx, zy, strict=False):
                acc = (acc << wxy) | (a << wy) | b
            continue
        for a, b in zip(zx, zy, strict=False):
            acc = acc << wx | a if a < ex else _put_varlen(acc << wx | ex, a)
            acc = acc << wy | b if b < ey else _put_varlen(acc << wy | ey, b)
    pad = -nbits % 8
    return (acc << pad).to_bytes((nbits + pad) // 8, "big")


def unpack_polylines(data: bytes, count: int) -> tuple[list[GridPolyline], int]:
    """Read ``count`` polylines from the start of ``data``.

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
        pos -= 1 + COUNT_BITS
        if pos < 0:
            raise DecodeError(f"polyline {index}: header truncated")
        header = (acc >> pos) & ((1 << (1 + COUNT_BITS)) - 1)
        closed = bool(header >> COUNT_BITS)
        k = (header & (MAX_VERTICES - 1)) + 1
        x0 = unzigzag(varlen())
        y0 = unzigzag(varlen())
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
        dx = [x0]
        dy = [y0]
        step = wx + wy
        for left in range(k - 2, -1, -1):  # steps left after this one
            pos -= wx
            a = (acc >> pos) & ex
            if a == ex:
                a = varlen()
                if a < ex:
                    raise DecodeError(f"polyline {index}: escaped step fits the width")
                if pos < wy + left * step:
                    raise DecodeError(f"polyline {index}: steps truncated")
            pos -= wy
            b = (acc >> pos) & ey
            if b == ey:
                b = varlen()
                if b < ey:
                    raise DecodeError(f"polyline {index}: escaped step fits the width")
                if pos < left * step:
                    raise DecodeError(f"polyline {index}: steps truncated")
            dx.append((a >> 1) ^ -(a & 1))
            dy.append((b >> 1) ^ -(b & 1))
        out.append((closed, list(accumulate(dx)), list(accumulate(dy))))
    used = total - pos
    pad = -used % 8
    if pad and (acc >> (pos - pad)) & ((1 << pad) - 1):
        raise DecodeError("non-zero padding after the polylines")
    return out, (used + pad) // 8
