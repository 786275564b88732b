"""Ground: the bridge from the swarm's radio traffic to the tools a crew already runs.

=========================  ====================================================================
``ground.tracker``         ``GuidanceTracker``: payloads in, the newest guidance out (sans-I/O)
``ground.geojson``         a ``codec.Guidance`` as a WGS84 GeoJSON FeatureCollection
``ground.bridge``          ``run_ground``: the Zenoh subscription loop, files written atomically
``ground.cli``             registers ``emberline ground``
=========================  ====================================================================

The bridge subscribes and never publishes on a radio key. It depends on ``transport``,
``codec``, ``agents.replay`` and ``pipeline.geodesy``, never on ``swarm``.
Names load on first use (PEP 562, through ``lazy_loader``).
"""

import lazy_loader

__getattr__, __dir__, __all__ = lazy_loader.attach(
    __name__,
    submod_attrs={
        "tracker": ["GuidanceTracker", "is_newer_guidance"],
        "geojson": ["guidance_to_geojson"],
        "bridge": ["run_ground"],
    },
)
