"""Construct adapters and custom constructs that the wire layout (`codec.layout`) is built from.

Each adapter converts an SI value to a wire integer and back, checking the range on the way out
(`EncodeError` naming the field and its range) and on the way in (`DecodeError`). They also emit
their conversion into the code ``Struct.compile()`` generates, so the compiled layout calls them
directly. `DeltaPolylines` carries the bit-packed vertex array of `codec.bits`.
"""

from __future__ import annotations

import math
import operator

from construct import Adapter
from construct import Construct as _Construct

from codec.bits import pack_polylines, unpack_polylines
from codec.errors import DecodeError, EncodeError
from codec.grid import anchor_cell, from_grid, to_grid
from codec.messages import GnssStatus, Mode, Role

__all__ = [
    "Angle",
    "DeltaPolylines",
    "ExtensionBlock",
    "Fixed",
    "Ranged",
    "StatusBits",
    "quantize",
]


def _int_range(subcon) -> tuple[int, int]:
    """(min, max) of an integer construct such as Int8ub or Int24sb."""
    nbytes = subcon.sizeof()
    signed = subcon.parse(b"\xff" * nbytes) < 0
    bits = 8 * nbytes
    return (-(1 << (bits - 1)) if signed else 0), (1 << (bits - signed)) - 1


def quantize(value: object, field: str, per_unit: int, lo: int, hi: int, unit: str) -> int:
    """``round(value * per_unit)``, checked to lie in ``lo..hi``; else `EncodeError`."""
    try:
        raw = round(value * per_unit)  # type: ignore[operator]
    except (TypeError, ValueError, OverflowError):
        raw = None
    if raw is None or not lo <= raw <= hi:
        raise EncodeError(
            field,
            f"{value!r} is not a finite number in "
            f"[{lo / per_unit:.10g}, {hi / per_unit:.10g}] {unit}",
        )
    return raw


def _index_in(value: object, field: str, lo: int, hi: int) -> int:
    try:
        raw = operator.index(value)  # type: ignore[arg-type]
    except TypeError:
        raw = None
    if raw is None or not lo <= raw <= hi:
        raise EncodeError(field, f"{value!r} is not an integer in [{lo}, {hi}]")
    return raw


def _in_range(raw: int, lo: int, hi: int, field: str) -> int:
    if not lo <= raw <= hi:
        raise DecodeError(f"{field}: {raw} outside [{lo}, {hi}]")
    return raw


def _wrap_angle(value: object, field: str) -> int:
    try:
        raw = round(value * _STEPS_PER_RAD)  # type: ignore[operator]
    except (TypeError, ValueError, OverflowError):
        raise EncodeError(field, f"{value!r} is not a finite angle in radians") from None
    return ((raw + 32768) & 0xFFFF) - 32768


def _enum_value(enum, value, field: str) -> int:
    try:
        return enum(value).value
    except (ValueError, TypeError):
        allowed = ", ".join(f"{m.value}={m.name}" for m in enum)
        raise EncodeError(field, f"{value!r} is not one of {allowed}") from None


def _status_byte(fields) -> int:
    role, mode, gnss = fields
    role = _enum_value(Role, role, "role")
    mode = _enum_value(Mode, mode, "mode")
    gnss = _enum_value(GnssStatus, gnss, "gnss")
    return (role << 6) | (mode << 3) | (gnss << 1)


def _status_fields(raw: int) -> tuple[Role, Mode, GnssStatus]:
    if raw & 1:
        raise DecodeError(f"status byte {raw:#04x}: reserved bit set")
    try:
        return Role(raw >> 6), Mode((raw >> 3) & 7), GnssStatus((raw >> 1) & 3)
    except ValueError:
        raise DecodeError(f"status byte {raw:#04x}: unknown role, mode or gnss") from None


_STEPS_PER_RAD = 32768 / math.pi
_HELPERS = "from codec.adapters import quantize, _index_in, _in_range, _wrap_angle, " + (
    "_status_byte, _status_fields"
)


class _Inline(Adapter):
    """An Adapter whose conversion ``Struct.compile()`` writes into the generated code.

    construct reaches an uncompilable subconstruct through several generic calls per field;
    here a subclass gives its conversion as an expression (`_encode_expr`, `_decode_expr`)
    around the integer field's own compiled read, and the write packs the integer directly.
    ``_encode`` / ``_decode`` call the same helpers for uncompiled use.
    """

    def _encode_expr(self, value: str) -> str:
        raise NotImplementedError

    def _decode_expr(self, raw: str) -> str:
        raise NotImplementedError

    def _emitparse(self, code):
        code.append(_HELPERS)
        return self._decode_expr(self.subcon._compileparse(code))

    def _emitbuild(self, code):
        code.append(_HELPERS)
        pack = f"pack_{id(self)}"
        sub = self.subcon
        if hasattr(sub, "fmtstr"):
            code.append(f"{pack} = struct.Struct({sub.fmtstr!r}).pack")
        else:  # a BytesInteger such as Int24sb
            code.append(
                f"def {pack}(v): return v.to_bytes({sub.length}, 'big', signed={sub.signed})"
            )
        return f"(io.write({pack}({self._encode_expr('obj')})), obj)[1]"


