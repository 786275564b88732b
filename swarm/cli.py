"""``emberline swarm`` and ``emberline agent``: a mission, and one agent process of a team.

Registration is cheap; Zenoh, the sim and the pipeline are imported inside the handlers.

Authentication: ``--key-file PATH`` names the swarm's shared secret (``codec.keys`` says what
the file holds). Every frame then carries the codec's key id and HMAC tag, and frames that
fail it are dropped as malformed. The launcher passes the path (never the secret) to its
agents.

Trust: ``--tls DIR`` (a directory from ``emberline keys init``) runs every Zenoh link as mutual
TLS with the directory's certificates, has the router enforce who may publish what
(``transport.acl``) and signs every frame with ``DIR/swarm.key``.
"""

from __future__ import annotations

import argparse
import math
import socket
import sys
from pathlib import Path

from ground.cli import add_output_options, output_argv
from sim.options import check_scenario, scenario_overrides
from sim.scenarios import ScenarioError
from swarm.console import Interrupts, print_summary
from swarm.options import (
    add_chaos_options,
    add_mission_options,
    check_hosts,
    check_out_dir,
    check_tls,
    link_text,
    mission_fields,
    start_pose,
)
from swarm.report_cli import add_record_options, check_record_options
from swarm.report_cli import register as register_report
from swarm.status import LEGEND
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

__all__ = ["EPOCH_WINDOW_S", "check_epoch", "register"]

#: How far from now an ``agent --epoch`` may lie, s (a mistyped or 1970 epoch is refused).
EPOCH_WINDOW_S = 86400.0


def check_epoch(epoch_unix_s: float, now_unix_s: float) -> None:
    """OptionError unless the epoch lies within a day of now."""
    if not math.isfinite(epoch_unix_s) or abs(epoch_unix_s - now_unix_s) > EPOCH_WINDOW_S:
        raise OptionError(
            f"--epoch {epoch_unix_s:g} is more than a day from now ({now_unix_s:.0f}); "
            "give the Unix time of mission t=0, or '-' to read it from stdin"
        )


