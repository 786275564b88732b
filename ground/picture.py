"""The ground's picture of the team, built from radio payloads alone (sans-I/O).

``TeamPicture.offer(key, sender, payload, wall_s)`` takes one received ``guidance`` or
``state/<id>`` payload at receive time ``wall_s`` (any clock; mission time follows from the
messages' own stamps, :class:`MissionClock`) and updates:

* every UAV's latest beacon (pose, velocity, role, mode, GNSS, battery, health) and a short
  trail;
* the newest guidance (``ground.tracker``'s rule) and the leader's current view (its
  polylines, footprint and border runs);
* the fire map (``ground.firemap``): every guidance with a footprint is one view;
* an event log: role, mode and GNSS changes, and handovers (a new leadership term).

A payload that does not decode is counted ``malformed``, one that fails the swarm's key
``unauthenticated``; neither is ever an exception. :meth:`TeamPicture.snapshot` is the JSON
picture every output draws from (the web map's ``/api/state`` is exactly it).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import codec
from ground.firemap import FireMap
from ground.tracker import is_newer_guidance

__all__ = ["MissionClock", "TeamPicture", "UavTrack"]

ROLE_NAMES = {0: "follower", 1: "leader", 2: "candidate"}
MODE_NAMES = {0: "NOMINAL", 1: "DEGRADED", 2: "HANDOVER", 3: "AVOID", 4: "SAFE_HOLD"}
GNSS_NAMES = {0: "nominal", 1: "degraded", 2: "lost"}
_TS_WRAP_S = 2**32 / 1000.0
_AUTH_WORDS = ("not signed", "tag mismatch", "key id")


class MissionClock:
    """Mission time at the ground from the messages' own stamps: ``now = wall - offset``.

    Per sender, the offset is the smallest ``wall_arrival - ts`` over the last ``window_s``
    (the link's delay floor; the agents' clocks are NTP-synchronised, so each floor is the true
    offset plus the fastest delivery); the clock takes the median over senders, so one agent
    whose clock runs ahead (or one odd frame) moves it for a window at most and is outvoted by
    the others.
    """

    def __init__(self, window_s: float = 30.0) -> None:
        self.window_s = window_s
        self._seen: dict[int, deque[tuple[float, float]]] = {}
        self.offset_s: float | None = None

    def observe(self, ts_s: float, wall_s: float, sender: int = 0) -> None:
        seen = self._seen.setdefault(sender, deque())
        seen.append((wall_s, wall_s - ts_s))
        while seen and wall_s - seen[0][0] > self.window_s:
            seen.popleft()
        floors = sorted(min(off for _, off in obs) for obs in self._seen.values() if obs)
        self.offset_s = floors[len(floors) // 2] if floors else None

    def now_s(self, wall_s: float) -> float | None:
        return None if self.offset_s is None else wall_s - self.offset_s


@dataclass
class UavTrack:
    """One UAV as its beacons describe it (ENU metres, mission seconds)."""

    id: int
    state: codec.State
    t_s: float  # mission time of the beacon (its ts_ms)
    heard_s: float  # when the ground received it
    trail: deque = field(default_factory=lambda: deque(maxlen=120))

    @property
    def heading_deg(self) -> float:
        """Heading for people: degrees clockwise from north, [0, 360)."""
        return (90.0 - math.degrees(self.state.pose.yaw_rad)) % 360.0

    @property
    def speed_mps(self) -> float:
        return math.hypot(self.state.vx_mps, self.state.vy_mps)

    @property
    def course_deg(self) -> float:
        """Course over ground, degrees clockwise from north (the heading when hovering)."""
        if self.speed_mps < 0.5:
            return self.heading_deg
        return (90.0 - math.degrees(math.atan2(self.state.vy_mps, self.state.vx_mps))) % 360.0


class TeamPicture:
    """What the ground knows of the team and the fire (see the module doc).

    Parameters
    ----------
    key : the swarm's codec key, or None (frames are then not checked; see ``codec.decode``).
    map_cell_m, stale_s : the fire map's raster cell and staleness threshold.
    guidance_stale_s : guidance older than this raises the ``stale`` banner.
    max_events : how many events the picture keeps.
    """

    def __init__(
        self,
        key=None,
        *,
        map_cell_m: float = 1.0,
        stale_s: float = 120.0,
        guidance_stale_s: float = 5.0,
        max_events: int = 200,
    ) -> None:
        self.key = key
        self.uavs: dict[int, UavTrack] = {}
        self.guidance: codec.Guidance | None = None
        self.guidance_heard_s: float | None = None
        self.firemap = FireMap(map_cell_m, stale_s)
        self.guidance_stale_s = guidance_stale_s
        self.events: deque[dict] = deque(maxlen=max_events)
        self.events_total = 0  # every event raised so far (``events`` keeps the newest)
        self.clock = MissionClock()
        self.revision = 0  # bumped on every change an output may want to redraw
        self.map_revision = 0  # bumped when the fire map changed
        self.counts = {
            "guidance": 0,
            "state": 0,
            "malformed": 0,
            "unauthenticated": 0,
            "older": 0,
            "views": 0,
            "views_out_of_range": 0,
        }

    # -- input --------------------------------------------------------------------------------

    def now_s(self, wall_s: float) -> float | None:
        """Mission time at receive time ``wall_s`` (None before the first valid message)."""
        return self.clock.now_s(wall_s)

    def offer(self, key: str, sender: int, payload: bytes, wall_s: float) -> list[dict]:
        """One received payload; the events it raised (also appended to :attr:`events`)."""
        try:
            msg = codec.decode(payload, key=self.key)
        except codec.DecodeError as exc:
            auth = self.key is not None and any(w in str(exc) for w in _AUTH_WORDS)
            self.counts["unauthenticated" if auth else "malformed"] += 1
            return []
        wrong_key = (key == "guidance") != isinstance(msg, codec.Guidance)
        if wrong_key or msg.sender != sender:
            self.counts["malformed"] += 1
            return []
        ts_s = msg.ts_ms / 1000.0
        if self.clock.offset_s is not None:
            ts_s = _unwrap(ts_s, self.clock.now_s(wall_s))
        self.clock.observe(ts_s, wall_s, msg.sender)
        now_s = self.clock.now_s(wall_s)
        if isinstance(msg, codec.State):
            return self._on_state(msg, now_s)
        return self._on_guidance(msg, now_s)

    def _on_state(self, msg: codec.State, now_s: float) -> list[dict]:
        self.counts["state"] += 1
        t_s = _unwrap(msg.ts_ms / 1000.0, now_s)
        old = self.uavs.get(msg.sender)
        if old is not None and t_s <= old.t_s:
            return []  # an older beacon than the one shown
        events = []
        if old is None:
            events.append(
                self._event(
                    t_s,
                    "joined",
                    msg.sender,
                    f"UAV {msg.sender} joined as {ROLE_NAMES.get(int(msg.role))}",
                )
            )
        else:
            for name, attr, names in (
                ("role", "role", ROLE_NAMES),
                ("mode", "mode", MODE_NAMES),
                ("gnss", "gnss", GNSS_NAMES),
            ):
                a, b = int(getattr(old.state, attr)), int(getattr(msg, attr))
                if a != b:
                    text = f"UAV {msg.sender} {name} {names.get(a, a)} -> {names.get(b, b)}"
                    events.append(self._event(t_s, name, msg.sender, text, old=a, new=b))
        track = old or UavTrack(msg.sender, msg, t_s, now_s)
        track.state, track.t_s, track.heard_s = msg, t_s, now_s
        track.trail.append((t_s, msg.pose.x_m, msg.pose.y_m))
        self.uavs[msg.sender] = track
        self.revision += 1
        return events

    def _on_guidance(self, msg: codec.Guidance, now_s: float) -> list[dict]:
        self.counts["guidance"] += 1
        if not is_newer_guidance(msg, self.guidance):
            self.counts["older"] += 1
            return []
        events = []
        old = self.guidance
        t_s = _unwrap(msg.ts_ms / 1000.0, now_s)
        if old is not None and msg.term > old.term:
            text = f"leader {old.sender} -> {msg.sender}, term {msg.term}"
            events.append(
                self._event(
                    t_s,
                    "handover",
                    msg.sender,
                    text,
                    old=old.sender,
                    new=msg.sender,
                    term=int(msg.term),
                )
            )
        self.guidance, self.guidance_heard_s = msg, now_s
        if msg.footprint:
            polys = [p.points for p in msg.polylines]
            try:
                added = self.firemap.add_view(
                    t_s, msg.footprint, polys, [p.closed for p in msg.polylines]
                )
            except ValueError:  # beyond the map's extent: a view no team of ours can take
                self.counts["views_out_of_range"] += 1
                added = False
            if added:
                self.counts["views"] += 1
                self.map_revision += 1
        self.revision += 1
        return events

    def _event(self, t_s: float, kind: str, agent: int, text: str, **extra) -> dict:
        event = {"t_s": round(t_s, 3), "kind": kind, "agent": agent, "text": text, **extra}
        self.events.append(event)
        self.events_total += 1
        return event

    # -- reading ------------------------------------------------------------------------------

    @property
    def leader(self) -> int | None:
        return None if self.guidance is None else self.guidance.sender

    def guidance_age_s(self, now_s: float) -> float | None:
        if self.guidance is None:
            return None
        return now_s - _unwrap(self.guidance.ts_ms / 1000.0, now_s)

    def stale(self, now_s: float) -> bool:
        age = self.guidance_age_s(now_s)
        return age is None or age > self.guidance_stale_s

    def uav_entries(self, now_s: float, *, trail_s: float = 60.0) -> list[dict]:
        """Every UAV as the snapshot shows it (cheap: no fire map work)."""
        uavs = []
        for i, tr in sorted(self.uavs.items()):
            st = tr.state
            uavs.append(
                {
                    "id": i,
                    "role": ROLE_NAMES.get(int(st.role), str(int(st.role))),
                    "mode": MODE_NAMES.get(int(st.mode), str(int(st.mode))),
                    "gnss": GNSS_NAMES.get(int(st.gnss), str(int(st.gnss))),
                    "x_m": round(st.pose.x_m, 2),
                    "y_m": round(st.pose.y_m, 2),
                    "z_m": round(st.pose.z_m, 2),
                    "heading_deg": round(tr.heading_deg, 1),
                    "course_deg": round(tr.course_deg, 1),
                    "speed_mps": round(tr.speed_mps, 2),
                    "vx_mps": st.vx_mps,
                    "vy_mps": st.vy_mps,
                    "vz_mps": st.vz_mps,
                    "battery": round(st.battery_frac, 3),
                    "health": round(st.health, 3),
                    "pos_sigma_m": st.pos_sigma_m,
                    "term": int(st.term),
                    "leader": int(st.leader),
                    "beacon_age_s": round(now_s - tr.t_s, 2),
                    "trail": [
                        [round(x, 1), round(y, 1)] for t, x, y in tr.trail if now_s - t <= trail_s
                    ],
                }
            )
        return uavs

    def snapshot(self, now_s: float, *, trail_s: float = 60.0) -> dict:
        """The picture as JSON-ready data (ENU metres; headings in degrees from north)."""
        g = self.guidance
        age = self.guidance_age_s(now_s)
        uavs = self.uav_entries(now_s, trail_s=trail_s)
        view = None
        if g is not None:
            view = {
                "leader": g.sender,
                "term": int(g.term),
                "seq": int(g.seq),
                "age_s": None if age is None else round(age, 2),
                "gsd_m": g.gsd_m,
                "eps_m": g.eps_m,
                "footprint": [list(p) for p in g.footprint],
                "polylines": [
                    {
                        "points": [[round(x, 2), round(y, 2)] for x, y in p.points],
                        "closed": p.closed,
                        "border": [list(r) for r in p.border],
                    }
                    for p in g.polylines
                ],
            }
        fm = self.firemap
        stretches = [
            {
                "points": [[round(float(x), 2), round(float(y), 2)] for x, y in s.points_m],
                "status": s.status,
                "ring": s.ring,
                "age_s": None if math.isnan(s.seen_s) else round(now_s - s.seen_s, 1),
            }
            for s in fm.stretches(now_s)
        ]
        return {
            "t_s": round(now_s, 3),
            "leader": self.leader,
            "term": None if g is None else int(g.term),
            "guidance_age_s": None if age is None else round(age, 2),
            "stale": self.stale(now_s),
            "uavs": uavs,
            "view": view,
            "map": {
                "burned_area_m2": round(fm.burned_area_m2(), 1),
                "views": fm.views,
                "stale_s": fm.stale_s,
                "rings": [
                    [[round(float(x), 2), round(float(y), 2)] for x, y in r] for r in fm.rings()
                ],
                "stretches": stretches,
            },
            "events": list(self.events)[-50:],
            "counts": dict(self.counts),
        }


def _unwrap(ts_s: float, now_s: float) -> float:
    """A ts (mod 2^32 ms) placed in the wrap period nearest to ``now_s``."""
    k = round((now_s - ts_s) / _TS_WRAP_S)
    return ts_s + k * _TS_WRAP_S