class Fixed(_Inline):
    """A fixed-point quantity: wire integer = round(value * per_unit)."""

    def __init__(self, subcon, field: str, per_unit: int, unit: str, lo: int | None = None):
        super().__init__(subcon)
        self.field = field
        self.per_unit = per_unit
        self.unit = unit
        self.type_lo, self.hi = _int_range(subcon)
        self.lo = self.type_lo if lo is None else lo

    def _encode_expr(self, value: str) -> str:
        return (
            f"quantize({value}, {self.field!r}, {self.per_unit}, {self.lo}, {self.hi}, "
            f"{self.unit!r})"
        )

    def _decode_expr(self, raw: str) -> str:
        if self.lo == self.type_lo:
            return f"({raw} / {self.per_unit})"
        return f"(_in_range({raw}, {self.lo}, {self.hi}, {self.field!r}) / {self.per_unit})"

    def _encode(self, obj, context, path):
        return quantize(obj, self.field, self.per_unit, self.lo, self.hi, self.unit)

    def _decode(self, obj, context, path):
        return _in_range(obj, self.lo, self.hi, self.field) / self.per_unit


class Ranged(_Inline):
    """An integer field with a range narrower than (or equal to) its wire type's."""

    def __init__(self, subcon, field: str, lo: int, hi: int):
        super().__init__(subcon)
        self.field = field
        self.lo = lo
        self.hi = hi
        self.full = (lo, hi) == _int_range(subcon)

    def _encode_expr(self, value: str) -> str:
        return f"_index_in({value}, {self.field!r}, {self.lo}, {self.hi})"

    def _decode_expr(self, raw: str) -> str:
        if self.full:
            return raw
        return f"_in_range({raw}, {self.lo}, {self.hi}, {self.field!r})"

    def _encode(self, obj, context, path):
        return _index_in(obj, self.field, self.lo, self.hi)

    def _decode(self, obj, context, path):
        return _in_range(obj, self.lo, self.hi, self.field)


class Angle(_Inline):
    """A heading in 2**16 steps per turn (0.0055 deg); any finite value, sent wrapped."""

    def __init__(self, subcon, field: str):
        super().__init__(subcon)
        self.field = field

    def _encode_expr(self, value: str) -> str:
        return f"_wrap_angle({value}, {self.field!r})"

    def _decode_expr(self, raw: str) -> str:
        return f"({raw} * {math.pi / 32768!r})"

    def _encode(self, obj, context, path):
        return _wrap_angle(obj, self.field)

    def _decode(self, obj, context, path):
        return obj * (math.pi / 32768)


class StatusBits(_Inline):
    """role (bits 7-6), mode (bits 5-3), gnss (bits 2-1), bit 0 reserved (0), in one byte."""

    def _encode_expr(self, value: str) -> str:
        return f"_status_byte({value})"

    def _decode_expr(self, raw: str) -> str:
        return f"_status_fields({raw})"

    def _encode(self, obj, context, path):
        return _status_byte(obj)

    def _decode(self, obj, context, path):
        return _status_fields(obj)


class DeltaPolylines(_Construct):
    """``count`` polylines in metres on the GSD grid, bit-packed (layout in `codec.bits`).

    Conversion to cells (`codec.grid`) needs gsd_m and the pose, which precede this field.
    Self-delimiting: parses from the stream position and consumes exactly its bytes.
    """

    def __init__(self, count):
        super().__init__()
        self.count = count
        self.flagbuildnone = False

    @staticmethod
    def _grid(context) -> tuple[float, int, int]:
        """(gsd_m as it travels, anchor cell x, anchor cell y)."""
        gsd_m = round(context["gsd_m"] * 1000) / 1000
        pose = context["pose"]
        return gsd_m, anchor_cell(pose["x_m"], gsd_m), anchor_cell(pose["y_m"], gsd_m)

    def _parse(self, stream, context, path):
        count = self.count(context) if callable(self.count) else self.count
        gsd_m, ax, ay = self._grid(context)
        start = stream.tell()
        cells, nbytes = unpack_polylines(stream.read(), count, ax, ay)
        stream.seek(start + nbytes)
        return from_grid(cells, gsd_m)

    def _build(self, obj, stream, context, path):
        gsd_m, ax, ay = self._grid(context)
        stream.write(pack_polylines(to_grid(obj, gsd_m), ax, ay))
        return obj

    def _sizeof(self, context, path):
        from construct import SizeofError

        raise SizeofError("a polyline array has a variable size", path=path)

    def _emitparse(self, code):
        code.linkedinstances[id(self)] = self
        return f"linkedinstances[{id(self)}]._parse(io, this, None)"

    def _emitbuild(self, code):
        code.linkedinstances[id(self)] = self
        return f"linkedinstances[{id(self)}]._build(obj, io, this, None)"


# ----------------------------------------------------------------------------------------------


class ExtensionBlock(_Construct):
    """One length byte, then that many bytes of TLVs (type, length, value) that a decoder
    skips. Parsed here rather than with ``Prefixed`` because construct's compiled ``Prefixed``
    does not notice a short read."""

    def _parse(self, stream, context, path):
        head = stream.read(1)
        if not head:
            raise DecodeError("extension block: length byte missing")
        block = stream.read(head[0])
        if len(block) != head[0]:
            raise DecodeError(f"extension block: {head[0]} bytes announced, {len(block)} present")
        return block

    def _build(self, obj, stream, context, path):
        block = bytes(obj)
        if len(block) > 255:
            raise EncodeError("extension", f"{len(block)} bytes; allowed 0..255")
        stream.write(bytes((len(block),)) + block)
        return obj

    def _emitparse(self, code):
        code.linkedinstances[id(self)] = self
        return f"linkedinstances[{id(self)}]._parse(io, this, None)"

    def _emitbuild(self, code):
        code.linkedinstances[id(self)] = self
        return f"linkedinstances[{id(self)}]._build(obj, io, this, None)"
