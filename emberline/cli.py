"""The ``emberline`` command line.

One entry point; each package contributes its subcommands through a module that defines
``register(subparsers)``. Registration must stay cheap: heavy imports (OpenCV, Zenoh) belong
inside the handler a subcommand sets with ``parser.set_defaults(func=...)``, so that
``emberline --help`` answers at once. A handler takes the parsed ``argparse.Namespace`` and
returns a process exit code.

Every parser of the tree is an :class:`OneLineErrorParser` (``add_subparsers`` makes its
subparsers of its parser's class), so an argument argparse refuses is one stderr line,
``emberline <cmd>: error: <msg> (see emberline <cmd> --help)``, exit status 2, like the errors
the handlers find (``transport.options.error``).
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

__all__ = ["OneLineErrorParser", "build_parser", "main"]

#: Modules that contribute subcommands, in the order they appear in ``--help``.
SUBCOMMAND_MODULES: tuple[str, ...] = (
    "codec.cli",
    "swarm.cli",
    "transport.cli",
    "ground.cli",
    "trials.cli",
    "sim.cli",
    "pipeline.cli",
    "trials.evaluate.cli",
)


class OneLineErrorParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors are one line with a pointer to ``--help`` instead
    of the usage block."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineErrorParser(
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
    args, unknown = parser.parse_known_args(argv)
    if unknown:  # said by the subcommand's parser, which names it and its --help
        _command_parser(parser, args.command).error(f"unrecognized arguments: {' '.join(unknown)}")
    func = getattr(args, "func", None)
    if func is None:
        parser.print_help()
        return 2
    try:
        return int(func(args) or 0)
    except KeyboardInterrupt:
        print(f"emberline {args.command}: interrupted", file=sys.stderr)
        return 130


def _command_parser(parser: argparse.ArgumentParser, command: str | None):
    """The parser of subcommand ``command`` (the top-level parser without one)."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction) and command in action.choices:
            return action.choices[command]
    return parser


if __name__ == "__main__":
    sys.exit(main())
