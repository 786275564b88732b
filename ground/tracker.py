"""Which of two guidance messages is the newer: the rule the ground picture keeps.

The newest guidance of the highest leadership term wins (within a term: the newest timestamp,
then sequence number, both compared modulo their wrap), so a reordered or duplicated older
message never replaces a newer one.
"""

from __future__ import annotations

from agents.replay import seq_delta, ts_delta_ms

__all__ = ["is_newer_guidance"]


def is_newer_guidance(msg, best) -> bool:
    """True when guidance ``msg`` should replace ``best`` (the one shown now, or None).

    A higher leadership term wins, a lower one never does; within a term the later ``ts_ms``
    wins, then the later ``seq`` (uint32 / uint16 serial arithmetic, so the wraps are handled).
    The same (term, ts_ms, seq) again is a duplicate: not newer.
    """
    if best is None or msg.term > best.term:
        return True
    if msg.term < best.term:
        return False  # a stale leader's guidance
    d_ts = ts_delta_ms(msg.ts_ms, best.ts_ms)
    if d_ts != 0:
        return d_ts > 0
    return seq_delta(msg.seq, best.seq) > 0
