"""The construct path alone: `encode` and `decode` through `codec.layout`, the reference.

``codec.encode`` / ``codec.decode`` use the fast path (`codec.fast`) where it applies and this
path elsewhere; these two never take the fast path, so a test or a benchmark can hold the fast
path against the declaration it mirrors.
"""

from __future__ import annotations

from codec.frame import decode_construct as decode
from codec.frame import encode_construct as encode

__all__ = ["decode", "encode"]
