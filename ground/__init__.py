"""Ground: the bridge from the swarm's radio traffic to the tools a crew already runs.

=========================  ====================================================================
``ground.tracker``         ``GuidanceTracker``: payloads in, the newest guidance out (sans-I/O)
``ground.geojson``         a ``codec.Guidance`` as a WGS84 GeoJSON FeatureCollection
``ground.bridge``          ``run_ground``: the Zenoh subscription loop, files written atomically
``ground.cli``             registers ``emberline ground``
=========================  ====================================================================

The bridge subscribes and never publishes on a radio key. It depends on ``transport``,
``codec``, ``agents.replay`` and ``pipeline.geodesy``, never on ``swarm``.
Names load on first use (PEP 562).
"""

from __future__ import annotations

import importlib
from typing import Any

#: public name -> module that defines it
_EXPORTS: dict[str, str] = {
    "GuidanceTracker": "ground.tracker",
    "is_newer_guidance": "ground.tracker",
    "guidance_to_geojson": "ground.geojson",
    "run_ground": "ground.bridge",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module_name = _EXPORTS.get(name)
    if module_name is None:
        raise AttributeError(f"module 'ground' has no attribute {name!r}")
    value = getattr(importlib.import_module(module_name), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
