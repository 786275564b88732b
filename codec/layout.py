"""The wire layout of every message, declared with ``construct``.

Reads top to bottom as the spec (``codec/SPEC.md`` has the same tables). Multi-byte integers
are big-endian. The adapters (`codec.adapters`) convert SI units to wire integers and check
ranges both ways; ``Fixed(Int24sb, "pose.x_m", 100, "m")`` reads "pose.x_m, int24, in 1/100
m". The frame trailer (optional key id + tag, then the CRC) is added and checked in
`codec.frame`, on raw bytes, before any of this is parsed.
"""

from __future__ import annotations

from construct import (
    Const,
    If,
    Int8ub,
    Int16sb,
    Int16ub,
    Int24sb,
    Int32ub,
    Rebuild,
    Struct,
    Terminated,
    len_,
    this,
)

from codec.adapters import (
    Angle,
    DeltaPolylines,
    ExtensionBlock,
    Fixed,
    Ranged,
    StatusBits,
)

__all__ = [
    "FLAGS_KNOWN",
    "FLAG_AUTH",
    "FLAG_EXTENSION",
    "GUIDANCE_V2",
    "HEADER_BYTES",
    "STATE_V2",
    "TYPE_GUIDANCE",
    "TYPE_STATE",
    "VERSION",
]

VERSION = 2
TYPE_GUIDANCE = 1
TYPE_STATE = 2

FLAG_AUTH = 0x01  # key id + 48-bit tag before the CRC
FLAG_EXTENSION = 0x02  # length-prefixed extension block after the body
FLAGS_KNOWN = FLAG_AUTH | FLAG_EXTENSION

#: kind(1) flags(1) sender(1) seq(2) ts_ms(4) term(2)
HEADER_BYTES = 11


# ----------------------------------------------------------------------------------------------
# common parts
# ----------------------------------------------------------------------------------------------


def _header(message_type: int, name: str) -> list:
    """The 11 bytes every message starts with."""
    return [
        "kind"
        / Const(bytes([VERSION << 4 | message_type]))
        * f"version {VERSION} (high nibble), type {message_type} = {name} (low nibble)",
        "flags" / Int8ub * "bit 0: auth trailer; bit 1: extension block; bits 2-7: 0",
        "sender" / Ranged(Int8ub, "sender", 0, 254) * "agent id; 255 (none) is not a sender",
        "seq" / Ranged(Int16ub, "seq", 0, 0xFFFF) * "per-sender sequence number, wraps",
        "ts_ms" / Ranged(Int32ub, "ts_ms", 0, 0xFFFFFFFF) * "ms since mission epoch, wraps",
        "term" / Ranged(Int16ub, "term", 0, 0xFFFF) * "leadership epoch, raised at handover",
    ]


POSE = Struct(
    "x_m" / Fixed(Int24sb, "pose.x_m", 100, "m") * "east, 1 cm",
    "y_m" / Fixed(Int24sb, "pose.y_m", 100, "m") * "north, 1 cm",
    "z_m" / Fixed(Int24sb, "pose.z_m", 100, "m") * "up, 1 cm",
    "yaw_rad" / Angle(Int16sb, "pose.yaw_rad") * "CCW from east, pi/32768 rad",
)


_EXTENSION = (
    "extension"
    / If(this.flags & FLAG_EXTENSION, ExtensionBlock())
    * "length byte + TLVs (type, length, value): footprint, border, confidence; unknown skipped"
)


# ----------------------------------------------------------------------------------------------
# messages
# ----------------------------------------------------------------------------------------------

GUIDANCE_V2 = Struct(
    *_header(TYPE_GUIDANCE, "Guidance"),
    "gsd_m" / Fixed(Int16ub, "gsd_m", 1000, "m", lo=1) * "ground sample distance, 1 mm",
    "eps_m" / Fixed(Int16ub, "eps_m", 1000, "m") * "RDP tolerance, 1 mm",
    "pose" / POSE * "leader pose",
    "v_mps" / Fixed(Int16sb, "v_mps", 100, "m/s") * "commanded forward speed, 1 cm/s",
    "polyline_count"
    / Rebuild(Ranged(Int8ub, "polylines", 0, 255), len_(this.polylines))
    * "0..255",
    "polylines" / DeltaPolylines(this.polyline_count) * "bit-packed, see codec.bits",
    _EXTENSION,
    Terminated,
).compile()

STATE_V2 = Struct(
    *_header(TYPE_STATE, "State"),
    "leader" / Ranged(Int8ub, "leader", 0, 255) * "id of the agent followed; 255 = none",
    "status" / StatusBits(Int8ub) * "role, mode, gnss",
    "pose" / POSE,
    "vx_mps" / Fixed(Int16sb, "vx_mps", 100, "m/s") * "east velocity, 1 cm/s",
    "vy_mps" / Fixed(Int16sb, "vy_mps", 100, "m/s") * "north velocity, 1 cm/s",
    "vz_mps" / Fixed(Int16sb, "vz_mps", 100, "m/s") * "up velocity, 1 cm/s",
    "health" / Fixed(Int8ub, "health", 255, "") * "health score 0..1, 1/255",
    "battery_frac" / Fixed(Int8ub, "battery_frac", 255, "") * "battery 0..1, 1/255",
    "pos_sigma_m" / Fixed(Int16ub, "pos_sigma_m", 100, "m") * "1-sigma horizontal, 1 cm",
    _EXTENSION,
    Terminated,
).compile()