def register(subparsers) -> None:
    """Add the swarm and agent subcommands."""
    p = subparsers.add_parser(
        "swarm",
        help="run a mission: a Zenoh router and N agent processes (or --inproc on simulated time)",
        description="Start a Zenoh router and N agent processes (agent 0 leads) on wall-clock "
        "time, show a live status line, stop cleanly, write DIR/summary.json, DIR/events.jsonl, "
        "DIR/tracks.png, DIR/truth.jsonl, DIR/logs/ and the flight recording DIR/mission.mcap "
        "(open it in Foxglove; 'emberline report' rebuilds the summary from it). With --inproc "
        "no router or process is started: every agent runs in this process on an in-memory "
        "radio network on simulated time, faster than real time, and writes the same "
        f"summary.json, events.jsonl, tracks.png and mission.mcap. {STOP_HELP} "
        "Example: emberline swarm --agents 4 --scenario calm --duration 30 --inproc",
        epilog=f"The live status line:\n{LEGEND}",
        formatter_class=_EpilogAsWritten,
    )
    p.add_argument(
        "--agents", type=int, default=4, help="number of agents, the leader included (default: 4)"
    )
    add_mission_options(p)
    p.add_argument(
        "--duration", type=positive, default=60.0, help="mission length, s (default: 60)"
    )
    p.add_argument(
        "--kill-leader-at",
        type=float,
        default=None,
        help="SIGKILL the current leader at this mission time, s",
    )
    add_chaos_options(p)
    p.add_argument(
        "--inproc",
        action="store_true",
        help="run every agent in this process on simulated time (MemoryNetwork)",
    )
    p.add_argument("--out", default=None, help="output directory (default: runs/swarm-<time>)")
    add_key_file_option(p)
    add_tls_option(p)
    p.add_argument("--quiet", action="store_true", help="no live status line")
    p.add_argument(
        "--ground",
        action="store_true",
        help="start the ground-station bridge (emberline ground) beside the team with the "
        "output flags below; with --inproc only --geojson and --kml apply, written at the end",
    )
    add_output_options(p)
    add_record_options(p)
    p.set_defaults(func=_swarm)

    p = subparsers.add_parser(
        "agent",
        help="run one agent process against a Zenoh router or peers",
        description="Run one UAV agent (its own sim world, vehicle, sensors and agent logic) "
        "that talks to the rest of the team over Zenoh, for a team spread over several hosts or "
        "started by hand; every agent of a team must be given the same --agents, --scenario, "
        "--seed and --epoch. It shows a status line (its role/mode, heading, guidance age, "
        "formation error and the peers it sees; codes as in 'emberline swarm --help') and a "
        f"closing line. {STOP_HELP} Example: emberline agent --id 1 --agents 3 --connect "
        "tcp/127.0.0.1:7447 --epoch $(($(date +%s) + 10))",
    )
    p.add_argument(
        "--id", type=int, required=True, help="this agent's id, 0..N-1 (0 starts as leader)"
    )
    p.add_argument("--agents", type=int, required=True, help="team size N")
    p.add_argument(
        "--swarm",
        default="emberline",
        help="swarm name: keys live under emberline/<swarm>/ (default: %(default)s)",
    )
    p.add_argument(
        "--connect", action="append", default=[], help="Zenoh endpoint to connect to (repeatable)"
    )
    p.add_argument(
        "--listen", action="append", default=[], help="Zenoh endpoint to listen on (peer mode)"
    )
    p.add_argument(
        "--mode",
        choices=("client", "peer"),
        default="client",
        help="Zenoh session mode (default: client)",
    )
    p.add_argument(
        "--epoch",
        default="-",
        help="Unix time of mission t=0; '-' prints 'ready' and reads it from stdin (default: -)",
    )
    p.add_argument(
        "--duration",
        type=positive,
        default=None,
        help="stop by itself at this mission time, s (default: run until SIGTERM or Ctrl-C)",
    )
    add_mission_options(p)
    p.add_argument(
        "--warm-perception",
        choices=("all", "leader", "none"),
        default="leader",
        help="build the perception pipeline before t=0 in every agent (fast handover, "
        "~140 MB each), only in the starting leader (default), or not at all",
    )
    add_key_file_option(p)
    add_tls_option(p)
    p.add_argument(
        "--clock-skew-s",
        type=float,
        default=0.0,
        help="chaos: run this agent's mission clock this many seconds ahead (negative: behind) "
        "of the epoch; its truth records are stamped back on the true clock (default: 0)",
    )
    p.add_argument(
        "--clock-window",
        type=float,
        default=20.0,
        metavar="S",
        help="estimate each peer's clock offset from its frames' stamps over this window, s, "
        "and put its frames on this agent's clock; 0 takes the stamps as they are (default: "
        "%(default)s)",
    )
    p.add_argument(
        "--start-pose",
        type=start_pose,
        default=None,
        metavar="X,Y,Z,HDG",
        help="where the (simulated) airframe is when this process starts: east, north and up "
        "in metres from the mission origin, heading in degrees from north; for a process "
        "restarted mid-mission, whose airframe held its position meanwhile; write "
        "--start-pose=X,Y,Z,HDG when X is negative (default: the team's start layout)",
    )
    p.add_argument("--quiet", action="store_true", help="no status line")
    add_verbose_option(p)
    p.add_argument("--parent-pid", type=int, default=None, help="exit when this process dies")
    p.set_defaults(func=_agent)
    register_report(subparsers)


