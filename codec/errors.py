"""The codec's exceptions: one base class, one for each direction."""

from __future__ import annotations

__all__ = ["AuthError", "CodecError", "DecodeError", "EncodeError"]


class CodecError(ValueError):
    """Base class of every error the codec raises on purpose."""


class EncodeError(CodecError):
    """A message cannot be encoded: a field is missing, NaN, of the wrong type or out of range.

    Attributes
    ----------
    field : str
        Dotted path of the offending field, e.g. ``"pose.x_m"`` or ``"polylines[1].points[7]"``.
    """

    def __init__(self, field: str, problem: str) -> None:
        self.field = field
        self.problem = problem
        super().__init__(f"{field}: {problem}")


class DecodeError(CodecError):
    """A byte string is not a valid message: bad CRC, truncated, unknown version or type,
    trailing bytes, a field outside its range, or a bad or missing authentication tag."""


class AuthError(DecodeError):
    """A well-formed frame that fails authentication under the receiver's keys.

    Attributes
    ----------
    reason : str
        ``"unsigned"`` (no tag where one is required) or ``"bad_tag"`` (a tag that does not
        verify, or a key id the receiver does not hold).
    """

    def __init__(self, reason: str, message: str) -> None:
        self.reason = reason
        super().__init__(message)
