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

Names load on first use (PEP 562), so that importing a submodule such as ``codec.keys`` or
``codec.cli`` does not load construct.
"""

import importlib
from typing import Any

#: public name -> module that defines it
_EXPORTS: dict[str, str] = {
    "MAX_VERTICES": "codec.bits",
    "AuthError": "codec.errors",
    "CodecError": "codec.errors",
    "DecodeError": "codec.errors",
    "EncodeError": "codec.errors",
    "MAX_FRAME_BYTES": "codec.frame",
    "STATE_BYTES": "codec.frame",
    "crc16": "codec.frame",
    "decode": "codec.frame",
    "encode": "codec.frame",
    "encoded_size": "codec.frame",
    "key_id_of": "codec.frame",
    "COORD_LIMIT_M": "codec.grid",
    "MAX_POLYLINES": "codec.grid",
    "VERSION": "codec.layout",
    "NO_AGENT": "codec.messages",
    "AuthKey": "codec.messages",
    "GnssStatus": "codec.messages",
    "Guidance": "codec.messages",
    "Message": "codec.messages",
    "Mode": "codec.messages",
    "Polyline": "codec.messages",
    "Pose": "codec.messages",
    "Role": "codec.messages",
    "State": "codec.messages",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module_name = _EXPORTS.get(name)
    if module_name is None:
        raise AttributeError(f"module 'codec' has no attribute {name!r}")
    value = getattr(importlib.import_module(module_name), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