class _EpilogAsWritten(argparse.HelpFormatter):
    """Wraps the description as usual; keeps a text with line breaks (the epilog's table)."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        if "\n" in text:
            return text
        return super()._fill_text(text, width, indent)


# -- handlers -----------------------------------------------------------------------------


def _swarm(args) -> int:
    try:
        if not 1 <= args.agents <= 254:
            raise OptionError(f"--agents must be in 1..254, got {args.agents}")
        if args.kill_leader_at is not None and not 0 <= args.kill_leader_at <= args.duration:
            raise OptionError(
                f"--kill-leader-at {args.kill_leader_at} is outside [0, --duration {args.duration}]"
            )
        if args.kill_leader_at is not None and args.agents < 2:
            raise OptionError("--kill-leader-at needs at least 2 agents")
        check_hosts(args)
        for flag, window in (
            ("--stop-leader", args.stop_leader),
            ("--router-outage", args.router_outage),
            ("--restart-follower", args.restart_follower),
            ("--partition", args.partition),
        ):
            if window is not None and args.inproc:
                raise OptionError(f"{flag} acts on processes: drop --inproc")
            if window is not None and window[1] > args.duration:
                raise OptionError(f"{flag} ends after --duration {args.duration}")
        link = link_text(args)
        check_scenario(args.scenario)
        scenario_overrides(args)  # each --set is checked before anything starts
        key = key_from_args(args)
        check_tls(args)
        if args.out is not None:
            check_out_dir(args.out)
        _check_ground_flags(args)
        check_record_options(args)
    except (OptionError, ScenarioError) as exc:
        return error("swarm", str(exc))
    interrupted = Interrupts()
    with interrupted:
        return _swarm_run(args, link, key, interrupted)


def _check_ground_flags(args) -> None:
    live = [
        f for f, v in (("--http", args.http), ("--mavlink", args.mavlink), ("--tak", args.tak)) if v
    ]
    files = [f for f, v in (("--geojson", args.geojson), ("--kml", args.kml)) if v]
    if not args.ground and (live or files or args.mavlink_key):
        raise OptionError(
            f"{(live + files + ['--mavlink-key'])[0]} is a bridge output: add --ground"
        )
    if args.inproc and live:
        raise OptionError(f"{live[0]} needs the processes and wall-clock time: drop --inproc")
    for flag, path in (("--geojson", args.geojson), ("--kml", args.kml)):
        if path is not None:
            check_out_file(flag, path)
    if args.http is not None:
        host, _, port = args.http.rpartition(":")
        if not port.isdigit():
            raise OptionError(f"--http {args.http!r}: want HOST:PORT, e.g. 127.0.0.1:8080")
        with socket.socket() as probe:  # say now, not after the team started, if it is taken
            try:
                probe.bind((host or "127.0.0.1", int(port)))
            except OSError as exc:
                raise OptionError(f"--http {args.http}: cannot listen ({exc.strerror})") from None


def _swarm_run(args, link, key, interrupts: Interrupts) -> int:
    if args.inproc:
        try:
            summary = _run_inproc(args, link, key)
        except KeyboardInterrupt as exc:  # before the mission loop started: nothing recorded
            print("\nemberline swarm: interrupted; nothing was recorded yet", file=sys.stderr)
            return interrupts.interrupted(exc)
        if summary.get("interrupted_at_s") is not None:
            print(
                f"\nemberline swarm: interrupted at t={summary['interrupted_at_s']:.1f} s; "
                "wrote what was recorded",
                file=sys.stderr,
            )
            print_summary(summary, args.out)
            return interrupts.code
    else:
        from swarm.launcher import LaunchError, SwarmLauncher, SwarmOptions

        opts = SwarmOptions(
            **mission_fields(args),
            link=link,
            key_file=_key_file_path(args),
            tls_dir=None if args.tls is None else str(Path(args.tls).resolve()),
            stop_leader_s=args.stop_leader,
            hosts=args.hosts,
            partition_s=args.partition,
            clock_skew_s=args.clock_skew,
            router_outage_s=args.router_outage,
            restart_follower_s=args.restart_follower,
            ground_argv=tuple(output_argv(args)) if args.ground else None,
            record=args.record,
            record_frames_hz=args.record_frames,
        )
        if args.ground and args.http:
            print(f"emberline swarm: live map at http://{args.http}/", file=sys.stderr, flush=True)
        status = None if args.quiet else StatusPrinter()
        launcher = SwarmLauncher(opts, status=status)
        try:
            summary = launcher.run()
        except LaunchError as exc:
            return error("swarm", str(exc), see_help=False)
        except KeyboardInterrupt as exc:
            code = interrupts.interrupted(exc)
            launcher.stop()
            print("\nemberline swarm: interrupted; writing what was recorded", file=sys.stderr)
            if not launcher.truth_log.count:
                print("emberline swarm: nothing was recorded yet", file=sys.stderr)
                return code
            summary = launcher.finish()
            print_summary(summary, launcher.out_dir)
            return code
        finally:
            if status is not None:
                status.end()
        args.out = str(launcher.out_dir)
    print_summary(summary, args.out)
    return 0


def _key_file_path(args) -> str | None:
    """The secret's file for the team: ``--key-file``, or the ``--tls`` directory's."""
    if args.key_file is not None:
        return str(Path(args.key_file).resolve())
    if args.tls is not None:
        return str((Path(args.tls) / "swarm.key").resolve())
    return None


def _run_inproc(args, link, key=None):
    import time

    from swarm.inproc import MissionConfig, run_mission

    if args.out is None:
        args.out = f"runs/swarm-inproc-{time.strftime('%Y%m%d-%H%M%S')}"
    config = MissionConfig(
        **mission_fields(args),
        link_spec=link,
        key=key,
        record=args.record,
        record_frames_hz=args.record_frames,
    )
    status = None if args.quiet else StatusPrinter()

    def progress(st: dict) -> None:
        from swarm.status import format_status

        latest = {a["id"]: a for a in st["agents"] if a.get("alive")}
        dead = [a["id"] for a in st["agents"] if not a.get("alive")]
        status(format_status(st["t_s"], st["duration_s"], latest, args.agents, dead))

    try:
        result = run_mission(config, progress=progress if status else None, return_result=True)
    finally:
        if status is not None:
            status.end()
    if args.ground and result.observer is not None:
        _write_ground_files(args, result)
    return result.summary


def _write_ground_files(args, result) -> None:
    """``--inproc --ground``: the ground station's GeoJSON/KML of the whole mission, at the end."""
    from ground.gis import geojson_text, picture_geojson, picture_kml, write_atomic
    from pipeline.geodesy import GeoOrigin
    from sim.scenarios import scenario

    sc = scenario(args.scenario, **dict(scenario_overrides(args)))
    origin = GeoOrigin(sc.origin_lat_deg, sc.origin_lon_deg, sc.origin_alt_m)
    picture = result.observer.picture
    now = result.summary.get("duration_s") or 0.0
    fc = picture_geojson(picture, origin, now, incident=args.incident)
    if args.geojson:
        write_atomic(args.geojson, geojson_text(fc))
    if args.kml:
        write_atomic(args.kml, picture_kml(fc, name=args.incident))


