"""Every field of a frame with its bit offset, width, raw value and SI value.

``explain(frame)`` is how a person debugs a radio capture: the frame is first decoded (so a bad
frame is reported with the decoder's own reason), then walked field by field from the layout
(`codec.layout`, whose construct declarations carry each field's name, size and doc), through
the polyline bit stream (`codec.bits`: header, anchors, Rice parameters, one code per axis and
step) and the extension block to the trailer (key id, tag, CRC).

Rows are :class:`Field` tuples; :func:`format_rows` makes the table the inspector prints.
"""

from __future__ import annotations

from typing import NamedTuple

from codec.bits import COUNT_BITS, ESCAPE_ONES, LENGTH_BITS, RICE_BITS
from codec.errors import DecodeError
from codec.layout import FLAG_AUTH, FLAG_EXTENSION, GUIDANCE_V2, STATE_V2, TYPE_GUIDANCE

__all__ = ["Field", "explain", "format_rows"]

_CRC_BYTES = 2
_TAG_BYTES = 6


class Field(NamedTuple):
    """One field: where it sits (bits from the frame's first bit), what it holds."""

    offset_bits: int
    width_bits: int
    name: str
    raw: str
    value: str


def explain(frame: bytes, *, key=None) -> tuple[object, list[Field]]:
    """(the decoded message, its fields in wire order). DecodeError (or AuthError with
    ``key``) for a frame that does not decode, with the decoder's reason."""
    from codec.frame import decode

    msg = decode(frame, key=key)
    rows: list[Field] = []
    flags = frame[1]
    layout = GUIDANCE_V2 if frame[0] & 0x0F == TYPE_GUIDANCE else STATE_V2
    trailer = _CRC_BYTES + (1 + _TAG_BYTES if flags & FLAG_AUTH else 0)
    body_end = len(frame) - trailer
    offset = 0
    for sub in layout.defersubcon.subcons:
        if sub.name is None:  # Terminated
            continue
        if sub.name == "polylines":
            offset = _polylines(frame, offset, body_end, msg, rows)
        elif sub.name == "extension":
            if flags & FLAG_EXTENSION:
                offset = _extension(frame, offset, rows)
        else:
            offset = _fixed(frame, offset, sub, sub.name, rows)
    if flags & FLAG_AUTH:
        rows.append(Field(offset * 8, 8, "key_id", f"0x{frame[offset]:02x}", str(frame[offset])))
        tag = frame[offset + 1 : offset + 1 + _TAG_BYTES]
        rows.append(Field((offset + 1) * 8, 48, "tag", tag.hex(), "HMAC-SHA256, first 48 bits"))
        offset += 1 + _TAG_BYTES
    crc = frame[offset : offset + _CRC_BYTES]
    rows.append(Field(offset * 8, 16, "crc", crc.hex(), "CRC-16/CCITT-FALSE, checked"))
    return msg, rows


def _fixed(frame: bytes, offset: int, sub, name: str, rows: list[Field]) -> int:
    """A byte-aligned field (a nested struct field by field); the new byte offset."""
    inner = getattr(sub, "subcon", None)
    if inner is not None and hasattr(inner, "subcons"):  # the pose
        for part in inner.subcons:
            offset = _fixed(frame, offset, part, f"{name}.{part.name}", rows)
        return offset
    size = sub.sizeof()
    chunk = frame[offset : offset + size]
    try:
        value = sub.parse(chunk)
    except Exception as exc:  # shown, not raised: the frame already decoded as a whole
        value = f"? ({exc})"
    if isinstance(value, bytes):
        value = f"0x{value.hex()}"
    elif isinstance(value, float):
        value = f"{value:.6g}"
    rows.append(Field(offset * 8, size * 8, name, f"0x{chunk.hex()}", str(value)))
    return offset + size


