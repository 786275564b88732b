"""``emberline swarm``, ``emberline router``, ``emberline agent`` and ``emberline ground``.

Registration is cheap; Zenoh, the sim and the pipeline are imported inside the handlers.

Authentication: ``--key-file PATH`` (swarm, agent, ground) names the swarm's shared secret. A
file holding only hexadecimal digits (an even number of them; surrounding whitespace and a
trailing newline are ignored) is the hex spelling of the secret, e.g. ``openssl rand -hex 16 >
swarm.key``; any other file is the secret itself, byte for byte. Every frame then carries the
codec's key id and HMAC tag, and frames that fail it are dropped as malformed. The launcher
passes the path (never the secret) to its agents.
"""

from __future__ import annotations

import argparse
import math
import os
import string
import sys
from pathlib import Path

__all__ = ["mission_fields", "output_paths", "parse_key", "register"]


class _BadInput(Exception):
    pass


def _error(command: str, message: str) -> int:
    print(f"emberline {command}: error: {message}", file=sys.stderr)
    return 2


def _positive(text: str) -> float:
    value = float(text)
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text!r}")
    return value


def _rate_hz(limit_name: str):
    """An argparse type for a rate in (0, max] Hz, the max being the runtime's own limit
    (``agents.runtime.<limit_name>``, imported only when a value is parsed)."""

    def parse(text: str) -> float:
        from agents import runtime

        limit = getattr(runtime, limit_name)
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not (math.isfinite(value) and 0 < value <= limit):
            raise argparse.ArgumentTypeError(f"must be a rate in (0, {limit:g}] Hz, got {text!r}")
        return value

    return parse


def _probability(text: str) -> float:
    value = float(text)
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"must be a probability in [0, 1], got {text!r}")
    return value


def _link_text(args) -> str | None:
    """The effective netem spec of ``--link`` and ``--loss`` (validated), or None."""
    parts = []
    if getattr(args, "link", None) and args.link.strip().lower() not in ("", "none"):
        parts.append(args.link.strip())
    if getattr(args, "loss", None):
        if parts and _spec_sets_loss(parts[0]):
            raise _BadInput("--loss and --link both set the loss; give one")
        parts.append(f"loss={args.loss}")
    if not parts:
        return None
    import netem

    text = ";".join(parts)
    try:
        netem.parse_spec(text)
    except netem.SpecError as exc:
        raise _BadInput(f"bad link spec {text!r}: {exc}") from exc
    return text


def _spec_sets_loss(spec: str) -> bool:
    """Whether a netem spec names a ``loss`` field (``loss=P``, ``ge:loss=P,...``)."""
    for clause in spec.replace(";", ",").split(","):
        name = clause.split(":")[-1].split("=")[0].strip().lower()
        if name == "loss":
            return True
    return False


