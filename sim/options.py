"""The ``--scenario`` option of every command that flies or looks at a sim world.

Cheap to import: the scenario presets are data (``sim.scenarios``); no world is built and
OpenCV is not imported.
"""

from __future__ import annotations

import argparse
import json

from sim.scenarios import SCENARIOS, ScenarioError

__all__ = [
    "add_knob_options",
    "add_scenario_option",
    "check_scenario",
    "override_argv",
    "scenario_overrides",
]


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


def add_knob_options(p: argparse.ArgumentParser, what: str, *, origin: bool = True) -> None:
    """``--set KNOB=VALUE`` (repeatable) and, with ``origin``, ``--origin LAT,LON[,ALT]``: the
    scenario knobs of ``what`` (read back by :func:`scenario_overrides`)."""
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KNOB=VALUE",
        help=f"override a scenario knob of {what}, e.g. --set wind_mps=8 or --set "
        "'gnss_schedule=[[20,30,\"lost\"]]' (repeatable; the knobs: 'emberline sim scenarios')",
    )
    if origin:
        p.add_argument(
            "--origin",
            default=None,
            metavar="LAT,LON[,ALT]",
            help=f"WGS84 position of the ENU origin of {what}, degrees and metres (the ground "
            "bridge georeferences with it; default: the scenario's)",
        )


def scenario_overrides(args: argparse.Namespace) -> tuple[tuple[str, object], ...]:
    """The ``--set`` pairs and ``--origin``, parsed and checked against the scenario
    (ScenarioError names the bad one)."""
    from sim.scenarios import parse_override, scenario

    pairs = tuple(parse_override(text) for text in getattr(args, "overrides", []) or [])
    if getattr(args, "origin", None):
        from pipeline.geodesy import parse_origin

        try:
            o = parse_origin(args.origin)
        except ValueError as exc:
            raise ScenarioError(f"--origin: {exc}") from None
        pairs += (
            ("origin_lat_deg", o.lat_deg),
            ("origin_lon_deg", o.lon_deg),
            ("origin_alt_m", o.alt_m),
        )
    if pairs:
        scenario(args.scenario, **dict(pairs))  # a value the scenario refuses is refused now
    return pairs


def override_argv(pairs) -> list[str]:
    """``--set`` arguments that :func:`scenario_overrides` reads back as ``pairs``."""
    out = []
    for knob, value in pairs:
        if value is None:
            text = "none"
        elif isinstance(value, str):
            text = value
        elif isinstance(value, bool):
            text = "true" if value else "false"
        else:
            text = json.dumps(value)
        out += ["--set", f"{knob}={text}"]
    return out
