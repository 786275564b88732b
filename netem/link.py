"""One directed, impaired link: packets go in with ``offer``, come out with ``poll``.

Sans-I/O: time is an argument (seconds on any monotonic clock the caller chooses — simulated
mission time on the in-memory bus, a monotonic wall clock in a Zenoh process). Nothing here reads a
clock, sleeps or spawns threads; a lock only makes ``offer`` (e.g. from a subscriber callback)
and ``poll`` (from the agent loop) safe to call from different threads.
"""

from __future__ import annotations

import heapq
import random
import threading
from dataclasses import asdict, dataclass

from netem.models import DelaySampler, LossProcess, ReorderGate, flip_random_bit
from netem.params import LinkSpec
from netem.seeds import substream_seed
from netem.spec import parse_spec

__all__ = ["Link", "LinkStats"]


@dataclass
class LinkStats:
    """Per-link accounting, in packets (copies, for the delivery side).

    Attributes
    ----------
    offered : int
        Packets given to ``offer``.
    delivered : int
        Copies returned by ``poll`` (duplicates included).
    dropped : int
        Packets lost: by the loss model, plus copies tail-dropped at the queue limit.
    dropped_queue : int
        The part of ``dropped`` due to the queue limit.
    duplicated : int
        Extra copies made by duplication.
    corrupted : int
        Copies with a bit flipped.
    delayed : int
        Copies due later than the time they were offered (delay, jitter or rate queueing).
    reordered : int
        Copies delivered while a copy of an earlier-offered packet was still in the link (they
        overtook it: jitter or netem-style reorder).
    """

    offered: int = 0
    delivered: int = 0
    dropped: int = 0
    dropped_queue: int = 0
    duplicated: int = 0
    corrupted: int = 0
    delayed: int = 0
    reordered: int = 0

    def as_dict(self) -> dict[str, int]:
        """The counters as a plain dict (JSON-ready)."""
        return asdict(self)

    @property
    def in_flight(self) -> int:
        """Copies accepted but not yet delivered."""
        return self.offered + self.duplicated - self.dropped - self.delivered