def _agent(args) -> int:
    from swarm.process import AgentProcessOptions, run_agent
    from transport.zenoh_config import ZenohBusError

    try:
        if not 1 <= args.agents <= 254:
            raise OptionError(f"--agents must be in 1..254, got {args.agents}")
        if not 0 <= args.id < args.agents:
            raise OptionError(f"--id must be in 0..{args.agents - 1}, got {args.id}")
        if not args.connect and not args.listen:
            raise OptionError("give at least one --connect (or --listen) endpoint")
        epoch = None
        if args.epoch != "-":
            try:
                epoch = float(args.epoch)
            except ValueError:
                raise OptionError(
                    f"--epoch must be Unix seconds or '-', got {args.epoch!r}"
                ) from None
            import time

            check_epoch(epoch, time.time())
        check_endpoints("--connect", args.connect)
        check_endpoints("--listen", args.listen)
        link = link_text(args)
        check_scenario(args.scenario)
        scenario_overrides(args)  # each --set is checked before anything starts
        key = key_from_args(args)
        from transport.pki import agent_name

        tls, manifest = tls_from_args(args, agent_name(args.id))
        swarm = tls_swarm(args, manifest, "emberline")
        if manifest is not None and args.agents > manifest["agents"]:
            raise OptionError(
                f"--agents {args.agents}: the keys in --tls {args.tls} are for "
                f"{manifest['agents']} agents"
            )
        if tls is not None and args.mode == "peer":
            raise OptionError(
                "--tls runs agents as clients of routers, which enforce the access rules "
                "(a peer link would bypass them): drop --mode peer"
            )
    except (OptionError, ScenarioError) as exc:
        return error("agent", str(exc))
    opts = AgentProcessOptions(
        agent_id=args.id,
        n_agents=args.agents,
        swarm=swarm,
        connect=tuple(args.connect),
        listen=tuple(args.listen),
        mode=args.mode,
        **mission_fields(args, team=False),
        epoch_unix_s=epoch,
        link=link,
        duration_s=args.duration,
        parent_pid=args.parent_pid,
        warm_perception=args.warm_perception,
        key=key,
        tls=tls,
        clock_skew_s=args.clock_skew_s,
        start_pose=args.start_pose,
        clock_window_s=args.clock_window,
        quiet=args.quiet,
    )
    try:
        return run_agent(opts)
    except ZenohBusError as exc:
        return zenoh_failure("agent", exc, args)