class _Bits:
    """A cursor over the frame's bits from a bit offset."""

    def __init__(self, frame: bytes, start_bits: int, end_bits: int) -> None:
        self.bits = format(int.from_bytes(frame, "big"), f"0{len(frame) * 8}b")
        self.pos = start_bits
        self.end = end_bits

    def take(self, n: int) -> str:
        if self.pos + n > self.end:
            raise DecodeError(f"explain: bit stream ends at bit {self.end}, inside a field")
        out = self.bits[self.pos : self.pos + n]
        self.pos += n
        return out

    def varlen(self) -> tuple[int, str]:
        head = self.take(LENGTH_BITS)
        rest = self.take(int(head, 2) - 1)
        return int("1" + rest, 2) - 1, head + rest

    def rice(self, k: int) -> tuple[int, str]:
        ones = 0
        while ones < ESCAPE_ONES and self.take(1) == "1":
            ones += 1
        if ones == ESCAPE_ONES:  # escape: a varlen follows, no terminating zero
            z, text = self.varlen()
            return z, "1" * ESCAPE_ONES + text
        low = self.take(k)
        return (ones << k) | (int(low, 2) if k else 0), "1" * ones + "0" + low


def _unzig(z: int) -> int:
    return (z >> 1) ^ -(z & 1)


def _polylines(frame, offset: int, body_end: int, msg, rows: list[Field]) -> int:
    """The bit-packed polylines from byte ``offset``; the byte offset after their padding."""
    cur = _Bits(frame, offset * 8, body_end * 8)
    for j, pl in enumerate(getattr(msg, "polylines", ())):
        at = cur.pos
        head = cur.take(1 + COUNT_BITS)
        n = int(head[1:], 2)
        rows.append(
            Field(
                at,
                len(head),
                f"polylines[{j}].header",
                head,
                f"closed={head[0] == '1'}, {n + 1} vertices",
            )
        )
        for axis in "xy":
            at = cur.pos
            z, text = cur.varlen()
            rows.append(
                Field(
                    at,
                    len(text),
                    f"polylines[{j}].anchor_{axis}",
                    text,
                    f"{_unzig(z)} cells from the pose's cell",
                )
            )
        if n == 0:
            continue
        at = cur.pos
        params = cur.take(2 * RICE_BITS)
        kx, ky = int(params[:RICE_BITS], 2), int(params[RICE_BITS:], 2)
        rows.append(Field(at, len(params), f"polylines[{j}].rice_k", params, f"kx={kx}, ky={ky}"))
        for i in range(n):
            for axis, k, c in (("x", kx, 0), ("y", ky, 1)):
                at = cur.pos
                z, text = cur.rice(k)
                escaped = " (escape)" if text.startswith("1" * ESCAPE_ONES) else ""
                rows.append(
                    Field(
                        at,
                        len(text),
                        f"polylines[{j}].step[{i}].{axis}",
                        text,
                        f"residual {_unzig(z)}{escaped}; vertex {i + 1} "
                        f"{axis} = {pl.points[i + 1][c]:.3f} m",
                    )
                )
    pad = -cur.pos % 8
    if pad:
        rows.append(Field(cur.pos, pad, "polylines.padding", cur.take(pad), "zero"))
    return cur.pos // 8


def _extension(frame: bytes, offset: int, rows: list[Field]) -> int:
    """The length-prefixed TLV block from byte ``offset``; the byte offset after it."""
    length = frame[offset]
    rows.append(Field(offset * 8, 8, "extension.length", f"0x{length:02x}", f"{length} bytes"))
    at, end = offset + 1, offset + 1 + length
    while at < end:
        kind, size = frame[at], frame[at + 1]
        value = frame[at + 2 : at + 2 + size]
        rows.append(
            Field(
                at * 8,
                (2 + size) * 8,
                f"extension.tlv[type {kind}]",
                f"{kind:02x} {size:02x} {value.hex()}",
                f"{size} bytes",
            )
        )
        at += 2 + size
    return end


def format_rows(rows: list[Field]) -> str:
    """The fields as a fixed-width table: bit offset, width, field, raw, value."""
    head = ("bit", "width", "field", "raw", "value")
    cells = [head, *((str(r.offset_bits), str(r.width_bits), r.name, r.raw, r.value) for r in rows)]
    widths = [max(len(c[i]) for c in cells) for i in range(4)]
    lines = []
    for c in cells:
        raw = c[3] if len(c[3]) <= 40 else c[3][:37] + "..."
        lines.append(
            f"{c[0]:>{widths[0]}}  {c[1]:>{widths[1]}}  {c[2]:<{widths[2]}}  "
            f"{raw:<{min(widths[3], 40)}}  {c[4]}"
        )
    return "\n".join(lines)
