"""The mission options ``swarm``, ``agent`` and ``trials`` share, and the configs they fill.

``add_mission_options`` declares the flags that shape one mission (scenario, seed, rates,
formation, link); ``mission_fields`` reads them back under the names every mission config
uses (``SwarmOptions``, ``MissionConfig``, ``AgentProcessOptions``, ``AgentConfig``), so one
flag reaches every config the same way. Values are checked when parsed (rates against the
runtime's own limits) or before anything starts (:func:`link_text`, :func:`check_out_dir`),
with :class:`transport.options.OptionError` naming the option.
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path

from sim.options import add_knob_options, add_scenario_option, scenario_overrides
from swarm import limits
from transport.options import OptionError, tls_from_args

__all__ = [
    "add_chaos_options",
    "add_mission_options",
    "check_hosts",
    "check_out_dir",
    "check_tls",
    "link_text",
    "mission_fields",
    "probability",
    "rate_hz",
    "start_pose",
    "start_pose_text",
    "time_window",
]


def rate_hz(limit_name: str):
    """An argparse type for a rate in (0, max] Hz, the max being the runtime's own limit
    (``swarm.limits.<limit_name>``)."""

    def parse(text: str) -> float:
        limit = getattr(limits, limit_name)
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not (math.isfinite(value) and 0 < value <= limit):
            raise argparse.ArgumentTypeError(f"must be a rate in (0, {limit:g}] Hz, got {text!r}")
        return value

    return parse


def probability(text: str) -> float:
    """An argparse type: a number in [0, 1]."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"must be a probability in [0, 1], got {text!r}")
    return value


