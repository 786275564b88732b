"""The follower's duty: fly the formation slot (offset or perimeter-slot) with consensus.

A mixin of ``agents.agent.Agent``; see ``agents.formation`` for the geometry.
"""

from __future__ import annotations

import math

import numpy as np

from agents.formation import (
    LeaderEstimate,
    consensus_term,
    formation_velocity,
    offset_target,
    rotate,
    slot_offset,
)
from agents.tangent import tangent_follow

__all__ = ["FollowerDuty"]


class FollowerDuty:
    """Follower commands (mixed into ``Agent``)."""

    def slot(self) -> int:
        """This follower's slot: its rank among the non-leader ids, from 1."""
        others = [i for i in range(self.p.n_agents) if i != self.lead.leader]
        return others.index(self.id) + 1 if self.id in others else 1

    def _leader_now(self, now_s: float) -> LeaderEstimate | None:
        """The leader's estimated state at ``now_s``.

        Between messages the leader is propagated at its speed. Over a gap longer than a
        beacon period (a loss burst) it is flown along the received perimeter with the
        leader's own law (``tangent_follow`` and its heading low-pass): the leader follows
        that perimeter, so this predicts its turns better than a constant turn rate does.

        The flight is carried on from one call to the next (one 0.1 s step per control tick,
        not the whole gap again), so it holds through any burst for at most
        ``propagate_max_s`` (then the estimate stops where it got): a Gilbert-Elliott burst
        of 20 % loss with mean length 3 is geometric, and at 2 Hz guidance one in ten of
        them silences the leader for more than 3 s.
        """
        est = self.leader_est
        if est is None:
            return None
        gap = now_s - est.t_s
        if gap <= self.p.propagate_on_perimeter_after_s or not self.perimeter:
            return est
        prop = self._propagated
        if prop is None or prop[0] is not est or prop[1].t_s > now_s:
            prop = (est, est)
        start = prop[1]
        t_end = min(now_s, est.t_s + self.p.propagate_max_s)
        if t_end <= start.t_s:
            return start
        n = int((t_end - start.t_s) / 0.1) + 1
        dt = (t_end - start.t_s) / n
        p = np.array([start.x_m, start.y_m])
        speed = float(np.hypot(est.vx_mps, est.vy_mps))
        h = math.atan2(start.vy_mps, start.vx_mps)
        alpha = min(1.0, dt / self.p.leader_heading_tau_s)
        h_prev = h
        for _ in range(n):
            res = tangent_follow(
                (p[0], p[1]),
                self.perimeter,
                self.perimeter_closed,
                self.p.tangent,
                self.perimeter_border,
            )
            h_prev = h
            if res is not None:  # past the known perimeter's end: on along the last course
                h = h + alpha * ((res.heading_rad - h + math.pi) % (2 * math.pi) - math.pi)
            p = p + speed * dt * np.array([math.cos(h), math.sin(h)])
        rate = (h - h_prev) / dt
        out = LeaderEstimate(
            t_end, p[0], p[1], est.z_m, h, speed * math.cos(h), speed * math.sin(h), rate
        )
        self._propagated = (est, out)
        return out

    def _follower_command(self, me: np.ndarray, now_s: float, peers: dict) -> np.ndarray:
        est = self._leader_now(now_s)
        if est is None:
            self.target_xy = None
            return np.zeros(2)
        fp = self.p.formation_params
        slot = self.slot()
        target, v_t = offset_target(est, slot, now_s, fp)
        if self.p.formation == "perimeter-slot":
            head, _ = est.propagate(now_s)
            behind = self.track.behind(head, slot * fp.slot_spacing_m)
            if behind is not None:
                target, direction = behind
                v_t = direction * float(np.hypot(est.vx_mps, est.vy_mps))
        self.target_xy = target
        # Consensus on the virtual leader among fresh follower peers (offset mode).
        cons = np.zeros(2)
        if self.p.formation == "offset":
            _, yaw = est.propagate(now_s)
            others = [i for i in range(self.p.n_agents) if i != self.lead.leader]
            mine = me[:2] - rotate(yaw, slot_offset(slot, fp))
            virt = []
            for j, q in peers.items():
                if j == self.lead.leader or j not in others:
                    continue
                o_j = slot_offset(others.index(j) + 1, fp)
                virt.append(q[:2] - rotate(yaw, o_j))
            cons = consensus_term(mine, virt)
            cons = np.clip(cons, -5.0, 5.0)
        return formation_velocity(me[:2], target, v_t, cons, fp)

    # ---- outgoing messages ----------------------------------------------------------------
