"""Per-sender replay window: drop replayed, duplicated and stale radio messages.

A receiver accepts a message from a sender only when its 16-bit sequence number is *newer*
than the newest seen (serial-number arithmetic, RFC 1982, so the wrap at 65535 is handled) or
fills a recent gap inside the window, and its 32-bit millisecond timestamp is not older than
the newest accepted one by more than ``max_age_ms``. Seq and ts both wrap; comparisons are
modular. A sender that restarts (seq jumps far back with a fresh timestamp) is re-synchronised
when its timestamp is clearly newer than anything seen.
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["SEQ_MOD", "TS_MOD", "ReplayVerdict", "ReplayWindow", "seq_newer", "ts_delta_ms"]

#: The wire's wrap-around moduli (codec: seq is uint16, ts_ms uint32); the one definition.
SEQ_MOD = 1 << 16
TS_MOD = 1 << 32


def seq_delta(a: int, b: int) -> int:
    """Signed distance ``a - b`` in 16-bit serial arithmetic, in [-32768, 32767]."""
    d = (a - b) % SEQ_MOD
    return d - SEQ_MOD if d >= SEQ_MOD // 2 else d


def seq_newer(a: int, b: int) -> bool:
    """True when sequence number ``a`` is after ``b`` (modulo 2**16)."""
    return seq_delta(a, b) > 0


def ts_delta_ms(a: int, b: int) -> int:
    """Signed distance ``a - b`` between two wrapping uint32 millisecond stamps."""
    d = (a - b) % TS_MOD
    return d - TS_MOD if d >= TS_MOD // 2 else d


class ReplayVerdict:
    """Why a message was accepted or dropped (string constants)."""

    ACCEPT = "accept"
    DUPLICATE = "duplicate"  # seq already seen inside the window (replay or link duplicate)
    STALE = "stale"  # too old: seq behind the window, or timestamp too old


@dataclass
class _SenderWindow:
    newest_seq: int
    newest_ts_ms: int
    seen: set[int] = field(default_factory=set)  # seq values accepted within the window


class ReplayWindow:
    """Replay protection for every sender, keyed by (sender id, stream) pairs.

    Parameters
    ----------
    window : int
        How many sequence numbers behind the newest still count as "recent" (accepted once,
        e.g. a message reordered by the link).
    max_age_ms : int
        A message whose timestamp is older than the newest accepted from that sender by more
        than this is stale.
    """

    def __init__(self, window: int = 64, max_age_ms: int = 2000) -> None:
        if window < 1:
            raise ValueError(f"ReplayWindow: window must be >= 1, got {window}")
        self.window = int(window)
        self.max_age_ms = int(max_age_ms)
        self._senders: dict[tuple[int, str], _SenderWindow] = {}

    def check(self, sender: int, seq: int, ts_ms: int, stream: str = "") -> str:
        """Decide on one message and record it when accepted; returns a ``ReplayVerdict``."""
        key = (sender, stream)
        w = self._senders.get(key)
        if w is None:
            self._senders[key] = _SenderWindow(seq, ts_ms, {seq})
            return ReplayVerdict.ACCEPT
        d_seq = seq_delta(seq, w.newest_seq)
        d_ts = ts_delta_ms(ts_ms, w.newest_ts_ms)
        if d_seq > 0:
            if d_ts < -self.max_age_ms:
                return ReplayVerdict.STALE
            w.newest_seq, w.newest_ts_ms = seq, max(ts_ms, w.newest_ts_ms, key=_ts_key(w))
            w.seen.add(seq)
            self._prune(w)
            return ReplayVerdict.ACCEPT
        if d_ts > self.max_age_ms:
            # The sender restarted its sequence (fresh process): follow it. Checked before the
            # duplicate test: the restarted numbering reuses seq values of the old window.
            self._senders[key] = _SenderWindow(seq, ts_ms, {seq})
            return ReplayVerdict.ACCEPT
        if d_seq == 0 or seq in w.seen:
            return ReplayVerdict.DUPLICATE
        if -d_seq < self.window and d_ts >= -self.max_age_ms:
            w.seen.add(seq)
            return ReplayVerdict.ACCEPT
        return ReplayVerdict.STALE

    def _prune(self, w: _SenderWindow) -> None:
        if len(w.seen) > 2 * self.window:
            w.seen = {s for s in w.seen if -seq_delta(s, w.newest_seq) < self.window}


def _ts_key(w: _SenderWindow):
    # max() over wrapping stamps: order by signed distance from the current newest.
    return lambda t: ts_delta_ms(t, w.newest_ts_ms)
