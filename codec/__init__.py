"""Emberline's wire codec: compact, bit-packed Guidance and State messages.

Standalone (stdlib + construct). The layout is specified in ``codec/SPEC.md``.

>>> import codec
>>> msg = codec.Guidance(sender=0, seq=1, ts_ms=1000, term=1, gsd_m=0.15, eps_m=0.45,
...     pose=codec.Pose(10.0, 20.0, 80.0, 0.5), v_mps=12.0,
...     polylines=(codec.Polyline(((12.0, 25.0), (40.0, 31.5), (55.2, 10.1)), True),))
>>> data = codec.encode(msg)
>>> len(data) == codec.encoded_size(msg)
True
>>> codec.decode(data).sender
0
"""

from codec.bits import MAX_VERTICES
from codec.errors import CodecError, DecodeError, EncodeError
from codec.frame import (
    MAX_FRAME_BYTES,
    STATE_BYTES,
    crc16,
    decode,
    encode,
    encoded_size,
    key_id_of,
)
from codec.grid import COORD_LIMIT_M, MAX_POLYLINES
from codec.layout import VERSION
from codec.messages import (
    NO_AGENT,
    AuthKey,
    GnssStatus,
    Guidance,
    Message,
    Mode,
    Polyline,
    Pose,
    Role,
    State,
)

__all__ = [
    "COORD_LIMIT_M",
    "MAX_FRAME_BYTES",
    "MAX_POLYLINES",
    "MAX_VERTICES",
    "NO_AGENT",
    "STATE_BYTES",
    "VERSION",
    "AuthKey",
    "CodecError",
    "DecodeError",
    "EncodeError",
    "GnssStatus",
    "Guidance",
    "Message",
    "Mode",
    "Polyline",
    "Pose",
    "Role",
    "State",
    "crc16",
    "decode",
    "encode",
    "encoded_size",
    "key_id_of",
]
