"""Pairing a bag's thermal frames with RGB frames and poses by timestamp (sans-I/O).

Messages are fed as they come out of the bag (``add``), each with its header stamp in
nanoseconds and an opaque payload; :class:`FrameSync` hands back, in thermal-stamp order, one
:class:`Synced` frame per thermal frame, or an :class:`Unpaired` naming what was missing.

* RGB: the RGB frame whose stamp is nearest the thermal frame's, within ``tolerance_ns``
  (ties go to the earlier). An RGB frame may pair with more than one thermal frame (a slower
  RGB camera); RGB frames that pair with none are dropped (a faster one).
* Pose (when asked for): interpolated between the poses on either side of the thermal stamp
  when they are at most ``2 * pose_tolerance_ns`` apart, else the nearest pose within
  ``pose_tolerance_ns``.

An :class:`Unpaired` frame before the missing stream's first message, or after its last (a
camera started late or stopped early), says so (``outside``): the streams' spans differ, which
a reader may take more lightly than a gap inside them. Which it is may be known only later: an
unpaired frame while the missing stream is silent (nothing from it since before the frame, or
nothing yet) is held, without its images, until the stream speaks again (a gap, or, for a
stream that had not started, before its start) or the bag ends (after its end), however long
that is; the frames decided after it wait behind it, so the order holds.

A thermal frame is decided once the RGB (and pose) streams have passed its stamp by the
tolerance, once the thermal stream has moved ``horizon_ns`` past it (which bounds what is held
when a stream stops), or at :meth:`FrameSync.finish`. Streams are assumed to be roughly in
stamp order, as a recorder writes them.

:class:`HeaderStamps` turns header stamps into the stamps paired on: a zero stamp is either
unset (a driver that does not stamp: the log time stands in) or a clock that starts at zero
(simulation time, ``use_sim_time``: a real 0), told apart per topic by the next message.
"""

from __future__ import annotations

import bisect
from collections import deque
from dataclasses import dataclass
from typing import Any

from .ros_pose import interpolate_pose

__all__ = ["FrameSync", "HeaderStamps", "Synced", "Unpaired"]


@dataclass(frozen=True)
class Synced:
    """A thermal frame with its RGB frame and (when asked for) its pose."""

    stamp_ns: int
    thermal: Any
    rgb: Any
    rgb_stamp_ns: int
    pose: dict | None


@dataclass(frozen=True)
class Unpaired:
    """A thermal frame with no RGB frame (``missing="rgb"``) or pose (``"pose"``) in tolerance."""

    stamp_ns: int
    missing: str
    #: the nearest candidate's stamp, or None when the stream had nothing at all
    nearest_ns: int | None
    #: before the missing stream's first message or (at the end) after its last one by more
    #: than the tolerance: the streams' spans differ (a camera started late), not a gap in one
    outside: bool = False