def _check_out_dir(path: str) -> None:
    """Create the output directory now, so a bad ``--out`` is an error line, not a traceback
    after the mission ran."""
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise _BadInput(f"--out {path}: exists and is not a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise _BadInput(f"--out {path}: cannot create it ({exc.strerror or exc})") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise _BadInput(f"--out {path}: the directory is not writable")


def _check_out_file(path: str) -> None:
    """A file the ground bridge will rewrite: its directory must exist and be writable."""
    out = Path(path)
    if out.is_dir():
        raise _BadInput(f"--out {path}: is a directory; give a file path")
    parent = out.parent
    if not parent.is_dir():
        raise _BadInput(f"--out {path}: the directory {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise _BadInput(f"--out {path}: the directory {parent} is not writable")


def _check_endpoints(option: str, endpoints) -> None:
    """Zenoh endpoints are ``<protocol>/<address>``; refuse anything else before Zenoh does."""
    for endpoint in endpoints:
        proto, _, address = endpoint.partition("/")
        if not proto or not address:
            raise _BadInput(
                f"{option} {endpoint!r}: not a Zenoh endpoint "
                "(want <protocol>/<address>, e.g. tcp/127.0.0.1:7447)"
            )


#: How far from now an ``agent --epoch`` may lie, s (a mistyped or 1970 epoch is refused).
EPOCH_WINDOW_S = 86400.0


def _check_epoch(epoch_unix_s: float, now_unix_s: float) -> None:
    if not math.isfinite(epoch_unix_s) or abs(epoch_unix_s - now_unix_s) > EPOCH_WINDOW_S:
        raise _BadInput(
            f"--epoch {epoch_unix_s:g} is more than a day from now ({now_unix_s:.0f}); "
            "give the Unix time of mission t=0, or '-' to read it from stdin"
        )


def parse_key(data: bytes) -> bytes:
    """The secret spelled by ``data``: hex digits (even count, whitespace around them ignored)
    are decoded; anything else is the secret as is. ValueError when it is empty."""
    text = data.strip()
    if not text:
        raise ValueError("the key is empty")
    if len(text) % 2 == 0 and all(chr(c) in string.hexdigits for c in text):
        return bytes.fromhex(text.decode())
    return bytes(data)


def _key_from_args(args) -> bytes | None:
    """The secret of ``--key`` / ``--key-file`` (None without either); _BadInput names why."""
    text = getattr(args, "key", None)
    path = getattr(args, "key_file", None)
    if text is not None and path is not None:
        raise _BadInput("give --key or --key-file, not both")
    if text is not None:
        try:
            return parse_key(text.encode())
        except ValueError as exc:
            raise _BadInput(f"--key: {exc}") from None
    if path is None:
        return None
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise _BadInput(f"--key-file {path}: cannot read it ({exc.strerror or exc})") from None
    try:
        return parse_key(data)
    except ValueError as exc:
        raise _BadInput(f"--key-file {path}: {exc}") from None


def _add_key_file_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--key-file",
        default=None,
        metavar="PATH",
        help="authenticate every frame with the secret in PATH (hex digits, or raw bytes); "
        "frames failing it count as malformed (default: no authentication)",
    )


def _check_scenario(name: str) -> None:
    import sim

    if name not in sim.SCENARIOS:
        raise _BadInput(f"unknown scenario {name!r} (choose from {', '.join(sim.SCENARIOS)})")


#: ``sim.SCENARIOS``, spelled here so that building the parsers does not import the sim (a
#: test keeps the two equal); the handlers check names against ``sim.SCENARIOS`` itself.
SCENARIO_NAMES = (
    "calm",
    "wind-driven",
    "smoke",
    "saturation",
    "spot-fires",
    "gps-outage",
    "texture",
)


def _add_scenario_option(p: argparse.ArgumentParser, what: str = "sim scenario") -> None:
    p.add_argument(
        "--scenario",
        default="wind-driven",
        metavar="NAME",
        help=f"{what}: {', '.join(SCENARIO_NAMES)} (default: %(default)s; "
        "see 'emberline sim scenarios')",
    )


def _add_mission_options(p: argparse.ArgumentParser) -> None:
    _add_scenario_option(p)
    p.add_argument("--seed", type=int, default=0, help="world, sensor and link seed (default: 0)")
    p.add_argument(
        "--beacon-hz",
        type=_rate_hz("BEACON_HZ_MAX"),
        default=5.0,
        help="State beacon rate, Hz, at most the runtime's BEACON_HZ_MAX (default: 5)",
    )
    p.add_argument(
        "--guidance-hz",
        type=_rate_hz("GUIDANCE_HZ_MAX"),
        default=2.0,
        help="leader Guidance rate, Hz, at most the runtime's GUIDANCE_HZ_MAX (default: 2)",
    )
    p.add_argument(
        "--formation",
        choices=("offset", "perimeter-slot"),
        default="offset",
        help="follower formation: leader-frame offsets or perimeter slots (default: offset)",
    )
    p.add_argument(
        "--link",
        default=None,
        help="netem spec applied to every radio link, e.g. 'ge:loss=0.1,burst=3'",
    )
    p.add_argument("--loss", type=_probability, default=None, help="shorthand for --link loss=P")


def mission_fields(args, *, team: bool = True) -> dict:
    """The keyword arguments every mission config takes from the command line, spelled as the
    configs spell them (``SwarmOptions``, ``MissionConfig``, ``AgentProcessOptions`` and
    ``AgentConfig`` share these names): the ``_add_mission_options`` flags, plus with ``team``
    the swarm command's team size, duration, leader kill and output directory."""
    fields = {
        "scenario": args.scenario,
        "seed": args.seed,
        "guidance_hz": args.guidance_hz,
        "beacon_hz": args.beacon_hz,
        "formation": args.formation,
    }
    if team:
        fields.update(
            n_agents=args.agents,
            duration_s=args.duration,
            kill_leader_at_s=args.kill_leader_at,
            out_dir=args.out,
        )
    return fields


def register(subparsers) -> None:
    """Add the swarm, router, agent and ground subcommands."""
    p = subparsers.add_parser(
        "swarm",
        help="run a mission: a Zenoh router and N agent processes (or --inproc on simulated time)",
        description="Start a Zenoh router and N agent processes (agent 0 leads) on wall-clock "
        "time, show a live status line, stop cleanly, write DIR/summary.json, DIR/events.jsonl, "
        "DIR/tracks.png, DIR/truth.jsonl and DIR/logs/. With --inproc no router or process is "
        "started: every agent runs in this process on an in-memory radio network on simulated "
        "time, faster than real time, and writes the same summary.json, events.jsonl and "
        "tracks.png. Example: emberline swarm --agents 4 --scenario calm --duration 30 --inproc",
    )
    p.add_argument(
        "--agents", type=int, default=4, help="number of agents, the leader included (default: 4)"
    )
    _add_mission_options(p)
    p.add_argument(
        "--duration", type=_positive, default=60.0, help="mission length, s (default: 60)"
    )
    p.add_argument(
        "--kill-leader-at",
        type=float,
        default=None,
        help="SIGKILL the current leader at this mission time, s",
    )
    p.add_argument(
        "--inproc",
        action="store_true",
        help="run every agent in this process on simulated time (MemoryNetwork)",
    )
    p.add_argument("--out", default=None, help="output directory (default: runs/swarm-<time>)")
    _add_key_file_option(p)
    p.add_argument("--quiet", action="store_true", help="no live status line")
    p.set_defaults(func=_swarm)

    p = subparsers.add_parser(
        "router",
        help="run a Zenoh router for agents to connect to",
        description="Run a Zenoh router that agent processes and the ground bridge connect to "
        "(what 'emberline swarm' starts for you); it runs until SIGTERM or Ctrl-C. "
        "Example: emberline router --listen tcp/0.0.0.0:7447",
    )
    p.add_argument(
        "--listen",
        action="append",
        required=True,
        help="endpoint to listen on, e.g. tcp/0.0.0.0:7447 (repeatable)",
    )
    p.add_argument(
        "--connect", action="append", default=[], help="another router to join (repeatable)"
    )
    p.add_argument(
        "--scouting", action="store_true", help="enable multicast scouting (off by default)"
    )
    p.add_argument("--parent-pid", type=int, default=None, help=argparse.SUPPRESS)
    p.set_defaults(func=_router)

    p = subparsers.add_parser(
        "agent",
        help="run one agent process against a Zenoh router or peers",
        description="Run one UAV agent (its own sim world, vehicle, sensors and agent logic) "
        "that talks to the rest of the team over Zenoh, for a team spread over several hosts or "
        "started by hand; every agent of a team must be given the same --agents, --scenario, "
        "--seed and --epoch. Example: emberline agent --id 1 --agents 3 --connect "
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
        type=_positive,
        default=None,
        help="stop by itself at this mission time, s (default: run until SIGTERM or Ctrl-C)",
    )
    _add_mission_options(p)
    p.add_argument(
        "--warm-perception",
        choices=("all", "leader", "none"),
        default="leader",
        help="build the perception pipeline before t=0 in every agent (fast handover, "
        "~140 MB each), only in the starting leader (default), or not at all",
    )
    _add_key_file_option(p)
    p.add_argument("--parent-pid", type=int, default=None, help="exit when this process dies")
    p.set_defaults(func=_agent)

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
    _add_scenario_option(p, "the mission's scenario, whose ENU origin is used")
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
        type=_positive,
        default=None,
        help="stop after this many seconds (default: run until SIGTERM or Ctrl-C)",
    )
    _add_key_file_option(p)
    p.add_argument(
        "--key",
        default=None,
        help="the secret itself, as in a key file (prefer --key-file: argv is visible to ps)",
    )
    p.add_argument("--parent-pid", type=int, default=None, help=argparse.SUPPRESS)
    p.set_defaults(func=_ground)


