"""Agents: the sans-I/O agent — what one UAV decides, given events and the time.

=========================  ====================================================================
``agents.agent``           ``Agent.handle(event, now_s) -> actions``: the facade
``agents.params``          ``AgentParams``: one agent's fixed parameters
``agents.events``          the events an agent takes and the actions it returns
``agents.statemachine``    the mission state machine (paper, Appendix B) as one table
``agents.leader``          the leader's duty: tangent_follow, guidance, ε scheduling
``agents.follower``        the follower's duty: formation on the received guidance
``agents.formation``       offset and perimeter-slot formations, collision buffers
``agents.tangent``         ``tangent_follow`` along a perimeter
``agents.budget``          ε scheduling: polylines fitted to the guidance byte budget
``agents.election``        leader reselection by score and term
``agents.health``          the health score that triggers a handover
``agents.nav``             the navigation filter with inertial fallback
``agents.replay``          the per-sender replay window, timestamp and sequence arithmetic
=========================  ====================================================================

Agents import ``codec``, ``pipeline``'s RDP, numpy and the standard library; never
``zenoh``, ``sim``, threads, sockets or a clock (import-linter contracts in ``pyproject.toml``
and ``tests/test_layers.py`` hold them to it). ``swarm`` runs them on a clock.
Names load on first use (PEP 562, through ``lazy_loader``).
"""

import lazy_loader

__getattr__, __dir__, __all__ = lazy_loader.attach(
    __name__,
    submod_attrs={
        "agent": ["Agent"],
        "params": ["AgentParams"],
        "statemachine": ["MissionStateMachine", "Mode", "TRANSITIONS"],
        "election": ["ElectionConfig", "Leadership", "rank_candidates"],
        "nav": ["NavFilter"],
        "replay": ["ReplayWindow"],
    },
)
