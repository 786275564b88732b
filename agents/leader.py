"""The leader's duties: fly ``tangent_follow`` with a speed schedule, and build Guidance.

A mixin of ``agents.agent.Agent`` (it uses the agent's state: navigation solution, perimeter
picture, peers, schedules); kept apart so each module holds one concern.

Speed schedule: on a tight turn the formation's outer slots must fly faster than the leader
(``formation_speed_factor``); the leader slows so the fastest slot stays within 80 % of
``v_max``, and also waits for followers that fell behind their slots (formation feedback), with
a gentle acceleration limit so the followers can keep up.

Guidance: each message carries the latest perimeter, fitted into the byte budget by raising
epsilon (``agents.budget``) rather than truncating.
"""

from __future__ import annotations

import math

import numpy as np

import codec
from agents import events as ev
from agents.budget import fit_polylines_to_budget
from agents.formation import (
    formation_speed_factor,
    max_turn_rate_radps,
    rotate,
    slot_offset,
)
from agents.naive_edge import naive_follow_edge
from agents.replay import TS_MOD
from agents.tangent import border_runs, tangent_follow

__all__ = ["LeaderDuty"]


def _sign(x: float) -> float:
    return -1.0 if x < 0 else 1.0


class LeaderDuty:
    """Leader commands and outgoing messages (mixed into ``Agent``).

    ``frame_key`` is the codec key the runtime signs frames with (None: unsigned); the
    Guidance fit sizes frames with it, so ``byte_budget`` is the whole on-air frame, key id
    and tag included.
    """

    frame_key = None

    def _leader_command(self, me: np.ndarray) -> np.ndarray:
        if self.p.leader_strategy == "naive-edge":
            return self._naive_command(me)
        res = None
        if self.perimeter:
            res = tangent_follow(
                (me[0], me[1]),
                self.perimeter,
                self.perimeter_closed,
                self.p.tangent,
                self.perimeter_border,
            )
        if res is not None:
            # Low-pass the heading: each frame's perimeter is a little different, and every
            # wiggle of the leader's course is amplified at the followers' offsets.
            want = math.atan2(res.vy_mps, res.vx_mps)
            prev = self._leader_heading
            if prev is None:
                heading = want
            else:
                alpha = min(1.0, self._tick_dt / self.p.leader_heading_tau_s)
                turn = alpha * ((want - prev + math.pi) % (2 * math.pi) - math.pi)
                # Bound the turn rate: the formation rotates with us, and the outer slots
                # (up to ``reach`` metres away) can only keep up with a bounded rotation.
                if self.p.n_agents > 1 and self.p.formation == "offset":
                    w_max = max_turn_rate_radps(
                        self.p.n_agents, self.p.formation_params, self.p.slot_turn_speed_mps
                    )
                    # Slowed down (waiting for the followers), we turn as we would along the
                    # same path at full speed: the outer slots swing no faster than we fly.
                    v0 = self.p.tangent.v0_mps
                    slow = 1.0 if self._leader_speed is None else self._leader_speed / v0
                    w_max *= min(1.0, max(0.3, slow))
                    turn = max(-w_max * self._tick_dt, min(w_max * self._tick_dt, turn))
                heading = prev + turn
            self._leader_heading = heading
            # Speed schedule: on a tight turn the outer slots would need more than v_max, so
            # the leader slows until the fastest slot fits (with a 20 % margin).
            k_prev = self._leader_curv
            k = res.curvature_inv_m if k_prev is None else 0.7 * k_prev + 0.3 * res.curvature_inv_m
            self._leader_curv = k
            v = self.p.tangent.v0_mps
            if self.p.n_agents > 1 and self.p.formation == "offset":
                # (In perimeter-slot mode the followers fly in file on our own track: they
                # need no more speed than we do, and their slots are not offsets.)
                slots = [slot_offset(i, self.p.formation_params) for i in range(1, self.p.n_agents)]
                f = formation_speed_factor(max(abs(k), abs(k_prev or 0.0)) * _sign(k), slots)
                v = min(v, 0.8 * self.p.formation_params.v_max_mps / f)
                # Formation feedback: wait for followers that fell behind their slots.
                v /= 1.0 + self._worst_slot_error_m(me, heading) / self.p.slot_error_scale_m
                v = max(v, 0.3 * self.p.tangent.v0_mps)
            # Gentle speed changes: the outer slots need a multiple of the leader's acceleration.
            prev_v = self._leader_speed if self._leader_speed is not None else v
            dv_max = self.p.leader_accel_mps2 * self._tick_dt
            v = min(max(v, prev_v - 2 * dv_max), prev_v + dv_max)
            self._leader_speed = v
            self.last_tangent = ev.SetVelocity(v * math.cos(heading), v * math.sin(heading), 0.0)
            self.target_xy = np.array(res.nearest_xy)
            return np.array([self.last_tangent.vx_mps, self.last_tangent.vy_mps])
        return self._held_or_search()

    def _naive_command(self, me: np.ndarray) -> np.ndarray:
        """The naive follow-edge baseline (``agents.naive_edge``): straight at the next raw
        vertex at full speed; without a perimeter, on along the last command."""
        res = None
        if self.perimeter:
            res = naive_follow_edge(
                (me[0], me[1]),
                self.perimeter,
                self.perimeter_closed,
                self.p.tangent,
                self.perimeter_border,
            )
        if res is not None:
            self._leader_heading = res.heading_rad
            self.last_tangent = ev.SetVelocity(res.vx_mps, res.vy_mps, 0.0)
            self.target_xy = np.array(res.nearest_xy)
        return self._held_or_search()

    def _held_or_search(self) -> np.ndarray:
        """The last command set (this tick's, or held while no perimeter is in view), else the
        search leg at half speed."""
        if self.last_tangent is not None:
            return np.array([self.last_tangent.vx_mps, self.last_tangent.vy_mps])
        v = 0.5 * self.p.tangent.v0_mps
        return v * np.array(
            [math.cos(self.p.search_heading_rad), math.sin(self.p.search_heading_rad)]
        )

    def _worst_slot_error_m(self, me: np.ndarray, heading: float) -> float:
        """Largest distance of a following peer behind or beside its slot, from the latest
        beacons. A follower *ahead* of its slot (a new leader's slots lie behind where the
        followers flew) counts only sideways, and the less the farther ahead it is (nothing
        from ``slot_error_scale_m`` ahead): it waits along the course for its slot, and
        closes its side error as the slot reaches it, so the less we slow the sooner."""
        others = [i for i in range(self.p.n_agents) if i != self.id]
        worst = 0.0
        for j, pr in self.peers.items():
            if pr.leader != self.id or j not in others or self._last_tick_s - pr.t_s > 1.0:
                continue
            o = slot_offset(others.index(j) + 1, self.p.formation_params)
            target = me[:2] + rotate(heading, o)
            q = pr.xyz[:2] + pr.v[:2] * (self._last_tick_s - pr.t_s)
            along, across = rotate(-heading, q - target)
            if along > 0.0:  # ahead: its side error matters less the farther ahead it is
                across *= max(0.0, 1.0 - along / self.p.slot_error_scale_m)
            worst = max(worst, float(np.hypot(min(along, 0.0), across)))
        return worst

    def _guidance_msg(self, now_s: float) -> codec.Guidance:
        msg, info = self._build_guidance(now_s, self._next_seq("guidance"))
        self.sent_guidance.append(info)
        return msg

    def _build_guidance(self, now_s: float, seq: int) -> tuple[codec.Guidance, dict]:
        nav = self.nav
        speed = math.hypot(nav.vx_mps, nav.vy_mps)
        # The wire's v_mps is the commanded forward speed (the codec's definition): what the
        # leader will fly until the next message, so followers propagate with it.
        v_cmd = math.hypot(float(self.cmd_v[0]), float(self.cmd_v[1]))
        ts_ms = round(now_s * 1000.0) % TS_MOD
        # The wire's yaw is the course over ground: followers propagate along it.
        yaw = math.atan2(nav.vy_mps, nav.vx_mps) if speed > 1.0 else nav.yaw_rad
        pose = codec.Pose(nav.x_m, nav.y_m, nav.z_m, yaw)
        gsd = self.frame_gsd_m if self.frame_gsd_m > 0 else 0.1
        fp = self.perimeter_footprint
        footprint = () if fp is None else tuple((float(x), float(y)) for x, y in fp)
        tol = self.p.tangent.border_tol_m

        def build(polys, flags, eps):
            return codec.Guidance(
                sender=self.id,
                seq=seq,
                ts_ms=ts_ms,
                term=self.lead.term,
                gsd_m=gsd,
                eps_m=eps,
                pose=pose,
                v_mps=v_cmd,
                polylines=tuple(
                    codec.Polyline(
                        tuple((float(x), float(y)) for x, y in p),
                        bool(c),
                        border_runs(p, bool(c), fp, tol),
                    )
                    for p, c in zip(polys, flags, strict=True)
                ),
                footprint=footprint,
                confidence=self.perimeter_confidence if polys else None,
            )

        # The wire eps is the tolerance applied to the polylines sent: the one that came with
        # the perimeter, raised by the fit only when it simplifies them further.
        polys, flags, eps, size = fit_polylines_to_budget(
            list(self.perimeter),
            list(self.perimeter_closed),
            self.perimeter_eps_m,
            self.p.byte_budget,
            lambda ps, fs, e: codec.encoded_size(build(ps, fs, e), key=self.frame_key),
        )
        info = {
            "seq": seq,
            "term": self.lead.term,
            "t_s": now_s,
            "size_bytes": size,
            "eps_m": eps,
            "n_vertices": int(sum(len(p) for p in polys)),
            "src": dict(self.perimeter_src),
            "footprint_m": None
            if self.perimeter_footprint is None
            else self.perimeter_footprint.tolist(),
        }
        return build(polys, flags, eps), info
