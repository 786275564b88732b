"""Transport: the :class:`Bus` seam an agent runtime talks through, and its two backends.

=========================  ====================================================================
``transport.bus``          the ``Bus`` protocol, its rules, ``Delivery``, radio vs truth keys
``transport.memory``       ``MemoryNetwork``: every endpoint in one process, on simulated time
``transport.zenoh_bus``    ``ZenohBus``: one endpoint on a real Zenoh session
``transport.zenoh_config`` Zenoh configuration, the attachment, key rules
``transport.zenoh_errors`` Zenoh's error text said in one short line (``--verbose``: in full)
``transport.router``       the router process (``emberline router``)
``transport.pki``          the team's key directory: CA, certificates, HMAC secret
``transport.tls``          mutual TLS on every link (``--tls DIR``)
``transport.acl``          the routers' access rules, generated from the team size
``transport.options``      the command-line options of every networked command
``transport.console``      the live status line and the exit status after a signal
``transport.cli``          registers ``emberline router`` and ``emberline keys``
=========================  ====================================================================

This is the one package that imports ``zenoh``. It holds no protocol or control logic: what an
agent decides lives in ``agents``; ``netem`` impairs the receiving side of each radio link.
The conformance suite in ``tests/transport`` runs the same rules against both backends.
Names load on first use (PEP 562, through ``lazy_loader``), so ``import transport`` costs nothing.
"""

import lazy_loader

__getattr__, __dir__, __all__ = lazy_loader.attach(
    __name__,
    submod_attrs={
        "bus": ["Bus", "BusClosedError", "Delivery", "TRUTH_PREFIX", "is_radio_key"],
        "memory": ["MemoryBus", "MemoryNetwork"],
        "zenoh_bus": ["ZenohBus"],
        "zenoh_config": ["ZenohBusError", "zenoh_config"],
        "router": ["run_router"],
    },
)