class Link:
    """One directed sender → receiver link with the impairments of a :class:`LinkSpec`.

    Parameters
    ----------
    spec : LinkSpec | str | None
        The impairments (a spec string is parsed; None is a perfect link).
    seed : int
        The link's seed, e.g. ``netem.link_seed(run_seed, sender, receiver)``. Same spec, same
        seed and same sequence of ``offer`` calls give the same deliveries, in any process.

    Notes
    -----
    ``offer`` times should not decrease (a decreasing time is treated as "now" for the rate
    limiter, which never schedules a send before the previous one ends).
    """

    def __init__(self, spec: LinkSpec | str | None = None, seed: int = 0) -> None:
        if spec is None:
            spec = LinkSpec()
        elif isinstance(spec, str):
            spec = parse_spec(spec)
        self.spec = spec
        self.seed = int(seed)
        self.stats = LinkStats()
        self._perfect = spec.is_perfect and spec.reorder is None
        self._loss = LossProcess(spec.loss, substream_seed(seed, "loss"))
        self._delay = DelaySampler(spec.delay, substream_seed(seed, "delay"))
        self._reorder = ReorderGate(spec.reorder, substream_seed(seed, "reorder"))
        self._dup_rng = random.Random(substream_seed(seed, "dup"))
        self._corrupt_rng = random.Random(substream_seed(seed, "corrupt"))
        self._lock = threading.Lock()
        # pending copies: (due_s, tie-break order, packet seq, payload)
        self._pending: list[tuple[float, int, int, bytes]] = []
        self._pending_seqs: list[int] = []  # min-heap with lazy deletion via _seq_refs
        self._seq_refs: dict[int, int] = {}
        self._inflight_due_s: list[float] = []  # due times, for the queue limit
        self._order = 0
        self._seq = 0
        self._tx_free_s = float("-inf")  # when the rate limiter's serialiser is next idle

    # -- sending side --------------------------------------------------------------------------

    def offer(self, payload: bytes, now_s: float) -> None:
        """Hand one packet to the link at time ``now_s`` (seconds). Never raises for loss."""
        with self._lock:
            stats = self.stats
            stats.offered += 1
            seq = self._seq
            self._seq += 1
            if self._perfect:
                # no queue limit applies, so the due time is not tracked for it
                self._enqueue(now_s, seq, payload, track_due=False)
                return
            if self._loss.drop():
                stats.dropped += 1
                return
            copies = 1
            if self.spec.dup and self._dup_rng.random() < self.spec.dup:
                copies = 2
                stats.duplicated += 1
            for _ in range(copies):
                self._admit(payload, seq, now_s)

    def _admit(self, payload: bytes, seq: int, now_s: float) -> None:
        spec, stats = self.spec, self.stats
        if spec.corrupt and self._corrupt_rng.random() < spec.corrupt and payload:
            payload = flip_random_bit(payload, self._corrupt_rng)
            stats.corrupted += 1
        if self._count_in_flight(now_s) >= spec.limit_pkts:
            stats.dropped += 1
            stats.dropped_queue += 1
            return
        ready_s = now_s
        if spec.rate_bps is not None:
            # a FIFO serialiser: transmission starts when the previous one ends
            start_s = max(now_s, self._tx_free_s)
            self._tx_free_s = start_s + len(payload) * 8.0 / spec.rate_bps
            ready_s = self._tx_free_s
        if not spec.delay.is_zero and not self._reorder.send_now():
            ready_s += self._delay.sample_s()
        if ready_s > now_s:
            stats.delayed += 1
        self._enqueue(ready_s, seq, payload)

    def _count_in_flight(self, now_s: float) -> int:
        # copies due by now_s have left the link even if nobody has polled them yet
        due = self._inflight_due_s
        while due and due[0] <= now_s:
            heapq.heappop(due)
        return len(due)

    def _enqueue(self, due_s: float, seq: int, payload: bytes, *, track_due: bool = True) -> None:
        heapq.heappush(self._pending, (due_s, self._order, seq, payload))
        if track_due:
            # pruned by _count_in_flight on the next admission, so it stays under the limit
            heapq.heappush(self._inflight_due_s, due_s)
        self._order += 1
        if seq not in self._seq_refs:
            heapq.heappush(self._pending_seqs, seq)
            self._seq_refs[seq] = 0
        self._seq_refs[seq] += 1

    # -- receiving side ------------------------------------------------------------------------

    def poll(self, now_s: float) -> list[bytes]:
        """Every copy due by ``now_s``, in delivery order (due time, then offer order)."""
        return [payload for _, payload in self.poll_timed(now_s)]

    def poll_timed(self, now_s: float) -> list[tuple[float, bytes]]:
        """:meth:`poll`, each copy with the time it became due (seconds, at most ``now_s``)."""
        out: list[tuple[float, bytes]] = []
        with self._lock:
            pending = self._pending
            while pending and pending[0][0] <= now_s:
                due_s, _, seq, payload = heapq.heappop(pending)
                refs = self._seq_refs[seq] - 1
                if refs:
                    self._seq_refs[seq] = refs
                else:
                    del self._seq_refs[seq]
                seqs = self._pending_seqs
                while seqs and seqs[0] not in self._seq_refs:
                    heapq.heappop(seqs)
                if seqs and seqs[0] < seq:
                    self.stats.reordered += 1
                out.append((due_s, payload))
            self.stats.delivered += len(out)
        return out

    def next_due_s(self) -> float | None:
        """When the next copy becomes deliverable (seconds), or None when the link is empty."""
        with self._lock:
            return self._pending[0][0] if self._pending else None

    def __repr__(self) -> str:
        return f"Link({self.spec.to_text()!r}, seed={self.seed})"