class FrameSync:
    """Pairs thermal frames with RGB frames and poses; see the module docstring."""

    def __init__(
        self,
        tolerance_ns: int,
        *,
        pose_tolerance_ns: int | None = None,
        horizon_ns: int = 2_000_000_000,
    ) -> None:
        if tolerance_ns < 0 or (pose_tolerance_ns is not None and pose_tolerance_ns < 0):
            raise ValueError("tolerances must be >= 0")
        self._tol = int(tolerance_ns)
        self._pose_tol = None if pose_tolerance_ns is None else int(pose_tolerance_ns)
        self._horizon = int(horizon_ns)
        self._thermal: deque[tuple[int, Any]] = deque()
        self._rgb: list[tuple[int, Any]] = []
        self._poses: list[tuple[int, dict]] = []
        self._rgb_max: int | None = None
        self._pose_max: int | None = None
        self._thermal_max: int | None = None
        self._rgb_min: int | None = None
        self._pose_min: int | None = None
        self._final = False
        #: decisions held while a missing stream is silent (Unpaired only: no images held)
        self._tail: list[Synced | Unpaired] = []

    @property
    def pending(self) -> int:
        """Thermal frames held with their images, waiting for their RGB frame or pose."""
        return len(self._thermal) + sum(isinstance(d, Synced) for d in self._tail)

    def add(self, kind: str, stamp_ns: int, item: Any) -> list[Synced | Unpaired]:
        """Feed one message (``kind`` "thermal", "rgb" or "pose"); returns what is decided."""
        stamp_ns = int(stamp_ns)
        if kind == "thermal":
            if self._thermal and stamp_ns < self._thermal[-1][0]:
                items = list(self._thermal)
                bisect.insort(items, (stamp_ns, item), key=lambda e: e[0])
                self._thermal = deque(items)
            else:
                self._thermal.append((stamp_ns, item))
            self._thermal_max = max(stamp_ns, self._thermal_max or stamp_ns)
        elif kind == "rgb":
            bisect.insort(self._rgb, (stamp_ns, item), key=lambda e: e[0])
            self._rgb_max = max(stamp_ns, self._rgb_max if self._rgb_max is not None else stamp_ns)
            self._rgb_min = min(stamp_ns, self._rgb_min if self._rgb_min is not None else stamp_ns)
        elif kind == "pose":
            if self._pose_tol is None:
                return []
            bisect.insort(self._poses, (stamp_ns, item), key=lambda e: e[0])
            self._pose_max = max(
                stamp_ns, self._pose_max if self._pose_max is not None else stamp_ns
            )
            self._pose_min = min(
                stamp_ns, self._pose_min if self._pose_min is not None else stamp_ns
            )
        else:
            raise ValueError(f"unknown kind {kind!r} (thermal, rgb or pose)")
        if kind != "thermal":
            self._prune(stamp_ns - self._horizon)
        return self._release() + self._drain(final=False)

    def _prune(self, floor: int) -> None:
        """Drop RGB frames and poses no thermal frame can still take: older than ``floor`` (a
        horizon behind the stream) and than what the frames held need, so that a stream with
        no thermal frame to pair (a thermal camera started late, a wrong thermal topic in a
        bag without a summary) does not pile up its images."""
        if self._thermal:
            floor = min(floor, self._thermal[0][0] - max(self._tol, self._pose_tol or 0))
        keep = bisect.bisect_left(self._rgb, floor, key=lambda e: e[0])
        del self._rgb[:keep]
        keep = bisect.bisect_right(self._poses, floor, key=lambda e: e[0]) - 1
        if keep > 0:  # the last pose before the floor stays, to interpolate from
            del self._poses[:keep]

    def finish(self) -> list[Synced | Unpaired]:
        """The end of the bag: decide every frame still held."""
        self._final = True
        return self._release() + self._drain(final=True)

    def _span(self, missing: str) -> tuple[int | None, int | None, int]:
        if missing == "rgb":
            return self._rgb_min, self._rgb_max, self._tol
        assert self._pose_tol is not None
        return self._pose_min, self._pose_max, self._pose_tol

    def _silent(self, d: Synced | Unpaired) -> bool:
        """An unpaired frame whose missing stream has said nothing since (or nothing yet)."""
        if self._final or not isinstance(d, Unpaired) or d.outside:
            return False
        _first, last, tol = self._span(d.missing)
        return last is None or last < d.stamp_ns - tol

    def _release(self) -> list[Synced | Unpaired]:
        """The held decisions whose missing stream has spoken since (or the bag ended), with
        ``outside`` as it is now known; the rest stay held, in order."""
        out: list[Synced | Unpaired] = []
        while self._tail and not self._silent(self._tail[0]):
            d = self._tail.pop(0)
            if isinstance(d, Unpaired):
                d = self._unpaired(d.stamp_ns, d.missing, d.nearest_ns)
            out.append(d)
        return out

    def _decidable(self, t: int) -> bool:
        if self._thermal_max is not None and self._thermal_max - t > self._horizon:
            return True
        if self._rgb_max is None or self._rgb_max <= t + self._tol:
            return False
        return self._pose_tol is None or (self._pose_max is not None and self._pose_max >= t)

    def _drain(self, *, final: bool) -> list[Synced | Unpaired]:
        out: list[Synced | Unpaired] = []
        while self._thermal and (final or self._decidable(self._thermal[0][0])):
            t, thermal = self._thermal.popleft()
            d = self._decide(t, thermal)
            if self._tail or self._silent(d):
                self._tail.append(d)  # behind a held frame, or held itself
            else:
                out.append(d)
            floor = (self._thermal[0][0] if self._thermal else t) - self._tol
            keep = bisect.bisect_left(self._rgb, floor, key=lambda e: e[0])
            del self._rgb[:keep]
            keep = bisect.bisect_right(self._poses, floor, key=lambda e: e[0]) - 1
            if keep > 0:
                del self._poses[:keep]
        return out

    def _decide(self, t: int, thermal: Any) -> Synced | Unpaired:
        rgb = _nearest(self._rgb, t)
        if rgb is None or abs(rgb[0] - t) > self._tol:
            return self._unpaired(t, "rgb", None if rgb is None else rgb[0])
        pose = None
        if self._pose_tol is not None:
            pose = self._pose_at(t)
            if not isinstance(pose, dict):
                return self._unpaired(t, "pose", pose)
        return Synced(t, thermal, rgb[1], rgb[0], pose)

    def _unpaired(self, t: int, missing: str, nearest_ns: int | None) -> Unpaired:
        """``t`` unpaired, with the nearest stamp the stream has had (messages long gone
        count: their span is known) and whether ``t`` is outside that span, as now known."""
        first, last, tol = self._span(missing)
        known = [x for x in (nearest_ns, first, last) if x is not None]
        near = min(known, key=lambda x: (abs(x - t), x)) if known else None
        outside = (first is not None and t < first - tol) or (
            self._final and last is not None and t > last + tol
        )
        return Unpaired(t, missing, near, outside)

    def _pose_at(self, t: int) -> dict | int | None:
        """The pose at ``t``, or the nearest pose's stamp (None: no pose at all) when none fits."""
        poses, tol = self._poses, self._pose_tol
        assert tol is not None
        i = bisect.bisect_left(poses, t, key=lambda e: e[0])
        before = poses[i - 1] if i > 0 else None
        after = poses[i] if i < len(poses) else None
        if after is not None and after[0] == t:
            return dict(after[1])
        if before is not None and after is not None and after[0] - before[0] <= 2 * tol:
            return interpolate_pose(before[1], before[0], after[1], after[0], t)
        near = _nearest(poses, t)
        if near is None:
            return None
        if abs(near[0] - t) <= tol:
            return dict(near[1])
        return near[0]


