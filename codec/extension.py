"""The Guidance extension block: where the fire was seen, and which edges are not fire.

A front cut by the camera's footprint travels as a closed polygon that runs along the
footprint's border (its area is the burned area seen). Those border segments are the camera's
edge, not the fire's; two TLVs in the extension block (``SPEC.md``, "Extension TLVs") say so,
so that every receiver (the followers' ``tangent_follow``, the ground bridge's fire map) reads
the same meaning the leader used:

* ``FOOTPRINT`` (type 1): the ground footprint of the frame the polylines come from, 3..8
  corners, each as int16 decimetres east and north of the pose's transmitted position.
* ``BORDER`` (type 2): per polyline with any, runs of segments on that footprint's border:
  polyline index (uint8), run count (uint8), then (first segment, segment count) as uint16
  pairs. Segment i joins vertex i to vertex i + 1 (the last one of a closed polyline joins it
  back to vertex 0); runs are sorted, do not overlap and do not wrap.
* ``CONFIDENCE`` (type 3): the perception's confidence in the polylines, uint8 in 1/255.

A decoder that does not know a TLV type skips it (the block is compatible within version 2).
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

from codec.errors import DecodeError, EncodeError
from codec.messages import Polyline

__all__ = [
    "MAX_FOOTPRINT_CORNERS",
    "TLV_BORDER",
    "TLV_CONFIDENCE",
    "TLV_FOOTPRINT",
    "build_extension",
    "parse_extension",
]

TLV_FOOTPRINT = 1
TLV_BORDER = 2
TLV_CONFIDENCE = 3
MAX_FOOTPRINT_CORNERS = 8
_INT16 = (1 << 15) - 1
_CORNER = struct.Struct(">hh")
_RUN = struct.Struct(">HH")


def _footprint_value(footprint: object, x_cm: int, y_cm: int) -> bytes:
    try:
        corners = [(float(x), float(y)) for x, y in footprint]  # type: ignore[attr-defined]
    except (TypeError, ValueError):
        raise EncodeError("footprint", "must be a sequence of (x_m, y_m) pairs") from None
    if not 3 <= len(corners) <= MAX_FOOTPRINT_CORNERS:
        raise EncodeError(
            "footprint", f"has {len(corners)} corners; allowed 3..{MAX_FOOTPRINT_CORNERS}"
        )
    out = bytearray((len(corners),))
    for j, (x, y) in enumerate(corners):
        try:
            dx, dy = round(x * 10 - x_cm / 10), round(y * 10 - y_cm / 10)
        except (ValueError, OverflowError):
            dx = dy = _INT16 + 1
        if not (abs(dx) <= _INT16 and abs(dy) <= _INT16):
            raise EncodeError(
                f"footprint[{j}]",
                f"{(x, y)!r} is not finite and within ±{_INT16 / 10} m of the pose",
            )
        out += _CORNER.pack(dx, dy)
    return bytes(out)


def _segment_count(poly: Polyline) -> int:
    n = len(poly.points)
    return n if poly.closed and n > 2 else n - 1


def _border_value(polylines: Sequence[Polyline]) -> bytes:
    out = bytearray()
    for i, poly in enumerate(polylines):
        runs = tuple(getattr(poly, "border", ()) or ())
        if not runs:
            continue
        if len(runs) > 255:
            raise EncodeError(f"polylines[{i}].border", f"has {len(runs)} runs; allowed 0..255")
        n_seg = _segment_count(poly)
        out += bytes((i, len(runs)))
        end = 0
        for r, run in enumerate(runs):
            try:
                start, count = (int(v) for v in run)
            except (TypeError, ValueError):
                raise EncodeError(
                    f"polylines[{i}].border[{r}]", "must be a (first segment, count) pair"
                ) from None
            if not (start >= end and count >= 1 and start + count <= n_seg):
                raise EncodeError(
                    f"polylines[{i}].border[{r}]",
                    f"({start}, {count}) must be sorted, disjoint and within the "
                    f"{n_seg} segments of the polyline",
                )
            out += _RUN.pack(start, count)
            end = start + count
    return bytes(out)


def _confidence_value(confidence: object) -> bytes:
    try:
        raw = round(float(confidence) * 255)  # type: ignore[arg-type]
    except (TypeError, ValueError, OverflowError):
        raw = -1
    if not 0 <= raw <= 255:
        raise EncodeError("confidence", f"{confidence!r} is not a number in [0, 1]")
    return bytes((raw,))


def build_extension(
    footprint: object,
    polylines: Sequence[Polyline],
    x_cm: int,
    y_cm: int,
    confidence: float | None = None,
) -> bytes | None:
    """The extension block's TLVs for a Guidance, or None when it carries none of them.

    ``x_cm``, ``y_cm`` are the pose's transmitted position (1 cm integers).
    """
    tlvs = bytearray()
    if footprint:
        value = _footprint_value(footprint, x_cm, y_cm)
        tlvs += bytes((TLV_FOOTPRINT, len(value))) + value
    border = _border_value(polylines)
    if border:
        if len(border) > 255:
            raise EncodeError("polylines", f"border runs take {len(border)} bytes; allowed 255")
        tlvs += bytes((TLV_BORDER, len(border))) + border
    if confidence is not None:
        tlvs += bytes((TLV_CONFIDENCE, 1)) + _confidence_value(confidence)
    return bytes(tlvs) if tlvs else None


def _tlvs(block: bytes):
    i = 0
    while i < len(block):
        if i + 2 > len(block):
            raise DecodeError("extension block: truncated TLV header")
        kind, length = block[i], block[i + 1]
        value = block[i + 2 : i + 2 + length]
        if len(value) != length:
            raise DecodeError(f"extension block: TLV {kind} announces {length} bytes")
        yield kind, value
        i += 2 + length


def _parse_footprint(value: bytes, x_cm: int, y_cm: int) -> tuple[tuple[float, float], ...]:
    if not value or not 3 <= value[0] <= MAX_FOOTPRINT_CORNERS:
        raise DecodeError("footprint TLV: corner count outside 3..8")
    if len(value) != 1 + _CORNER.size * value[0]:
        raise DecodeError("footprint TLV: length does not match its corner count")
    corners = _CORNER.iter_unpack(value[1:])
    return tuple(((x_cm + 10 * dx) / 100, (y_cm + 10 * dy) / 100) for dx, dy in corners)


def _parse_border(value: bytes, polylines: tuple[Polyline, ...]) -> dict[int, tuple]:
    runs_of: dict[int, tuple] = {}
    i = 0
    while i < len(value):
        if i + 2 > len(value):
            raise DecodeError("border TLV: truncated entry")
        index, count = value[i], value[i + 1]
        i += 2
        if index >= len(polylines) or any(index <= k for k in runs_of) or count == 0:
            raise DecodeError(f"border TLV: bad entry for polyline {index}")
        raw = value[i : i + _RUN.size * count]
        if len(raw) != _RUN.size * count:
            raise DecodeError("border TLV: truncated runs")
        i += len(raw)
        runs = tuple(_RUN.iter_unpack(raw))
        n_seg, end = _segment_count(polylines[index]), 0
        for start, length in runs:
            if start < end or length < 1 or start + length > n_seg:
                raise DecodeError(f"border TLV: run ({start}, {length}) of polyline {index}")
            end = start + length
        runs_of[index] = runs
    return runs_of


def parse_extension(
    block: bytes | None, polylines: tuple[Polyline, ...], x_cm: int, y_cm: int
) -> tuple[tuple[tuple[float, float], ...], tuple[Polyline, ...], float | None]:
    """``(footprint, polylines with their border runs, confidence)`` from a Guidance's
    extension block. Unknown TLV types are skipped; a known one that does not parse is a
    `DecodeError`.
    """
    footprint: tuple[tuple[float, float], ...] = ()
    confidence = None
    if not block:
        return footprint, polylines, confidence
    runs_of: dict[int, tuple] = {}
    seen: set[int] = set()
    for kind, value in _tlvs(block):
        if kind in (TLV_FOOTPRINT, TLV_BORDER, TLV_CONFIDENCE):
            if kind in seen:
                raise DecodeError(f"extension block: TLV {kind} appears twice")
            seen.add(kind)
        if kind == TLV_FOOTPRINT:
            footprint = _parse_footprint(value, x_cm, y_cm)
        elif kind == TLV_BORDER:
            runs_of = _parse_border(value, polylines)
        elif kind == TLV_CONFIDENCE:
            if len(value) != 1:
                raise DecodeError("confidence TLV: length must be 1")
            confidence = value[0] / 255
    if runs_of:
        polylines = tuple(
            Polyline(p.points, p.closed, runs_of.get(i, ())) for i, p in enumerate(polylines)
        )
    return footprint, polylines, confidence
