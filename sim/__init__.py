"""The proving ground: a wind-driven fire world, its thermal and RGB sensors, vehicles, GNSS/IMU.

The world is a pure function of ``(scenario, seed, t)``; see ``sim.world``.

- ``sim.scenarios``: presets (:data:`SCENARIOS`) and every knob, one comment each.
- ``sim.landscape``: fields, fuel multipliers, road, rocks, tree rows, terrain/sun.
- ``sim.fire``: the arrival-time solve (exact Anderson ellipse in uniform fuel).
- ``sim.world``: fire state, truth masks and polygons, the disk cache.
- ``sim.sensors`` / ``sim.smoke``: thermal + RGB rendering, smoke plumes.
- ``sim.vehicle``, ``sim.nav``: point-mass kinematics, GNSS schedule, Kalibr-style IMU.
- ``sim.cli`` / ``sim.views``: ``emberline sim snapshot | frames | scenarios``.

Typical use::

    import sim
    from pipeline.camera import CameraPose

    scn = sim.scenario("wind-driven", wind_mps=8)
    world = sim.World(scn, seed=1)
    rig = sim.SensorRig(world, seed=1)
    x, y = scn.team_start_xy_m
    frame = rig.render(CameraPose(x, y, scn.leader_alt_m, yaw_rad=scn.wind_dir_rad), t_s=0.0)

Names load on first use (PEP 562): ``import sim`` or ``from sim.scenarios import SCENARIOS``
does not import OpenCV until a world or a sensor is built.
"""

from __future__ import annotations

import importlib
from typing import Any

#: public name -> module that defines it
_EXPORTS: dict[str, str] = {
    "NEVER_S": "sim.fire",
    "Ignition": "sim.fire",
    "arrival_time_s": "sim.fire",
    "ignitions": "sim.fire",
    "spread_rate_mps": "sim.fire",
    "GRAVITY_MPS2": "sim.nav",
    "Gnss": "sim.nav",
    "GnssFix": "sim.nav",
    "GnssStatus": "sim.nav",
    "Imu": "sim.nav",
    "ImuParams": "sim.nav",
    "ImuSample": "sim.nav",
    "SCENARIO_DOCS": "sim.scenarios",
    "SCENARIOS": "sim.scenarios",
    "Scenario": "sim.scenarios",
    "ScenarioError": "sim.scenarios",
    "length_to_breadth": "sim.scenarios",
    "parse_override": "sim.scenarios",
    "scenario": "sim.scenarios",
    "COUNTS_GAIN_K": "sim.sensors",
    "COUNTS_OFFSET_K": "sim.sensors",
    "FramePair": "sim.sensors",
    "SensorRig": "sim.sensors",
    "VehicleLimits": "sim.vehicle",
    "VehicleState": "sim.vehicle",
    "altitude_hold_vz": "sim.vehicle",
    "step_vehicle": "sim.vehicle",
    "BURNED": "sim.world",
    "BURNING": "sim.world",
    "MODEL_VERSION": "sim.world",
    "UNBURNED": "sim.world",
    "World": "sim.world",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module_name = _EXPORTS.get(name)
    if module_name is None:
        raise AttributeError(f"module 'sim' has no attribute {name!r}")
    value = getattr(importlib.import_module(module_name), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
