"""Residual codes of a whole polyline at once: 32-bit lanes of one Python integer.

`codec.bits` computes, per axis, the steps ``d_i = c_{i+1} - c_i``, the residuals
``r_i = d_i - floor(3 d_{i-1} / 4)`` (``r_1 = d_1``) and their zigzag codes with one Python
operation per value. Here the cells of both axes, interleaved (x0, y0, x1, y1, ...), are packed
into one integer with a 32-bit lane per cell, and each of those steps is a handful of integer
operations on the whole polyline (each linear in its length, in C), with offsets that keep
every lane non-negative so that no borrow or carry crosses a lane:

* a cell travels as ``c + 2**31`` (the sign bit of its int32 flipped);
* a step as ``d + 2**30``, so ``3 (d + 2**30) / 4`` floors to ``floor(3 d / 4) + 3 * 2**28``;
* a residual as ``r + 2**30``: bit 30 is set exactly when ``r >= 0``, which gives zigzag.

This holds for |cell| < 2**27, the codec's largest cell (83 886 070 at 1 mm) included:
|d| < 2**28 and |r| < 1.75 * 2**28 keep every lane in [0, 2**32). Nothing here validates:
the caller range-checks the cells first.
"""

from __future__ import annotations

import struct
from functools import lru_cache

__all__ = ["CELL_LIMIT", "lane_codes", "zigzag_lanes", "zigzag_residuals"]

#: |cell| must stay below this for the lane arithmetic to be exact.
CELL_LIMIT = 1 << 27
_LANE = 32
_B30 = (1 << 30) - 1


def _lanes(count: int, value: int) -> int:
    """``value`` in each of ``count`` lanes."""
    return int.from_bytes(value.to_bytes(4, "little") * count, "little")


@lru_cache(maxsize=64)
def _constants(cells: int) -> tuple[struct.Struct, int, int, int, int, int, int]:
    """For ``cells`` cells: their int32 packer, the sign flips, then for the ``cells - 2``
    step lanes: the low mask, a 1 in each lane, 2**30 - 1 in each, the residual offsets and
    the mask of every bit above the lowest byte. The packer is little-endian, like the
    ``from_bytes`` and ``to_bytes`` calls, so lane i is value i on any host (an array in the
    host's order would list the lanes last first on a big-endian one)."""
    m = cells - 2
    ones = _lanes(m, 1)
    # the first step of each axis is its own residual: no prediction, so no offset to undo
    offset = ((ones >> 2 * _LANE) << 2 * _LANE) * (3 << 28)
    return (
        struct.Struct(f"<{cells}i"),
        _lanes(cells, 1 << 31),
        (1 << (_LANE * m)) - 1,
        ones,
        ones * _B30,
        offset,
        ones * 0xFFFFFF00,
    )


@lru_cache(maxsize=64)
def _unpacker(codes: int) -> struct.Struct:
    """Little-endian reader of ``codes`` uint32 lanes."""
    return struct.Struct(f"<{codes}I")


def zigzag_residuals(flat: list[int]) -> list[int]:
    """zigzag(r) for both axes, interleaved (rx_1, ry_1, rx_2, ...), from interleaved cells.

    ``flat`` holds K >= 2 vertices (2K cells, each |c| < `CELL_LIMIT`); the result has
    2K - 2 codes, exactly `codec.bits`' ``_zigzag(_residuals(steps))`` of each axis.
    """
    return lane_codes(zigzag_lanes(flat)[0])


def zigzag_lanes(flat: list[int]) -> tuple[bytes, bool]:
    """The codes of `zigzag_residuals` as little-endian uint32 lanes, and whether every code
    is below 256 (then byte 8 i of the lanes is the x code of step i + 1, byte 8 i + 4 its y
    code)."""
    cells = len(flat)
    pack, signs, low, ones, mask30, offset, high = _constants(cells)
    x = int.from_bytes(pack.pack(*flat), "little") ^ signs
    steps = (x >> 2 * _LANE) + (ones << 30) - (x & low)
    predicted = ((steps * 3) >> 2) & mask30
    residuals = steps + offset - ((predicted << 2 * _LANE) & low)
    negative = ((residuals >> 30) & ones) ^ ones
    codes = (((residuals & mask30) ^ (negative * _B30)) << 1) | negative
    return codes.to_bytes(4 * (cells - 2), "little"), not codes & high


def lane_codes(lanes: bytes) -> list[int]:
    """The codes of `zigzag_lanes`' lanes, interleaved."""
    return list(_unpacker(len(lanes) // 4).unpack(lanes))
