"""``emberline router``: a Zenoh router for agents and the ground bridge to connect to."""

from __future__ import annotations

import argparse

from transport.options import error

__all__ = ["register"]


def register(subparsers) -> None:
    """Add the router subcommand."""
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


def _router(args) -> int:
    from transport.router import run_router
    from transport.zenoh_config import ZenohBusError

    try:
        return run_router(
            args.listen, connect=args.connect, scouting=args.scouting, parent_pid=args.parent_pid
        )
    except ZenohBusError as exc:
        return error("router", str(exc))
    except Exception as exc:  # zenoh.ZError: endpoint in use or malformed
        if type(exc).__name__ == "ZError":
            return error("router", f"cannot listen on {args.listen}: {exc}")
        raise
