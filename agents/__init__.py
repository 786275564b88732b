"""Agents: sans-I/O leader/follower logic, the mission state machine, transports and the CLI.

The public names below load on first use (PEP 562), so that ``import agents`` — and with it
``emberline --help`` — does not pull in OpenCV or Zenoh until something needs them.
"""

from __future__ import annotations

import importlib
from typing import Any

#: public name -> module that defines it
_EXPORTS: dict[str, str] = {
    "Bus": "agents.bus",
    "BusClosedError": "agents.bus",
    "MemoryBus": "agents.bus_memory",
    "MemoryNetwork": "agents.bus_memory",
    "ZenohBus": "agents.bus_zenoh",
    "ZenohBusError": "agents.bus_zenoh",
    "AgentConfig": "agents.runtime",
    "AgentRuntime": "agents.runtime",
    "ConfigError": "agents.runtime",
    "StepOutput": "agents.runtime",
    "MissionConfig": "agents.inproc",
    "MissionError": "agents.inproc",
    "run_mission": "agents.inproc",
    "MissionStateMachine": "agents.statemachine",
    "TRANSITIONS": "agents.statemachine",
    "ElectionConfig": "agents.election",
    "Leadership": "agents.election",
    "rank_candidates": "agents.election",
    "summarize": "agents.report",
    "write_outputs": "agents.report",
    "enu_to_wgs84": "agents.ground",
    "wgs84_to_enu": "agents.ground",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module_name = _EXPORTS.get(name)
    if module_name is None:
        raise AttributeError(f"module 'agents' has no attribute {name!r}")
    value = getattr(importlib.import_module(module_name), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