# -- handlers -----------------------------------------------------------------------------


def _swarm(args) -> int:
    try:
        if not 1 <= args.agents <= 254:
            raise _BadInput(f"--agents must be in 1..254, got {args.agents}")
        if args.kill_leader_at is not None and not 0 <= args.kill_leader_at <= args.duration:
            raise _BadInput(
                f"--kill-leader-at {args.kill_leader_at} is outside [0, --duration {args.duration}]"
            )
        if args.kill_leader_at is not None and args.agents < 2:
            raise _BadInput("--kill-leader-at needs at least 2 agents")
        link = _link_text(args)
        _check_scenario(args.scenario)
        key = _key_from_args(args)
        if args.out is not None:
            _check_out_dir(args.out)
    except _BadInput as exc:
        return _error("swarm", str(exc))
    interrupted = _Interrupts()
    with interrupted:
        return _swarm_run(args, link, key, interrupted)


class _Terminated(KeyboardInterrupt):
    """SIGTERM, raised like Ctrl-C so that both stop the mission the same way."""


class _Interrupts:
    """While active, SIGTERM raises ``_Terminated`` (once: a second one during the clean
    shutdown is ignored); ``code`` is the exit status an interruption should give."""

    def __init__(self) -> None:
        self.code = 130
        self._previous = None

    def __enter__(self):
        import signal
        import threading

        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGTERM, self._on_term)
        return self

    def _on_term(self, signum, frame) -> None:
        import signal

        self.code = 128 + signum
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        raise _Terminated()

    def interrupted(self, exc: BaseException) -> int:
        if isinstance(exc, _Terminated):
            self.code = 143
        return self.code

    def __exit__(self, *exc) -> None:
        import signal

        if self._previous is not None:
            signal.signal(signal.SIGTERM, self._previous)


