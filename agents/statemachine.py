"""The mission state machine (paper Appendix B), as data.

Rule 1: everything that decides the mission mode lives in this file: the table
``TRANSITIONS`` and the few lines that apply it. Agents report *triggers* (debounced facts
that changed); they never set a mode themselves.

Rule 2: this file does not know whether the agent leads or follows, nor how a trigger was
detected (GNSS hysteresis, leader lease, liveliness, collision buffers all live elsewhere).

The modes (values equal ``codec.Mode`` so they go on the wire unchanged)::

    NOMINAL    GNSS healthy, a valid leader, no peer inside the collision buffers
    DEGRADED   GNSS degraded or lost: the navigation filter dead-reckons on the IMU
    HANDOVER   the leader is weak or silent: reselection in progress
    AVOID      a peer is inside the collision buffers (distance and altitude layer):
               the buffer overrides every formation command
    SAFE_HOLD  dead reckoning has lasted longer than tau_max: climb to the safe altitude
               and hold until GNSS is back

The paper's cycle is NOMINAL -> DEGRADED -> HANDOVER -> NOMINAL, with the collision-buffer
and dead-reckoning-timeout branches.

Theory of operation
-------------------
The machine keeps the current mode and the four *facts* the triggers assert (GNSS ok, leader
ok, buffer clear, dead reckoning expired). A trigger always updates its fact; it changes the
mode only through the table. The pseudo-target ``RESUME`` means "return to the mode the facts
call for", which is how AVOID and HANDOVER give control back without remembering a stack.

Invariants (checked by tests over random trigger sequences):

I1. The mode always equals ``mode_for(facts)``, the precedence
    SAFE_HOLD > AVOID > HANDOVER > DEGRADED > NOMINAL; so the table can never leave an agent
    NOMINAL while a fact is bad, nor stuck in an override once its cause is gone.
I2. AVOID is entered only on BUFFER_BREACH (or on leaving SAFE_HOLD while a peer is still
    inside the buffer) and left only on BUFFER_CLEAR or DR_TIMEOUT.
I3. SAFE_HOLD is entered only on DR_TIMEOUT and left only on GNSS_RECOVERED.
I4. Unknown (mode, trigger) pairs change no mode (a repeated trigger is harmless).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, replace

__all__ = [
    "RESUME",
    "TRANSITIONS",
    "Facts",
    "MissionStateMachine",
    "Mode",
    "Trigger",
    "mode_for",
]


class Mode(enum.IntEnum):
    """Mission modes; the integer values are ``codec.Mode``'s."""

    NOMINAL = 0
    DEGRADED = 1
    HANDOVER = 2
    AVOID = 3
    SAFE_HOLD = 4


class Trigger(enum.Enum):
    """Debounced changes of fact reported by the agent."""

    GNSS_DEGRADED = "gnss_degraded"
    GNSS_RECOVERED = "gnss_recovered"
    LEADER_WEAK = "leader_weak"  # the leader's health fell below the handover threshold
    LEADER_LOST = "leader_lost"  # lease expired or liveliness lost
    LEADER_ELECTED = "leader_elected"  # valid guidance from a (new) leader, or we lead now
    BUFFER_BREACH = "buffer_breach"
    BUFFER_CLEAR = "buffer_clear"
    DR_TIMEOUT = "dr_timeout"


#: Pseudo-target: the mode the current facts call for (see ``mode_for``).
RESUME = "RESUME"

N, D, H, A, S = Mode.NOMINAL, Mode.DEGRADED, Mode.HANDOVER, Mode.AVOID, Mode.SAFE_HOLD
T = Trigger

TRANSITIONS: dict[Mode, dict[Trigger, Mode | str]] = {
    Mode.NOMINAL: {
        T.GNSS_DEGRADED: D,
        T.LEADER_WEAK: H,
        T.LEADER_LOST: H,
        T.BUFFER_BREACH: A,
        T.DR_TIMEOUT: S,
    },
    Mode.DEGRADED: {
        T.GNSS_RECOVERED: N,
        T.LEADER_WEAK: H,
        T.LEADER_LOST: H,
        T.BUFFER_BREACH: A,
        T.DR_TIMEOUT: S,
    },
    Mode.HANDOVER: {
        T.LEADER_ELECTED: RESUME,  # "recovered": back to NOMINAL, or DEGRADED if GNSS is bad
        T.BUFFER_BREACH: A,
        T.DR_TIMEOUT: S,
    },
    Mode.AVOID: {
        T.BUFFER_CLEAR: RESUME,
        T.DR_TIMEOUT: S,
    },
    Mode.SAFE_HOLD: {
        T.GNSS_RECOVERED: RESUME,
    },
}
del N, D, H, A, S, T


@dataclass(frozen=True)
class Facts:
    """What the triggers have asserted so far (all good at the start of a mission)."""

    gnss_ok: bool = True
    leader_ok: bool = True
    buffer_clear: bool = True
    dr_expired: bool = False


#: How each trigger rewrites the facts.
_FACT_UPDATES: dict[Trigger, dict[str, bool]] = {
    Trigger.GNSS_DEGRADED: {"gnss_ok": False},
    Trigger.GNSS_RECOVERED: {"gnss_ok": True, "dr_expired": False},
    Trigger.LEADER_WEAK: {"leader_ok": False},
    Trigger.LEADER_LOST: {"leader_ok": False},
    Trigger.LEADER_ELECTED: {"leader_ok": True},
    Trigger.BUFFER_BREACH: {"buffer_clear": False},
    Trigger.BUFFER_CLEAR: {"buffer_clear": True},
    Trigger.DR_TIMEOUT: {"dr_expired": True, "gnss_ok": False},
}


def mode_for(facts: Facts) -> Mode:
    """The mode the facts call for, by precedence SAFE_HOLD > AVOID > HANDOVER > DEGRADED."""
    if facts.dr_expired:
        return Mode.SAFE_HOLD
    if not facts.buffer_clear:
        return Mode.AVOID
    if not facts.leader_ok:
        return Mode.HANDOVER
    if not facts.gnss_ok:
        return Mode.DEGRADED
    return Mode.NOMINAL


class MissionStateMachine:
    """Applies ``TRANSITIONS``; holds the mode and the facts, nothing else."""

    def __init__(self, mode: Mode = Mode.NOMINAL, facts: Facts | None = None) -> None:
        self.mode = Mode(mode)
        self.facts = facts if facts is not None else Facts()

    def fire(self, trigger: Trigger) -> tuple[Mode, Mode]:
        """Apply one trigger; return ``(old_mode, new_mode)`` (equal when nothing changed)."""
        old = self.mode
        self.facts = replace(self.facts, **_FACT_UPDATES[trigger])
        target = TRANSITIONS[old].get(trigger)
        if target is None:
            return old, old
        self.mode = mode_for(self.facts) if target == RESUME else Mode(target)
        return old, self.mode
