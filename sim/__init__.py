"""The proving ground: a wind-driven fire world, its thermal and RGB sensors, vehicles, GNSS/IMU.

The world is a pure function of ``(scenario, seed, t)``; see ``sim.world``.

- ``sim.scenarios``: presets (:data:`SCENARIOS`) and every knob, one comment each.
- ``sim.landscape``: fields, fuel multipliers, road, rocks, tree rows, terrain/sun.
- ``sim.fire``: the arrival-time solve (exact Anderson ellipse in uniform fuel).
- ``sim.world``: fire state, truth masks and polygons, the disk cache.
- ``sim.sensors`` / ``sim.smoke``: thermal + RGB rendering, smoke plumes.
- ``sim.appearance``: how real sensors and fires vary in look (heated ground, ash, exposure,
  boresight error, resolution), behind the scenario knobs; the ``"randomised"`` preset draws
  them per seed (``sim.scenario("randomised", seed=7)``).
- ``sim.variation``: :data:`VARIATION_AXES` and :func:`variation_scenario`, one knob swept
  over a few levels for a robustness table.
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

Names load on first use (PEP 562, through ``lazy_loader``): ``import sim`` or ``from
sim.scenarios import SCENARIOS`` does not import OpenCV until a world or a sensor is built.
"""

import lazy_loader

__getattr__, __dir__, __all__ = lazy_loader.attach(
    __name__,
    submod_attrs={
        "fire": ["NEVER_S", "Ignition", "arrival_time_s", "ignitions", "spread_rate_mps"],
        "nav": ["GRAVITY_MPS2", "Gnss", "GnssFix", "GnssStatus", "Imu", "ImuParams", "ImuSample"],
        "scenarios": [
            "RANDOMISED_DRAWS",
            "SCENARIO_DOCS",
            "SCENARIOS",
            "SEEDED_PRESETS",
            "Scenario",
            "ScenarioError",
            "length_to_breadth",
            "parse_override",
            "scenario",
        ],
        "sensors": ["COUNTS_GAIN_K", "COUNTS_OFFSET_K", "FramePair", "SensorRig"],
        "variation": ["VARIATION_AXES", "variation_scenario"],
        "vehicle": ["VehicleLimits", "VehicleState", "altitude_hold_vz", "step_vehicle"],
        "world": ["BURNED", "BURNING", "MODEL_VERSION", "UNBURNED", "World"],
    },
)
