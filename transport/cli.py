"""``emberline router``: a Zenoh router for agents and the ground bridge to connect to;
``emberline keys init``: the team's CA, certificates and HMAC secret."""

from __future__ import annotations

import argparse

from transport.console import STOP_HELP
from transport.options import (
    OptionError,
    add_tls_option,
    add_verbose_option,
    error,
    tls_from_args,
    zenoh_failure,
)

__all__ = ["register"]


def register(subparsers) -> None:
    """Add the router subcommand."""
    p = subparsers.add_parser(
        "router",
        help="run a Zenoh router for agents to connect to",
        description="Run a Zenoh router that agent processes and the ground bridge connect to "
        f"(what 'emberline swarm' starts for you); it runs until SIGTERM or Ctrl-C. {STOP_HELP} "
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
    p.add_argument(
        "--agents",
        type=int,
        default=None,
        help="team size N: caps each agent's beacons per link (default: from --tls DIR, "
        "else guidance only is capped)",
    )
    p.add_argument(
        "--no-rate-limit",
        action="store_true",
        help="forward whatever comes in (default: per-link caps of 40 guidance and 100 beacons "
        "per agent per second, twice what a team sends, so one flooding link cannot drown "
        "the others)",
    )
    add_tls_option(p)
    p.add_argument(
        "--no-truth",
        action="store_true",
        help="with --tls: agents may not publish the simulator's truth record (a real "
        "deployment has none)",
    )
    add_verbose_option(p)
    p.add_argument("--parent-pid", type=int, default=None, help=argparse.SUPPRESS)
    p.set_defaults(func=_router)

    p = subparsers.add_parser(
        "keys",
        help="create the team's certificates and secret (keys init DIR)",
        description="Manage a swarm's key directory. 'emberline keys init DIR --agents N' "
        "creates, with files mode 0600: a swarm CA, a router certificate, one certificate per "
        "agent id (CN agent-K), one for the ground bridge (CN ground) and one for a mission "
        "launcher's recorder (CN recorder), and the swarm's HMAC secret (swarm.key). Give "
        "every process --tls DIR (each reads only its own key; keep ca.key offline).",
    )
    sub = p.add_subparsers(dest="keys_command", metavar="COMMAND", required=True)
    q = sub.add_parser(
        "init",
        help="create a key directory",
        description="Create a key directory for a team of --agents N in swarm --swarm.",
    )
    q.add_argument("dir", metavar="DIR", help="directory to create (mode 0700)")
    q.add_argument("--agents", type=int, required=True, help="team size N: agent ids 0..N-1")
    q.add_argument(
        "--swarm",
        default="emberline",
        help="swarm name the access rules are written for (default: %(default)s)",
    )
    q.add_argument(
        "--host",
        action="append",
        default=[],
        help="a host name or IP address routers are reached at, besides localhost and "
        "127.0.0.1 (repeatable; it goes into the router certificate)",
    )
    q.add_argument(
        "--days", type=int, default=365, help="certificate lifetime, days (default: 365)"
    )
    q.add_argument("--force", action="store_true", help="replace keys already in DIR")
    q.set_defaults(func=_keys_init)


def _keys_init(args) -> int:
    import re

    from transport.pki import KeysError, init_keys

    if not re.fullmatch(r"[A-Za-z0-9_-]+", args.swarm):
        return error("keys", f"--swarm must be letters, digits, '-' or '_', got {args.swarm!r}")
    if args.days < 1:
        return error("keys", f"--days must be at least 1, got {args.days}")
    try:
        written = init_keys(
            args.dir,
            args.agents,
            swarm=args.swarm,
            hosts=args.host,
            force=args.force,
            valid_days=args.days,
        )
    except KeysError as exc:
        return error("keys", str(exc))
    print(
        f"emberline keys: wrote {len(written)} files to {args.dir} for swarm {args.swarm!r}, "
        f"agents 0..{args.agents - 1} (mode 0600; move ca.key offline)"
    )
    return 0


def _router(args) -> int:
    from transport.acl import access_control
    from transport.pki import ROUTER
    from transport.router import run_router
    from transport.zenoh_config import ZenohBusError, radio_rate_limits

    try:
        tls, manifest = tls_from_args(args, ROUTER)
    except OptionError as exc:
        return error("router", str(exc))
    if args.no_truth and manifest is None:
        return error("router", "--no-truth is an access rule: it needs --tls DIR")
    if manifest is not None and args.agents not in (None, manifest["agents"]):
        return error(
            "router",
            f"--agents {args.agents}: the keys in --tls {args.tls} are for "
            f"{manifest['agents']} agents",
        )
    acl = None
    if manifest is not None:
        acl = access_control(manifest["swarm"], manifest["agents"], truth=not args.no_truth)
    n_agents = args.agents if args.agents is not None else (manifest or {}).get("agents")
    if n_agents is not None and not 1 <= n_agents <= 255:
        return error("router", f"--agents must be in 1..255, got {n_agents}")
    caps = None if args.no_rate_limit else radio_rate_limits(n_agents)
    try:
        return run_router(
            args.listen,
            connect=args.connect,
            scouting=args.scouting,
            parent_pid=args.parent_pid,
            tls=tls,
            access_control=acl,
            downsampling=caps,
        )
    except ZenohBusError as exc:
        return zenoh_failure("router", exc, args)
