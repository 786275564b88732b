"""Transport: the :class:`Bus` seam an agent runtime talks through, and its two backends.

=========================  ====================================================================
``transport.bus``          the ``Bus`` protocol, its rules, ``Delivery``, radio vs truth keys
``transport.memory``       ``MemoryNetwork``: every endpoint in one process, on simulated time
``transport.zenoh_bus``    ``ZenohBus``: one endpoint on a real Zenoh session
``transport.zenoh_config`` Zenoh configuration, the attachment, key rules
``transport.router``       the router process (``emberline router``)
``transport.options``      the command-line options of every networked command
``transport.cli``          registers ``emberline router``
=========================  ====================================================================

This is the one package that imports ``zenoh``. It holds no protocol or control logic: what an
agent decides lives in ``agents``; ``netem`` impairs the receiving side of each radio link.
The conformance suite in ``tests/transport`` runs the same rules against both backends.
Names load on first use (PEP 562), so ``import transport`` costs nothing.
"""

from __future__ import annotations

import importlib
from typing import Any

#: public name -> module that defines it
_EXPORTS: dict[str, str] = {
    "Bus": "transport.bus",
    "BusClosedError": "transport.bus",
    "Delivery": "transport.bus",
    "TRUTH_PREFIX": "transport.bus",
    "is_radio_key": "transport.bus",
    "MemoryBus": "transport.memory",
    "MemoryNetwork": "transport.memory",
    "ZenohBus": "transport.zenoh_bus",
    "ZenohBusError": "transport.zenoh_config",
    "zenoh_config": "transport.zenoh_config",
    "run_router": "transport.router",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module_name = _EXPORTS.get(name)
    if module_name is None:
        raise AttributeError(f"module 'transport' has no attribute {name!r}")
    value = getattr(importlib.import_module(module_name), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
