"""Ground: the bridge from the swarm's radio traffic to the tools a crew already runs.

=========================  ====================================================================
``ground.picture``         ``TeamPicture``: radio payloads in, the team and the fire (sans-I/O)
``ground.tracker``         which guidance is the newest
``ground.firemap``         ``FireMap``: one whole perimeter from many partial views
``ground.gis``             GeoJSON (RFC 7946) and KML of the picture
``ground.cot``             Cursor on Target events for TAK
``ground.mavlink``         ``MavlinkGateway``: one MAVLink 2 system per UAV, the fence download
``ground.mavlink_telemetry``  the MAVLink messages of one UAV and the mode mapping
``ground.fence``           the fire map as geofence polygons, and the fence id
``ground.links``           UDP and TCP outputs with error counts and backoff
``ground.web``             the live web map: the page, ``/api/state``, Server-Sent Events
``ground.bridge``          ``run_bridge``: the Zenoh subscription loop driving every output
``ground.recording``       mission.mcap's layout (topics, raw frames, clock) and its reader
``ground.replay``          ``run_replay``: a recording's radio frames into the outputs
``ground.cli``             registers ``emberline ground``
=========================  ====================================================================

The bridge subscribes and never publishes on a radio key. It depends on ``transport``,
``codec``, ``agents.replay`` and ``pipeline`` (geodesy, RDP), never on ``swarm`` or ``trials``
(``swarm`` starts it beside a team, and its in-process runner feeds the picture).
Names load on first use (PEP 562, through ``lazy_loader``).
"""

import lazy_loader

__getattr__, __dir__, __all__ = lazy_loader.attach(
    __name__,
    submod_attrs={
        "picture": ["TeamPicture", "MissionClock"],
        "tracker": ["is_newer_guidance"],
        "firemap": ["FireMap"],
        "mavlink": ["MavlinkGateway"],
        "bridge": ["BridgeOptions", "run_bridge"],
    },
)
