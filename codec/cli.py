"""``emberline codec-demo``: registered here so that the codec's own example ships with it."""

from __future__ import annotations

import argparse
import sys

__all__ = ["register"]

DESCRIPTION = (
    "Generate a seeded star-shaped fire front, simplify it with RDP at eps = k * GSD, "
    "optionally raise eps until the Guidance fits a byte budget (what the leader does every "
    "broadcast), encode it, print the frame in hex, decode it back, check the vertex error "
    "bound, and compare the size with TWKB, Google encoded polyline, GeoJSON and a MAVLink "
    "fence upload of the same vertices. Example: emberline codec-demo --budget-bytes 250"
)


def _handler(args: argparse.Namespace) -> int:
    from codec import CodecError, demo

    try:
        return demo.run_demo(args)
    except (demo.DemoError, CodecError) as exc:
        print(
            f"emberline codec-demo: error: {exc} (see emberline codec-demo --help)",
            file=sys.stderr,
        )
        return 2


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "codec-demo",
        help="encode a realistic fire perimeter, print the bytes, decode it, compare sizes",
        description=DESCRIPTION,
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
