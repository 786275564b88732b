"""How far each sender's mission clock is from ours, from the stamps of its frames alone.

Every frame carries its sender's ``ts_ms``. ``receive time - stamp`` is the sender's clock
offset plus the frame's one-way delay; the delay is never negative, so the minimum of that
difference over a sliding window is the offset plus the *smallest* delay seen (a few ms on the
radio). A sender's stamp plus that minimum is then, on our clock, when it sent the frame, to
within the spread between the smallest and this frame's delay.

The estimate errs one way only: a delayed frame raises the difference, never lowers the
minimum, so a frame never looks fresher than it is. A sender whose clock steps back (a
restart) looks older until its larger offsets have filled the window (``window_s``); one whose
clock steps forward is followed at once. Without clock skew the correction is the smallest
delay, a few ms.

Sans I/O: times in, offsets out.
"""

from __future__ import annotations

import math
from collections import deque

__all__ = ["ClockOffsets"]


class ClockOffsets:
    """Per sender, the minimum of ``now_s - stamp_s`` over the last ``window_s`` seconds, kept
    as one minimum per ``bucket_s`` so that memory stays a few dozen numbers per sender.
    ``window_s=0`` estimates nothing: stamps are taken as they are (the baseline)."""

    def __init__(self, window_s: float = 20.0, bucket_s: float = 1.0) -> None:
        if window_s != 0 and not (window_s > 0 and 0 < bucket_s <= window_s):
            raise ValueError(
                f"ClockOffsets: want 0 < bucket_s <= window_s, got {bucket_s}, {window_s}"
            )
        self.window_s = float(window_s)
        self.bucket_s = float(bucket_s)
        self._buckets: dict[int, deque[list[float]]] = {}
        self._min_s: dict[int, float] = {}  # each sender's minimum over its buckets

    def observe(self, sender: int, stamp_s: float, now_s: float) -> float:
        """Take one frame of ``sender`` stamped ``stamp_s`` (its clock) received at ``now_s``
        (ours); return the stamp on our clock."""
        diff = now_s - stamp_s
        if not self.window_s or not math.isfinite(diff):
            return stamp_s
        q = self._buckets.setdefault(sender, deque())
        start = math.floor(now_s / self.bucket_s) * self.bucket_s
        if q and q[-1][0] == start:
            if diff < q[-1][1]:
                q[-1][1] = diff
            low = self._min_s[sender]
            if diff < low:
                self._min_s[sender] = low = diff
        else:
            q.append([start, diff])
            low = None
        while q[0][0] <= now_s - self.window_s - self.bucket_s:
            q.popleft()  # the newest bucket is never this old: q stays non-empty
            low = None
        if low is None:  # the buckets changed: one pass over a few dozen of them
            self._min_s[sender] = low = min(b[1] for b in q)
        return stamp_s + low

    def offset_s(self, sender: int) -> float:
        """How far ``sender``'s stamps run behind our clock, smallest delay included (0.0 for a
        sender not heard yet)."""
        return self._min_s.get(sender, 0.0) if self._buckets.get(sender) else 0.0

    def forget(self, sender: int) -> None:
        self._buckets.pop(sender, None)
        self._min_s.pop(sender, None)
