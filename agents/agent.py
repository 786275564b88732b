"""The sans-I/O agent: ``Agent.handle(event, now_s) -> list[Action]``.

One class plays both roles; the role comes from ``election.Leadership`` and can change at any
tick. The mode comes from ``statemachine.MissionStateMachine``; this module only turns
observations into triggers and modes into commands:

* NOMINAL / DEGRADED: the leader flies ``tangent_follow`` along its latest perimeter; a
  follower flies its formation slot. DEGRADED uses the same commands on the dead-reckoned
  navigation solution.
* HANDOVER: followers keep the propagated formation target while the election runs.
* AVOID: the collision-buffer repulsion replaces the horizontal command.
* SAFE_HOLD: stop, climb to the safe altitude (own layer) and hold.

Messages are ``codec.Guidance`` / ``codec.State`` objects already decoded and replay-checked
by the runtime. Nothing here reads a clock or touches a socket.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

import codec
from agents import events as ev
from agents.clock import ClockOffsets
from agents.election import Leadership
from agents.follower import FollowerDuty
from agents.formation import (
    LeaderEstimate,
    LeaderTrack,
    avoidance,
    limit_velocity,
    turn_first,
)
from agents.health import health_score
from agents.leader import LeaderDuty
from agents.params import AgentParams
from agents.replay import SEQ_MOD, TS_MOD, ts_delta_ms
from agents.statemachine import MissionStateMachine, Mode, Trigger
from agents.tangent import border_runs

#: The window over which a peer's beacons make the link quality, s.
LINK_WINDOW_S = 2.0

__all__ = ["Agent"]


@dataclass
class _Peer:
    t_s: float
    xyz: np.ndarray
    v: np.ndarray
    role: int
    mode: int
    leader: int


class Agent(LeaderDuty, FollowerDuty):
    """One UAV's decisions. Feed it events; execute the actions it returns."""

    def __init__(self, params: AgentParams, now_s: float = 0.0) -> None:
        self.p = params
        self.id = params.agent_id
        self.sm = MissionStateMachine()
        self.lead = Leadership(
            params.agent_id, params.start_leader, now_s, params.election_config()
        )
        self.nav: ev.NavSolution | None = None
        self.peers: dict[int, _Peer] = {}
        #: per peer, receive times of its beacons within the link-quality window
        self.beacon_rx: dict[int, deque[float]] = {}
        self._first_beacon_s: dict[int, float] = {}  # per peer, when its first beacon came
        self._health_cache: tuple[float, float] | None = None  # (now_s, health) of this tick
        #: each peer's clock offset, from its stamps: its frames' times are put on our clock
        self.clocks = ClockOffsets(params.clock_window_s)
        self.leader_est: LeaderEstimate | None = None
        #: (the estimate it started from, how far the follower has flown it along the perimeter)
        self._propagated: tuple[LeaderEstimate, LeaderEstimate] | None = None
        self.track = LeaderTrack()
        self.cmd_v = np.zeros(3)
        self.target_xy: np.ndarray | None = None
        self.battery_frac = 1.0
        # Perimeter picture: own (leader) or received (follower).
        self.perimeter: tuple[np.ndarray, ...] = ()
        self.perimeter_closed: tuple[bool, ...] = ()
        self.perimeter_footprint: np.ndarray | None = None
        #: per perimeter polyline, the runs of segments on the footprint's border (not fire)
        self.perimeter_border: tuple[tuple[tuple[int, int], ...], ...] = ()
        #: the perception's confidence in ``perimeter`` (None: not known)
        self.perimeter_confidence: float | None = None
        self.perimeter_src: dict = {}
        self.frame_gsd_m = 0.0
        # The simplification tolerance already applied to ``perimeter`` (own frame: the
        # pipeline's k·GSD; received: the sender's wire eps). It travels with the perimeter.
        self.perimeter_eps_m = 0.0
        self.confidence = 1.0
        self.last_tangent: ev.SetVelocity | None = None
        self._leader_heading: float | None = None
        self._leader_curv: float | None = None
        self._leader_speed: float | None = None
        self._tick_dt = 1.0 / params.control_hz
        # Schedules and counters.
        self._next_beacon_s = now_s + (self.id % 7) * 0.013  # desynchronise beacons
        self._next_guidance_s = now_s
        self._last_tick_s = now_s
        self._seq = {"guidance": 0, "state": 0}
        self.guidance_rx: list[tuple[float, float, int, int, int]] = []  # recv, ts, snd, term, seq
        self.last_valid_guidance_s: float | None = None
        self.last_valid_guidance_ts_s: float | None = None
        self.sent_guidance: list[dict] = []
        self._changes_seen = 0
        self._forced = False

    # ---- facade ---------------------------------------------------------------------------

    @property
    def role(self) -> int:
        return int(self.lead.role)

    @property
    def is_leader(self) -> bool:
        return self.lead.is_leader

    @property
    def mode(self) -> Mode:
        return self.sm.mode

    def handle(self, event: ev.Event, now_s: float) -> list[ev.Action]:
        """Process one event at mission time ``now_s``; return the actions to execute."""
        actions: list[ev.Action] = []
        if isinstance(event, ev.NavSolution):
            self._on_nav(event, actions)
        elif isinstance(event, ev.MessageReceived):
            self._on_message(event, now_s, actions)
        elif isinstance(event, ev.SensorFrame):
            self._on_frame(event)
        elif isinstance(event, ev.PeerLost):
            self.lead.on_peer_lost(event.peer_id, now_s)
            self.peers.pop(event.peer_id, None)
            self.clocks.forget(event.peer_id)
            actions.append(ev.Log("peer_lost", {"peer": event.peer_id}))
        elif isinstance(event, ev.PeerFound):
            actions.append(ev.Log("peer_found", {"peer": event.peer_id}))
        elif isinstance(event, ev.Tick):
            self._on_tick(event, now_s, actions)
        self._leadership_actions(now_s, actions)
        return actions

    # ---- inputs ---------------------------------------------------------------------------

    def _fire(self, trigger: Trigger, actions: list[ev.Action]) -> None:
        old, new = self.sm.fire(trigger)
        if old != new:
            actions.append(ev.ChangeState(int(old), int(new), trigger.value))

    def _on_nav(self, nav: ev.NavSolution, actions: list[ev.Action]) -> None:
        self.nav = nav
        f = self.sm.facts
        if nav.dr_timed_out and not f.dr_expired:
            self._fire(Trigger.DR_TIMEOUT, actions)
        elif nav.gnss_degraded and f.gnss_ok:
            self._fire(Trigger.GNSS_DEGRADED, actions)
        elif not nav.gnss_degraded and not f.gnss_ok:
            self._fire(Trigger.GNSS_RECOVERED, actions)

    def _on_frame(self, frame: ev.SensorFrame) -> None:
        if not self.is_leader:
            return
        self.confidence = float(frame.confidence)
        if frame.polylines_m:
            self.perimeter = tuple(np.asarray(p, dtype=np.float64) for p in frame.polylines_m)
            self.perimeter_closed = tuple(frame.closed)
            self.perimeter_footprint = (
                np.asarray(frame.footprint_m, dtype=np.float64) if frame.footprint_m else None
            )
            self.perimeter_confidence = float(frame.confidence)
            tol = self.p.tangent.border_tol_m
            self.perimeter_border = tuple(
                border_runs(p, c, self.perimeter_footprint, tol)
                for p, c in zip(self.perimeter, self.perimeter_closed, strict=True)
            )
            self.frame_gsd_m = float(frame.gsd_m)
            self.perimeter_eps_m = float(frame.eps_m)
            self.perimeter_src = {"sender": self.id, "frame_t_s": frame.t_s}

    def _on_message(self, msg_ev: ev.MessageReceived, now_s: float, actions: list) -> None:
        msg, sender = msg_ev.message, msg_ev.sender_id
        if isinstance(msg, codec.State):
            self._on_state(sender, msg, now_s, msg_ev.recv_s)
        elif isinstance(msg, codec.Guidance):
            self._on_guidance(sender, msg, now_s, actions, msg_ev.recv_s)

    def _msg_time_s(self, ts_ms: int, now_s: float) -> float:
        """Unwrap a uint32 ms stamp to the mission second nearest ``now_s``."""
        now_ms = round(now_s * 1000.0)
        return (now_ms + ts_delta_ms(int(ts_ms), now_ms)) / 1000.0

    def _on_state(self, sender: int, msg, now_s: float, recv_s: float) -> None:
        # the offset from arrival − stamp: a beacon handled a tick after it arrived must not
        # make its sender's clock look that much behind (and its frames that much fresher)
        t_msg = self.clocks.observe(sender, self._msg_time_s(msg.ts_ms, now_s), recv_s)
        pose = msg.pose
        self.peers[sender] = _Peer(
            t_msg,
            np.array([pose.x_m, pose.y_m, pose.z_m]),
            np.array([msg.vx_mps, msg.vy_mps, msg.vz_mps]),
            int(msg.role),
            int(msg.mode),
            int(msg.leader),
        )
        rx = self.beacon_rx.setdefault(sender, deque())
        self._first_beacon_s.setdefault(sender, now_s)
        rx.append(now_s)
        while now_s - rx[0] > LINK_WINDOW_S:
            rx.popleft()
        self.lead.on_state(sender, msg, now_s)
        if sender == self.lead.leader and int(msg.role) == 1 and int(msg.term) == self.lead.term:
            self._update_leader_estimate(t_msg, pose, msg.vx_mps, msg.vy_mps)

    def _on_guidance(self, sender: int, msg, now_s: float, actions: list, recv_s: float) -> None:
        # the lease runs from the guidance's arrival: a process handles it at its next tick
        accepted = self.lead.on_guidance(sender, msg, recv_s)
        if not accepted:
            actions.append(ev.Log("guidance_ignored", {"sender": sender, "term": int(msg.term)}))
            return
        stamp_s = self._msg_time_s(msg.ts_ms, now_s)  # on the sender's clock
        t_msg = self.clocks.observe(sender, stamp_s, recv_s)  # on ours
        # the record keeps the stamp as sent and the arrival (a process handles deliveries at
        # its next tick): arrival - stamp is the link's latency figure
        self.guidance_rx.append((recv_s, stamp_s, sender, int(msg.term), int(msg.seq)))
        self.last_valid_guidance_s = recv_s
        self.last_valid_guidance_ts_s = t_msg
        pose = msg.pose
        v = float(msg.v_mps)
        self._update_leader_estimate(
            t_msg, pose, v * math.cos(pose.yaw_rad), v * math.sin(pose.yaw_rad)
        )
        if msg.polylines:
            self.perimeter = tuple(
                np.asarray(pl.points, dtype=np.float64).reshape(-1, 2) for pl in msg.polylines
            )
            self.perimeter_closed = tuple(bool(pl.closed) for pl in msg.polylines)
            # the leader's meaning of the perimeter: its frame's footprint, and which segments
            # run along that footprint's border (the camera's edge, not the fire's)
            self.perimeter_footprint = (
                np.asarray(msg.footprint, dtype=np.float64) if msg.footprint else None
            )
            self.perimeter_border = tuple(tuple(pl.border) for pl in msg.polylines)
            self.perimeter_confidence = msg.confidence
            self.perimeter_src = {
                "sender": sender,
                "term": int(msg.term),
                "seq": int(msg.seq),
                "ts_s": t_msg,
                "pose": [pose.x_m, pose.y_m, pose.z_m, pose.yaw_rad],
                "recv_s": recv_s,
            }
            self.frame_gsd_m = float(msg.gsd_m)
            self.perimeter_eps_m = float(msg.eps_m)

    def _update_leader_estimate(self, t_s: float, pose, vx: float, vy: float) -> None:
        old = self.leader_est
        if old is not None and t_s <= old.t_s:
            return  # an older sample than what we have (beacon and guidance interleave)
        w = 0.0
        if old is not None and 0.05 < t_s - old.t_s < 2.0:
            course_new = math.atan2(vy, vx)
            course_old = math.atan2(old.vy_mps, old.vx_mps)
            dpsi = (course_new - course_old + math.pi) % (2 * math.pi) - math.pi
            moving = min(math.hypot(vx, vy), math.hypot(old.vx_mps, old.vy_mps)) > 1.0
            w_raw = dpsi / (t_s - old.t_s) if moving else 0.0
            w_max = 0.5  # rad/s: no airframe of ours turns faster along a front
            w_raw = max(-w_max, min(w_max, w_raw))
            w = 0.6 * old.yaw_rate_radps + 0.4 * w_raw
        self.leader_est = LeaderEstimate(t_s, pose.x_m, pose.y_m, pose.z_m, pose.yaw_rad, vx, vy, w)
        self.track.add((pose.x_m, pose.y_m))

    # ---- leadership bookkeeping -----------------------------------------------------------

    def _leadership_actions(self, now_s: float, actions: list[ev.Action]) -> None:
        changes = self.lead.changes
        while self._changes_seen < len(changes):
            reason, old_role, term, leader = changes[self._changes_seen]
            self._changes_seen += 1
            actions.append(ev.ChangeRole(old_role, self.role, term, leader, reason))
            old_role = self.role
            if reason in ("higher_term", "lower_id_claimant", "claimed"):
                self.track.clear()
                if leader != self.id:
                    self.leader_est = None
            if reason == "claimed":
                self._next_guidance_s = now_s  # announce the new term at once
        f = self.sm.facts
        if self.lead.in_handover and f.leader_ok:
            resigned = self.lead.resigned_at_s is not None
            self._fire(Trigger.LEADER_WEAK if resigned else Trigger.LEADER_LOST, actions)
        elif not self.lead.in_handover and not f.leader_ok and self.lead.has_valid_leader(now_s):
            self._fire(Trigger.LEADER_ELECTED, actions)

    # ---- periodic duties ------------------------------------------------------------------

    def health(self, now_s: float) -> float:
        """The health score at ``now_s`` (computed once per instant: the tick and the beacon
        it sends ask for the same one)."""
        cached = self._health_cache
        if cached is not None and cached[0] == now_s:
            return cached[1]
        gnss = self.nav.gnss_status if self.nav is not None else 0
        h = health_score(self.battery_frac, gnss, self.link_quality(now_s), self.confidence)
        self._health_cache = (now_s, h)
        return h

    def link_quality(self, now_s: float) -> float:
        """Mean over the peers we know of the share of their expected beacons heard in the
        last ``LINK_WINDOW_S`` (beacons are expected only since a peer was first heard)."""
        total, n = 0.0, 0
        for peer, rx in self.beacon_rx.items():
            if peer not in self.peers:
                continue
            while rx and now_s - rx[0] > LINK_WINDOW_S:
                rx.popleft()
            span = min(LINK_WINDOW_S, now_s - self._first_beacon_s[peer] + 1.0 / self.p.beacon_hz)
            expected = max(1.0, self.p.beacon_hz * span)
            total += min(1.0, len(rx) / expected)
            n += 1
        return total / n if n else 1.0

    def _on_tick(self, tick: ev.Tick, now_s: float, actions: list[ev.Action]) -> None:
        dt = max(1e-3, now_s - self._last_tick_s)
        self._last_tick_s = now_s
        self._tick_dt = dt
        self.battery_frac = float(tick.battery_frac)
        if self.p.force_claim is not None and now_s >= self.p.force_claim[0] and not self._forced:
            self._forced = True
            self.lead.force_claim(int(self.p.force_claim[1]))
        self.lead.tick(now_s, self.health(now_s))
        self._leadership_actions(now_s, actions)
        if self.nav is None:
            return
        cmd = self._command(now_s, actions)
        cmd[:2] = turn_first(cmd[:2], np.array([self.nav.vx_mps, self.nav.vy_mps]))
        limits = self.p.formation_params
        cmd[:2] = limit_velocity(cmd[:2], self.cmd_v[:2], dt, limits.v_max_mps, limits.a_max_mps2)
        cmd[2] = float(np.clip(cmd[2], -self.p.v_climb_mps, self.p.v_climb_mps))
        self.cmd_v = cmd
        actions.append(ev.SetVelocity(float(cmd[0]), float(cmd[1]), float(cmd[2])))
        if now_s >= self._next_beacon_s:
            self._next_beacon_s = max(self._next_beacon_s + 1.0 / self.p.beacon_hz, now_s)
            actions.append(ev.Publish(f"state/{self.id}", self._state_msg(now_s)))
        if self.is_leader and now_s >= self._next_guidance_s:
            self._next_guidance_s = max(self._next_guidance_s + 1.0 / self.p.guidance_hz, now_s)
            actions.append(ev.Publish("guidance", self._guidance_msg(now_s)))

    def _peer_positions(self, now_s: float) -> dict[int, np.ndarray]:
        out = {}
        for i, pr in self.peers.items():
            age = now_s - pr.t_s
            if age <= self.p.peer_fresh_s:
                out[i] = pr.xyz + pr.v * min(age, 1.0)
        return out

    def _command(self, now_s: float, actions: list[ev.Action]) -> np.ndarray:
        nav = self.nav
        me = np.array([nav.x_m, nav.y_m, nav.z_m])
        mode = self.sm.mode
        alt_target = self.p.layer_alt_m
        if mode == Mode.SAFE_HOLD:
            alt_target = self.p.safe_alt_m + self.p.layer_step_m * (self.id % self.p.n_layers)
            return np.array([0.0, 0.0, self.p.k_alt_per_s * (alt_target - nav.z_m)])
        # Collision buffers first: they override everything below.
        peers = self._peer_positions(now_s)
        rep, conflict, _ = avoidance(me, list(peers.values()), self.p.avoid, mode == Mode.AVOID)
        if conflict and self.sm.facts.buffer_clear:
            self._fire(Trigger.BUFFER_BREACH, actions)
        elif not conflict and not self.sm.facts.buffer_clear:
            self._fire(Trigger.BUFFER_CLEAR, actions)
        vz = self.p.k_alt_per_s * (alt_target - nav.z_m)
        if self.sm.mode == Mode.AVOID:
            return np.array([rep[0], rep[1], vz + rep[2]])
        h = self._leader_command(me) if self.is_leader else self._follower_command(me, now_s, peers)
        return np.array([h[0], h[1], vz])

    # ---- the beacon -----------------------------------------------------------------------

    def _next_seq(self, stream: str) -> int:
        s = self._seq[stream]
        self._seq[stream] = (s + 1) % SEQ_MOD
        return s

    def _pose(self) -> codec.Pose:
        nav = self.nav
        return codec.Pose(nav.x_m, nav.y_m, nav.z_m, nav.yaw_rad)

    def _state_msg(self, now_s: float) -> codec.State:
        nav = self.nav
        gnss = int(nav.gnss_status)
        return codec.State(
            sender=self.id,
            seq=self._next_seq("state"),
            ts_ms=round(now_s * 1000.0) % TS_MOD,
            term=self.lead.term,
            leader=self.lead.leader,
            role=codec.Role(self.role),
            mode=codec.Mode(int(self.sm.mode)),
            pose=self._pose(),
            vx_mps=nav.vx_mps,
            vy_mps=nav.vy_mps,
            vz_mps=nav.vz_mps,
            health=self.health(now_s),
            gnss=codec.GnssStatus(min(gnss, 2)),
            battery_frac=min(1.0, max(0.0, self.battery_frac)),
            pos_sigma_m=nav.pos_sigma_m,
        )
