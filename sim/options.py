"""The ``--scenario`` option of every command that flies or looks at a sim world.

Cheap to import: the scenario presets are data (``sim.scenarios``); no world is built and
OpenCV is not imported.
"""

from __future__ import annotations

import argparse

from sim.scenarios import SCENARIOS, ScenarioError

__all__ = ["add_scenario_option", "check_scenario"]


def add_scenario_option(p: argparse.ArgumentParser, what: str = "sim scenario") -> None:
    """``--scenario NAME`` (default ``wind-driven``); the help lists the presets."""
    p.add_argument(
        "--scenario",
        default="wind-driven",
        metavar="NAME",
        help=f"{what}: {', '.join(SCENARIOS)} (default: %(default)s; "
        "see 'emberline sim scenarios')",
    )


def check_scenario(name: str) -> None:
    """ScenarioError unless ``name`` is one of the presets."""
    if name not in SCENARIOS:
        raise ScenarioError(f"unknown scenario {name!r} (choose from {', '.join(SCENARIOS)})")