def _swarm_run(args, link, key, interrupts: _Interrupts) -> int:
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
            _print_summary(summary, args.out)
            return interrupts.code
    else:
        from agents.launcher import LaunchError, SwarmLauncher, SwarmOptions

        opts = SwarmOptions(
            **mission_fields(args),
            link=link,
            key_file=None if key is None else str(Path(args.key_file).resolve()),
        )
        status = None if args.quiet else _status_printer()
        launcher = SwarmLauncher(opts, status=status)
        try:
            summary = launcher.run()
        except LaunchError as exc:
            return _error("swarm", str(exc))
        except KeyboardInterrupt as exc:
            code = interrupts.interrupted(exc)
            launcher.stop()
            print("\nemberline swarm: interrupted; writing what was recorded", file=sys.stderr)
            if not launcher.truth_log.count:
                print("emberline swarm: nothing was recorded yet", file=sys.stderr)
                return code
            summary = launcher.finish()
            _print_summary(summary, launcher.out_dir)
            return code
        finally:
            if status is not None:
                status.end()
        args.out = str(launcher.out_dir)
    _print_summary(summary, args.out)
    return 0


def _run_inproc(args, link, key=None):
    import time

    from agents.inproc import MissionConfig, run_mission

    if args.out is None:
        args.out = f"runs/swarm-inproc-{time.strftime('%Y%m%d-%H%M%S')}"
    config = MissionConfig(**mission_fields(args), link_spec=link, key=key)
    status = None if args.quiet else _status_printer()

    def progress(st: dict) -> None:
        from agents.status import format_status

        latest = {a["id"]: a for a in st["agents"] if a.get("alive")}
        dead = [a["id"] for a in st["agents"] if not a.get("alive")]
        status(format_status(st["t_s"], st["duration_s"], latest, args.agents, dead))

    try:
        return run_mission(config, progress=progress if status else None)
    finally:
        if status is not None:
            status.end()


