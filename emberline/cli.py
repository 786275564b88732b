"""The ``emberline`` command line.

One entry point; each package contributes its subcommands through a module that defines
``register(subparsers)``. Registration must stay cheap: heavy imports (OpenCV, Zenoh) belong
inside the handler a subcommand sets with ``parser.set_defaults(func=...)``, so that
``emberline --help`` answers at once. A handler takes the parsed ``argparse.Namespace`` and
returns a process exit code.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

__all__ = ["build_parser", "main"]

#: Modules that contribute subcommands, in the order they appear in ``--help``.
SUBCOMMAND_MODULES: tuple[str, ...] = (
    "codec.cli",
    "swarm.cli",
    "transport.cli",
    "ground.cli",
    "trials.cli",
    "sim.cli",
    "pipeline.cli",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="emberline",
        description=(
            "Emberline: Thermal-RGB fusion perimeter tracking for micro-UAV teams over "
            "lossy, low-bandwidth links."
        ),
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module_name in SUBCOMMAND_MODULES:
        importlib.import_module(module_name).register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    func = getattr(args, "func", None)
    if func is None:
        parser.print_help()
        return 2
    try:
        return int(func(args) or 0)
    except KeyboardInterrupt:
        print(f"emberline {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
