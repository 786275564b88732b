"""``emberline ground``: the ground-station bridge."""

from __future__ import annotations

import argparse

from sim.options import add_scenario_option, check_scenario
from sim.scenarios import ScenarioError
from transport.options import (
    OptionError,
    add_key_file_option,
    check_endpoints,
    check_out_file,
    error,
    key_from_args,
    positive,
)

__all__ = ["register"]


def register(subparsers) -> None:
    """Add the ground subcommand."""
    p = subparsers.add_parser(
        "ground",
        help="ground-station bridge: latest perimeter as GeoJSON (WGS84)",
        description="Listen to the leader's Guidance messages and keep the latest fire "
        "perimeter as a WGS84 GeoJSON file, rewritten atomically at each new guidance, for a "
        "map or an incident-command tool. The ENU origin comes from --scenario unless --origin "
        "is given. Example: emberline ground --connect tcp/127.0.0.1:7447 --scenario calm "
        "--out perimeter.geojson",
    )
    p.add_argument(
        "--connect",
        action="append",
        required=True,
        help="Zenoh endpoint to connect to (repeatable)",
    )
    p.add_argument("--swarm", default="emberline", help="swarm name (default: %(default)s)")
    add_scenario_option(p, "the mission's scenario, whose ENU origin is used")
    p.add_argument(
        "--origin",
        default=None,
        help="mission ENU origin as LAT,LON,ALT (degrees, degrees, m); it must match the "
        "origin of the scenario the agents fly, or the perimeter lands in the wrong place "
        "(default: the --scenario's origin, see 'emberline sim scenarios')",
    )
    p.add_argument("--out", required=True, help="GeoJSON file, rewritten at each new guidance")
    p.add_argument(
        "--duration",
        type=positive,
        default=None,
        help="stop after this many seconds (default: run until SIGTERM or Ctrl-C)",
    )
    add_key_file_option(p)
    p.add_argument(
        "--key",
        default=None,
        help="the secret itself, as in a key file (prefer --key-file: argv is visible to ps)",
    )
    p.add_argument("--parent-pid", type=int, default=None, help=argparse.SUPPRESS)
    p.set_defaults(func=_ground)


def _ground_origin(args):
    """``--origin`` when given, else the ``--scenario``'s origin."""
    from pipeline.geodesy import GeoOrigin, parse_origin

    if args.origin is not None:
        try:
            return parse_origin(args.origin)
        except ValueError as exc:
            raise OptionError(f"--origin: {exc}") from None
    check_scenario(args.scenario)
    from sim.scenarios import scenario

    sc = scenario(args.scenario)
    return GeoOrigin(sc.origin_lat_deg, sc.origin_lon_deg, sc.origin_alt_m)


def _ground(args) -> int:
    from ground.bridge import run_ground
    from transport.zenoh_config import ZenohBusError

    try:
        origin = _ground_origin(args)
        key = key_from_args(args)
        check_endpoints("--connect", args.connect)
        check_out_file("--out", args.out)
    except (OptionError, ScenarioError) as exc:
        return error("ground", str(exc))
    try:
        return run_ground(
            connect=args.connect,
            swarm=args.swarm,
            origin=origin,
            out_path=args.out,
            duration_s=args.duration,
            parent_pid=args.parent_pid,
            key=key,
        )
    except ZenohBusError as exc:  # e.g. no router at --connect
        return error("ground", str(exc))