class _status_printer:  # lower-case: it is used like a function
    """Rewrites one stderr line on a terminal; prints a line every few seconds otherwise."""

    def __init__(self) -> None:
        self.tty = sys.stderr.isatty()
        self.count = 0

    def __call__(self, line: str) -> None:
        self.count += 1
        if self.tty:
            print("\r" + line + "\x1b[K", end="", file=sys.stderr, flush=True)
        elif self.count % 10 == 1:
            print(line, file=sys.stderr, flush=True)

    def end(self) -> None:
        if self.tty and self.count:
            print(file=sys.stderr)


def _print_summary(summary: dict, out_dir) -> None:
    from agents.status import format_summary_table

    print(format_summary_table(summary))
    print("outputs: " + ", ".join(output_paths(out_dir)))


def output_paths(out_dir) -> list[str]:
    """Full paths of the files a mission wrote in ``out_dir`` (directories end in ``/``), in
    the order summary.json, events.jsonl, tracks.png, truth.jsonl, logs/."""
    out = Path(out_dir).resolve()
    paths = []
    for name in ("summary.json", "events.jsonl", "tracks.png", "truth.jsonl", "logs"):
        path = out / name
        if path.is_dir():
            paths.append(f"{path}/")
        elif path.exists():
            paths.append(str(path))
    return paths


def _router(args) -> int:
    from agents.bus_zenoh import ZenohBusError
    from agents.router import run_router

    try:
        return run_router(
            args.listen, connect=args.connect, scouting=args.scouting, parent_pid=args.parent_pid
        )
    except ZenohBusError as exc:
        return _error("router", str(exc))
    except Exception as exc:  # zenoh.ZError: endpoint in use or malformed
        if type(exc).__name__ == "ZError":
            return _error("router", f"cannot listen on {args.listen}: {exc}")
        raise


def _agent(args) -> int:
    from agents.agent_process import AgentProcessOptions, run_agent
    from agents.bus_zenoh import ZenohBusError

    try:
        if not 1 <= args.agents <= 254:
            raise _BadInput(f"--agents must be in 1..254, got {args.agents}")
        if not 0 <= args.id < args.agents:
            raise _BadInput(f"--id must be in 0..{args.agents - 1}, got {args.id}")
        if not args.connect and not args.listen:
            raise _BadInput("give at least one --connect (or --listen) endpoint")
        epoch = None
        if args.epoch != "-":
            try:
                epoch = float(args.epoch)
            except ValueError:
                raise _BadInput(
                    f"--epoch must be Unix seconds or '-', got {args.epoch!r}"
                ) from None
            import time

            _check_epoch(epoch, time.time())
        _check_endpoints("--connect", args.connect)
        _check_endpoints("--listen", args.listen)
        link = _link_text(args)
        _check_scenario(args.scenario)
        key = _key_from_args(args)
    except _BadInput as exc:
        return _error("agent", str(exc))
    opts = AgentProcessOptions(
        agent_id=args.id,
        n_agents=args.agents,
        swarm=args.swarm,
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
    )
    try:
        return run_agent(opts)
    except ZenohBusError as exc:
        return _error("agent", str(exc))


def _ground_origin(args, parse_origin):
    """``--origin`` when given, else the ``--scenario``'s origin."""
    if args.origin is not None:
        return parse_origin(args.origin)
    _check_scenario(args.scenario)
    import sim
    from agents.ground import Origin

    sc = sim.scenario(args.scenario)
    return Origin(sc.origin_lat_deg, sc.origin_lon_deg, sc.origin_alt_m)


def _ground(args) -> int:
    from agents.bus_zenoh import ZenohBusError
    from agents.ground import GroundError, parse_origin, run_ground

    try:
        origin = _ground_origin(args, parse_origin)
        key = _key_from_args(args)
        _check_endpoints("--connect", args.connect)
        _check_out_file(args.out)
    except (GroundError, _BadInput) as exc:
        return _error("ground", str(exc))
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
        return _error("ground", str(exc))
