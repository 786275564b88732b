"""The mission state machine's table, tested without any transport."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from agents.statemachine import (
    RESUME,
    TRANSITIONS,
    Facts,
    MissionStateMachine,
    Mode,
    Trigger,
    mode_for,
)


def run(*triggers: Trigger) -> MissionStateMachine:
    sm = MissionStateMachine()
    for t in triggers:
        sm.fire(t)
    return sm


def test_paper_cycle_nominal_degraded_handover_nominal():
    sm = MissionStateMachine()
    assert sm.fire(Trigger.GNSS_DEGRADED) == (Mode.NOMINAL, Mode.DEGRADED)
    assert sm.fire(Trigger.LEADER_LOST) == (Mode.DEGRADED, Mode.HANDOVER)
    # "recovered": a leader is elected, but GNSS is still degraded -> DEGRADED, not NOMINAL.
    assert sm.fire(Trigger.LEADER_ELECTED) == (Mode.HANDOVER, Mode.DEGRADED)
    assert sm.fire(Trigger.GNSS_RECOVERED) == (Mode.DEGRADED, Mode.NOMINAL)


def test_handover_recovers_to_nominal_when_gnss_is_fine():
    assert run(Trigger.LEADER_WEAK, Trigger.LEADER_ELECTED).mode == Mode.NOMINAL


def test_collision_buffer_overrides_and_resumes_the_underlying_mode():
    sm = run(Trigger.GNSS_DEGRADED, Trigger.BUFFER_BREACH)
    assert sm.mode == Mode.AVOID
    sm.fire(Trigger.LEADER_LOST)  # recorded while avoiding
    assert sm.mode == Mode.AVOID
    sm.fire(Trigger.BUFFER_CLEAR)
    assert sm.mode == Mode.HANDOVER


def test_dead_reckoning_timeout_goes_to_safe_hold_until_gnss_returns():
    sm = run(Trigger.GNSS_DEGRADED, Trigger.DR_TIMEOUT)
    assert sm.mode == Mode.SAFE_HOLD
    for t in (Trigger.BUFFER_BREACH, Trigger.BUFFER_CLEAR, Trigger.LEADER_ELECTED):
        sm.fire(t)
        assert sm.mode == Mode.SAFE_HOLD
    sm.fire(Trigger.GNSS_RECOVERED)
    assert sm.mode == Mode.NOMINAL


def test_timeout_while_avoiding_still_wins():
    assert run(Trigger.BUFFER_BREACH, Trigger.DR_TIMEOUT).mode == Mode.SAFE_HOLD


def test_repeated_or_irrelevant_triggers_change_nothing():
    sm = MissionStateMachine()
    for t in (Trigger.GNSS_RECOVERED, Trigger.BUFFER_CLEAR, Trigger.LEADER_ELECTED):
        assert sm.fire(t) == (Mode.NOMINAL, Mode.NOMINAL)


def test_table_covers_every_mode_and_targets_are_modes_or_resume():
    assert set(TRANSITIONS) == set(Mode)
    for row in TRANSITIONS.values():
        for target in row.values():
            assert target == RESUME or isinstance(target, Mode)


def test_mode_values_match_the_wire_enum():
    import codec

    for m in Mode:
        assert codec.Mode(int(m)).name == m.name


@given(st.lists(st.sampled_from(list(Trigger)), max_size=40))
def test_invariant_mode_always_follows_the_facts(triggers):
    """I1: after any trigger sequence the mode is the facts' precedence (SAFE_HOLD > AVOID >
    HANDOVER > DEGRADED > NOMINAL); I2/I3: AVOID and SAFE_HOLD are entered and left only by
    their own triggers."""
    sm = MissionStateMachine()
    for t in triggers:
        old, new = sm.fire(t)
        assert new == mode_for(sm.facts)
        if new == Mode.AVOID and old != Mode.AVOID:
            assert t == Trigger.BUFFER_BREACH or (
                old == Mode.SAFE_HOLD and t == Trigger.GNSS_RECOVERED
            )
        if old == Mode.AVOID and new != Mode.AVOID:
            assert t in (Trigger.BUFFER_CLEAR, Trigger.DR_TIMEOUT)
        if new == Mode.SAFE_HOLD and old != Mode.SAFE_HOLD:
            assert t == Trigger.DR_TIMEOUT
        if old == Mode.SAFE_HOLD and new != Mode.SAFE_HOLD:
            assert t == Trigger.GNSS_RECOVERED


def test_facts_start_all_good():
    assert mode_for(Facts()) == Mode.NOMINAL
