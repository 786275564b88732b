"""``emberline ground``: the ground-station bridge (``ground.bridge``) and its outputs."""

from __future__ import annotations

import argparse
import hashlib
import string
from pathlib import Path

from sim.options import add_scenario_option, check_scenario
from sim.scenarios import ScenarioError
from transport.console import STOP_HELP, StatusPrinter
from transport.options import (
    OptionError,
    add_key_file_option,
    add_tls_option,
    add_verbose_option,
    check_endpoints,
    check_out_file,
    error,
    key_from_args,
    positive,
    tls_from_args,
    tls_swarm,
    zenoh_failure,
)

__all__ = ["add_output_options", "output_argv", "read_mavlink_key", "register"]

#: The output flags, as (flag, dest): ``swarm --ground`` passes the same ones to the bridge.
OUTPUT_FLAGS = (
    ("--mavlink", "mavlink"),
    ("--mavlink-key", "mavlink_key"),
    ("--tak", "tak"),
    ("--geojson", "geojson"),
    ("--kml", "kml"),
    ("--incident", "incident"),
    ("--http", "http"),
)


def add_output_options(p: argparse.ArgumentParser) -> None:
    """The bridge's outputs (``ground`` and ``swarm --ground`` share them)."""
    p.add_argument(
        "--mavlink",
        action="append",
        default=[],
        metavar="SPEC",
        help="MAVLink 2 link for QGroundControl, MAVProxy or Mission Planner: "
        "udpout:HOST:PORT (send to a GCS that listens, QGC's default is "
        "udpout:127.0.0.1:14550) or udpin:HOST:PORT (repeatable)",
    )
    p.add_argument(
        "--mavlink-key",
        default=None,
        metavar="FILE",
        help="sign MAVLink 2 frames (and require signed requests) with the key in FILE: 64 "
        "hex digits, or a passphrase whose SHA-256 is the key (as MAVProxy's 'signing setup')",
    )
    p.add_argument(
        "--tak",
        action="append",
        default=[],
        metavar="URL",
        help="Cursor on Target to TAK: udp://239.2.3.1:6969 (the SA multicast), udp://HOST:PORT "
        "or tcp://HOST:8087 (a TAK server's streaming input) (repeatable)",
    )
    p.add_argument(
        "--geojson",
        default=None,
        metavar="FILE",
        help="GeoJSON file (RFC 7946), rewritten atomically",
    )
    p.add_argument(
        "--kml", default=None, metavar="FILE", help="KML file for Google Earth, likewise"
    )
    p.add_argument(
        "--incident",
        default="Emberline incident",
        metavar="NAME",
        help="incident name in the GeoJSON/KML properties (default: %(default)s)",
    )
    p.add_argument(
        "--http",
        default=None,
        metavar="HOST:PORT",
        help="serve the live web map here, e.g. 127.0.0.1:8080 (no internet needed)",
    )


def output_argv(args: argparse.Namespace) -> list[str]:
    """The output flags of ``args`` as ``emberline ground`` arguments (for ``swarm --ground``)."""
    argv: list[str] = []
    for flag, dest in OUTPUT_FLAGS:
        value = getattr(args, dest, None)
        for v in value if isinstance(value, list) else [value]:
            if v is not None and not (dest == "incident" and v == "Emberline incident"):
                argv += [
                    flag,
                    str(Path(v).resolve()) if dest in ("geojson", "kml", "mavlink_key") else v,
                ]
    return argv