def _nearest(items: list[tuple[int, Any]], t: int) -> tuple[int, Any] | None:
    """The entry of a stamp-sorted list nearest ``t`` (the earlier on a tie), or None."""
    if not items:
        return None
    i = bisect.bisect_left(items, t, key=lambda e: e[0])
    cands = [items[j] for j in (i - 1, i) if 0 <= j < len(items)]
    return min(cands, key=lambda e: (abs(e[0] - t), e[0]))


class HeaderStamps:
    """The stamp of each message, per topic (sans-I/O; see the module docstring).

    Only a topic's first message is in doubt: a zero there is held one message; if the next
    stamp is zero too, the topic is unstamped and both take their log times; if not, the zero
    was the clock's start (simulation time) and is kept. After the first message a zero stamp
    is unset (a clock that has run cannot be back at zero) and takes the log time. A topic's
    lone zero-stamped message at the end of the bag takes its log time.
    """

    def __init__(self) -> None:
        self._known: set[str] = set()  # topics past their first message
        self._held: dict[str, tuple[int, Any]] = {}

    def add(self, topic: str, stamp_ns: int, log_ns: int, item: Any) -> list[tuple[int, Any]]:
        """One message's header stamp and log time; returns ``(stamp_ns, item)`` of the
        messages now resolved (none, while a zero stamp is held; two when it is released)."""
        stamp_ns, log_ns = int(stamp_ns), int(log_ns)
        if topic in self._known:
            return [(stamp_ns or log_ns, item)]
        if topic not in self._held:
            if stamp_ns:
                self._known.add(topic)
                return [(stamp_ns, item)]
            self._held[topic] = (log_ns, item)
            return []
        held_log, held = self._held.pop(topic)
        self._known.add(topic)
        if stamp_ns:
            return [(0, held), (stamp_ns, item)]
        return [(held_log, held), (log_ns, item)]

    def finish(self) -> list[tuple[str, int, Any]]:
        """The end of the bag: ``(topic, log_ns, item)`` of each lone zero-stamped message."""
        out = [(topic, log_ns, item) for topic, (log_ns, item) in self._held.items()]
        self._held.clear()
        return out
