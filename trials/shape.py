"""What shapes a run, so that a resumed grid reuses only runs made the same way.

A run's *shape* is every parameter its result depends on: the trial's grid coordinates and
its shared parameters (scenario, agents, duration, link), how it was run (the runner's own
shape: in-process or processes, extra ``swarm`` arguments such as ``--set``), and the version
of the software and of the wire format. ``trial.json`` records it beside each run.

A grid directory holds runs of one *family*: the shape without the grid's axes (loss, burst,
beacon rate, seed). A grid of another family in the same directory is refused rather than
mixed, and a resumed grid reuses a run only when its recorded shape is this trial's.
"""

from __future__ import annotations

from dataclasses import asdict
from importlib import metadata

from trials.grid import Trial

__all__ = ["AXES", "GridMismatch", "difference", "family", "run_shape", "software_version"]

#: The grid's axes: runs that differ only in these belong to one grid.
AXES: tuple[str, ...] = ("loss", "burst", "beacon_hz", "seed", "link")


class GridMismatch(ValueError):
    """A directory holds runs made another way (the message says which parameter differs)."""


def software_version() -> str:
    """``emberline <package version>, wire v<codec.VERSION>``."""
    import codec

    try:
        package = metadata.version("emberline")
    except metadata.PackageNotFoundError:
        package = "unknown"
    return f"emberline {package}, wire v{codec.VERSION}"


def run_shape(trial: Trial, runner_shape: dict) -> dict:
    """Every parameter a run's result depends on, as JSON-ready values."""
    return {
        **asdict(trial),
        "link": trial.link,
        "runner": dict(runner_shape),
        "version": software_version(),
    }


def family(shape: dict) -> dict:
    """The shape without the grid's axes."""
    return {k: v for k, v in shape.items() if k not in AXES}


def difference(recorded: dict | None, wanted: dict) -> str:
    """The first parameter in which a recorded shape differs from the wanted one, in words
    (empty when they agree)."""
    if not recorded:
        return "it has no recorded parameters (made by an older emberline)"
    for key in sorted(set(recorded) | set(wanted)):
        if recorded.get(key) != wanted.get(key):
            return f"{key} {recorded.get(key)!r} there, {wanted.get(key)!r} here"
    return ""