def register(subparsers) -> None:
    """Add the ground subcommand."""
    p = subparsers.add_parser(
        "ground",
        help="ground-station bridge: the team and its fire map in QGC (MAVLink), TAK (CoT), "
        "GeoJSON/KML and a live web map",
        description="Listen to the team's guidance and beacons (never publishing on the radio) "
        "and show the team and the fire map built from all its views: to QGroundControl, "
        "MAVProxy or Mission Planner over MAVLink 2 (read-only: commands are answered "
        "unsupported), to TAK as Cursor on Target, as GeoJSON and KML files, and as a live map "
        "in any browser. The ENU origin comes from --scenario unless --origin is given. Any "
        "combination of outputs runs in one process; one that fails never stops the others. "
        "It shows a status line (on a terminal rewritten in place, else a line every few "
        f"seconds) and a closing line with what it received and wrote. {STOP_HELP} "
        "With --replay mission.mcap [--speed 4] it feeds the same outputs from a flight "
        "recording's radio frames instead, as if live (a crew reviews a sortie on its tools). "
        "Example: emberline ground --connect tcp/127.0.0.1:7447 --scenario calm --http "
        "127.0.0.1:8080 --geojson perimeter.geojson --mavlink udpout:127.0.0.1:14550",
    )
    p.add_argument(
        "--connect",
        action="append",
        default=[],
        help="Zenoh endpoint to connect to (repeatable; or --replay)",
    )
    p.add_argument(
        "--replay",
        default=None,
        metavar="MISSION.MCAP",
        help="instead of listening to a team, feed the outputs from a flight recording "
        "(emberline swarm's mission.mcap) as if live; the origin comes from the recording",
    )
    p.add_argument(
        "--speed",
        type=positive,
        default=1.0,
        help="with --replay: replay this many times faster than the sortie flew "
        "(default: %(default)s)",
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
    add_output_options(p)
    p.add_argument("--out", dest="geojson_out", default=None, help=argparse.SUPPRESS)
    p.add_argument(
        "--map-cell-m",
        type=positive,
        default=1.0,
        help="fire map raster cell, m (default: %(default)s)",
    )
    p.add_argument(
        "--duration",
        type=positive,
        default=None,
        help="stop after this many seconds (default: run until SIGTERM or Ctrl-C)",
    )
    add_key_file_option(p)
    add_tls_option(p)
    # the secret itself, as --key-file's file holds it: the same key by another road, hidden
    # (argv is visible to ps) and still accepted, so that scripts that pass it keep working
    p.add_argument("--key", default=None, help=argparse.SUPPRESS)
    p.add_argument("--quiet", action="store_true", help="no status line")
    add_verbose_option(p)
    p.add_argument("--parent-pid", type=int, default=None, help=argparse.SUPPRESS)
    p.set_defaults(func=_ground)


def read_mavlink_key(path: str) -> bytes:
    """The 32-byte MAVLink 2 signing key in ``path`` (64 hex digits, or a passphrase)."""
    try:
        text = Path(path).read_bytes().strip()
    except OSError as exc:
        raise OptionError(f"--mavlink-key {path}: cannot read it ({exc.strerror})") from None
    if not text:
        raise OptionError(f"--mavlink-key {path}: the key is empty")
    if len(text) == 64 and all(chr(c) in string.hexdigits for c in text):
        return bytes.fromhex(text.decode())
    return hashlib.sha256(text).digest()


def _ground_origin(args, recording=None):
    """``--origin`` when given, else the recording's (``--replay``), else the ``--scenario``'s."""
    from pipeline.geodesy import GeoOrigin, parse_origin

    if args.origin is not None:
        try:
            return parse_origin(args.origin)
        except ValueError as exc:
            raise OptionError(f"--origin: {exc}") from None
    if recording is not None and recording.mission.get("origin"):
        o = recording.mission["origin"]
        return GeoOrigin(o["lat_deg"], o["lon_deg"], o["alt_m"])
    check_scenario(args.scenario)
    from sim.scenarios import scenario

    sc = scenario(args.scenario)
    return GeoOrigin(sc.origin_lat_deg, sc.origin_lon_deg, sc.origin_alt_m)


def _load_replay(args):
    """The ``--replay`` recording (None without it); OptionError for bad combinations."""
    if args.replay is None:
        if not args.connect:
            raise OptionError("give --connect ENDPOINT (a router) or --replay MISSION.MCAP")
        if args.speed != 1.0:
            raise OptionError("--speed applies to --replay")
        return None
    if args.connect:
        raise OptionError("--replay reads a recording, not the radio: drop --connect")
    if args.tls is not None:
        raise OptionError("--replay opens no Zenoh session: drop --tls")
    from ground.recording import RecordingError
    from ground.replay import load

    if not Path(args.replay).is_file():
        raise OptionError(f"--replay {args.replay}: no such file")
    try:
        recording = load(args.replay)
    except RecordingError as exc:
        raise OptionError(f"--replay {exc}") from None
    try:
        recording.require_mission()
    except RecordingError as exc:
        raise OptionError(f"--replay {exc}") from None
    if not any(t.startswith("/radio/") for t, _, _ in recording.messages):
        raise OptionError(f"--replay {args.replay}: no radio frames recorded (nothing to replay)")
    return recording


def _options(args, recording=None):
    from ground.bridge import BridgeOptions
    from ground.links import LinkError, parse_mavlink_spec, parse_tak_spec

    geojson = args.geojson or args.geojson_out
    origin = _ground_origin(args, recording)
    key = key_from_args(args)
    from transport.pki import GROUND

    tls, manifest = (None, None) if recording is not None else tls_from_args(args, GROUND)
    swarm = tls_swarm(args, manifest, "emberline")
    if recording is not None and args.swarm == "emberline":
        swarm = recording.mission.get("swarm", swarm)
    check_endpoints("--connect", args.connect)
    for flag, path in (("--geojson", geojson), ("--kml", args.kml)):
        if path is not None:
            check_out_file(flag, path)
    try:
        for spec in args.mavlink:
            parse_mavlink_spec(spec)
        for spec in args.tak:
            parse_tak_spec(spec)
    except LinkError as exc:
        raise OptionError(str(exc)) from None
    if args.http is not None:
        port = args.http.rpartition(":")[2]
        if not port.isdigit() or not 0 <= int(port) < 65536:
            raise OptionError(f"--http {args.http!r}: want HOST:PORT, e.g. 127.0.0.1:8080")
    mavlink_key = None if args.mavlink_key is None else read_mavlink_key(args.mavlink_key)
    return BridgeOptions(
        connect=args.connect,
        origin=origin,
        swarm=swarm,
        key=key,
        tls=tls,
        mavlink=tuple(args.mavlink),
        mavlink_key=mavlink_key,
        tak=tuple(args.tak),
        geojson=geojson,
        kml=args.kml,
        incident=args.incident,
        http=args.http,
        duration_s=args.duration,
        parent_pid=args.parent_pid,
        map_cell_m=args.map_cell_m,
        status=None if args.quiet else StatusPrinter(prefix="emberline ground: "),
    )


def _ground(args) -> int:
    from ground.bridge import run_bridge
    from ground.links import LinkError
    from transport.zenoh_config import ZenohBusError

    try:
        recording = _load_replay(args)
        opts = _options(args, recording)
    except (OptionError, ScenarioError) as exc:
        return error("ground", str(exc))
    try:
        if recording is not None:
            from ground.replay import run_replay

            return run_replay(opts, recording, args.speed)
        return run_bridge(opts)
    except LinkError as exc:  # e.g. the --http port is in use
        return error("ground", str(exc), see_help=False)
    except ZenohBusError as exc:  # not a router missing (that is retried): a bad endpoint, TLS
        return zenoh_failure("ground", exc, args)