def add_mission_options(p: argparse.ArgumentParser) -> None:
    """--scenario, --seed, --beacon-hz, --guidance-hz, --formation, --link, --loss."""
    add_scenario_option(p)
    p.add_argument("--seed", type=int, default=0, help="world, sensor and link seed (default: 0)")
    p.add_argument(
        "--beacon-hz",
        type=rate_hz("BEACON_HZ_MAX"),
        default=5.0,
        help="State beacon rate, Hz, at most the runtime's BEACON_HZ_MAX (default: 5)",
    )
    p.add_argument(
        "--guidance-hz",
        type=rate_hz("GUIDANCE_HZ_MAX"),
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
    p.add_argument("--loss", type=probability, default=None, help="shorthand for --link loss=P")
    add_knob_options(p, "every agent's world")


def start_pose(text: str) -> tuple[float, float, float, float]:
    """argparse type of ``--start-pose X,Y,Z,HDG`` (metres ENU, heading in degrees from north)
    → ``(x_m, y_m, z_m, yaw_rad)`` with yaw counter-clockwise from east."""
    import math

    parts = text.split(",")
    try:
        x, y, z, hdg = (float(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"want X,Y,Z,HDG (metres east, north, up; heading in degrees from north), got {text!r}"
        ) from None
    if not all(math.isfinite(v) for v in (x, y, z, hdg)) or z <= 0:
        raise argparse.ArgumentTypeError(f"{text!r}: finite numbers, Z above the ground")
    return x, y, z, math.radians(90.0 - hdg)


def start_pose_text(pose) -> str:
    """``--start-pose`` text of ``(x_m, y_m, z_m, yaw_rad)`` (inverse of :func:`start_pose`)."""
    import math

    x, y, z, yaw = pose
    return f"{x:.3f},{y:.3f},{z:.3f},{(90.0 - math.degrees(yaw)) % 360.0:.3f}"


def mission_fields(args: argparse.Namespace, *, team: bool = True) -> dict:
    """The keyword arguments every mission config takes from the command line, spelled as the
    configs spell them: the :func:`add_mission_options` flags, plus with ``team`` the swarm
    command's team size, duration, leader kill and output directory."""
    fields = {
        "scenario": args.scenario,
        "seed": args.seed,
        "guidance_hz": args.guidance_hz,
        "beacon_hz": args.beacon_hz,
        "formation": args.formation,
        "scenario_overrides": scenario_overrides(args),
    }
    if team:
        fields.update(
            n_agents=args.agents,
            duration_s=args.duration,
            kill_leader_at_s=args.kill_leader_at,
            out_dir=args.out,
        )
    return fields


def link_text(args: argparse.Namespace) -> str | None:
    """The effective netem spec of ``--link`` and ``--loss`` (validated), or None."""
    parts = []
    if getattr(args, "link", None) and args.link.strip().lower() not in ("", "none"):
        parts.append(args.link.strip())
    if getattr(args, "loss", None):
        if parts and _spec_sets_loss(parts[0]):
            raise OptionError("--loss and --link both set the loss; give one")
        parts.append(f"loss={args.loss}")
    if not parts:
        return None
    import netem

    text = ";".join(parts)
    try:
        netem.parse_spec(text)
    except netem.SpecError as exc:
        raise OptionError(f"bad link spec {text!r}: {exc}") from exc
    return text


def _spec_sets_loss(spec: str) -> bool:
    """Whether a netem spec names a ``loss`` field (``loss=P``, ``ge:loss=P,...``)."""
    for clause in spec.replace(";", ",").split(","):
        name = clause.split(":")[-1].split("=")[0].strip().lower()
        if name == "loss":
            return True
    return False


def check_out_dir(path: str) -> None:
    """Create the output directory now, so a bad ``--out`` is an error line, not a traceback
    after the mission ran."""
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise OptionError(f"--out {path}: exists and is not a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OptionError(f"--out {path}: cannot create it ({exc.strerror or exc})") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise OptionError(f"--out {path}: the directory is not writable")


def time_window(text: str) -> tuple[float, float]:
    """An argparse type: ``A,B`` mission times with 0 <= A < B."""
    try:
        a, b = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"want A,B in seconds, got {text!r}") from None
    if not (math.isfinite(a) and math.isfinite(b) and 0 <= a < b):
        raise argparse.ArgumentTypeError(f"want 0 <= A < B, got {text!r}")
    return (a, b)


def check_tls(args) -> None:
    """``swarm --tls DIR``: the directory has a certificate for every agent, the ground bridge,
    the router and the launcher's recorder."""
    from transport.pki import GROUND, RECORDER, ROUTER

    if args.tls is None:
        return
    if args.inproc:
        raise OptionError("--tls secures Zenoh links; --inproc has none: drop one of them")
    for name in (ROUTER, RECORDER, GROUND):
        _ident, manifest = tls_from_args(args, name)
    if args.agents > manifest["agents"]:
        raise OptionError(
            f"--agents {args.agents}: the keys in --tls {args.tls} are for "
            f"{manifest['agents']} agents (emberline keys init --agents N)"
        )
    from transport.pki import agent_name

    for k in range(args.agents):
        tls_from_args(args, agent_name(k))


def add_chaos_options(p: argparse.ArgumentParser) -> None:
    """``emberline swarm``'s scheduled faults (``swarm.chaos``)."""
    p.add_argument(
        "--stop-leader",
        type=time_window,
        default=None,
        metavar="A,B",
        help="chaos: SIGSTOP the current leader at mission time A, SIGCONT it at B (s)",
    )
    p.add_argument(
        "--router-outage",
        type=time_window,
        default=None,
        metavar="A,B",
        help="chaos: SIGKILL the router at mission time A and start it again at B (s); the "
        "agents reconnect by themselves",
    )
    p.add_argument(
        "--restart-follower",
        type=time_window,
        default=None,
        metavar="A,B",
        help="chaos: SIGKILL a follower (the highest id that does not lead) at mission time A "
        "and start it again at B (s), its airframe where the killed process left it",
    )
    p.add_argument(
        "--clock-skew",
        type=float,
        default=0.0,
        metavar="S",
        help="chaos: odd agents' mission clocks run S seconds ahead of the leader's, even ones "
        "(but agent 0) S seconds behind (default: 0)",
    )
    p.add_argument(
        "--hosts",
        type=int,
        default=None,
        metavar="N",
        help="spread the team over N network-namespace hosts on this machine, one router each, "
        "joined router to router; the leader on host 1, the bridge on host N (needs root)",
    )
    p.add_argument(
        "--partition",
        type=time_window,
        default=None,
        metavar="A,B",
        help="chaos, with --hosts: cut host N off the others at mission time A, join it at B",
    )


def check_hosts(args) -> None:
    """``--hosts N`` and ``--partition``: at least 2 hosts, processes, root."""
    if args.partition is not None and args.hosts is None:
        raise OptionError("--partition cuts a host off: it needs --hosts N")
    if args.hosts is None:
        return
    if args.hosts < 2:
        raise OptionError(f"--hosts must be at least 2, got {args.hosts}")
    if args.inproc:
        raise OptionError("--hosts runs processes in network namespaces: drop --inproc")
    from swarm.hosts import available

    why = available()
    if why is not None:
        raise OptionError(f"--hosts: {why}")
