"""``emberline codec-demo``: registered here so that the codec's own example ships with it."""

from __future__ import annotations

import argparse
import sys

from codec import demo

__all__ = ["register"]


def _handler(args: argparse.Namespace) -> int:
    from codec import CodecError

    try:
        return demo.run_demo(args)
    except (demo.DemoError, CodecError) as exc:
        print(f"emberline codec-demo: error: {exc}", file=sys.stderr)
        return 2


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "codec-demo",
        help="encode a realistic fire perimeter, print the bytes, decode it, compare sizes",
        description=demo.__doc__.split("\n\n")[1],
    )
    parser.add_argument("--seed", type=int, default=1, help="seed of the fire front (default 1)")
    parser.add_argument(
        "--radius-m", type=float, default=40.0, help="mean fire radius in metres (default 40)"
    )
    parser.add_argument(
        "--gsd-m", type=float, default=0.15, help="ground sample distance in metres (default 0.15)"
    )
    parser.add_argument(
        "--eps-gsd",
        type=float,
        default=3.0,
        help="RDP tolerance in GSD units, eps = k * GSD (default 3)",
    )
    parser.add_argument(
        "--budget-bytes",
        type=int,
        default=None,
        help="raise eps in 0.5-GSD steps until the frame fits this many bytes (e.g. 250)",
    )
    parser.add_argument(
        "--key", default=None, help="sign the frame with this shared secret (48-bit HMAC tag)"
    )
    parser.set_defaults(func=_handler)
