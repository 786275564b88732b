"""Trials: grids of missions over loss × burst × beacon rate × seed, their statistics and reports.

=========================  ====================================================================
``trials.grid``            ``TrialGrid`` and its ``Trial`` runs, the link spec of a grid point
``trials.runner``          ``run_grid`` (resume, jobs, a crash is a row) and the swarm runner
``trials.table``           ``trials.csv`` written and read back
``trials.stats``           mean ± Student-t CI over seeds, per setting, and the goal checks
``trials.report``          ``trials.md`` and the PNG plots
``trials.progress``        the progress bar with its ETA
``trials.cli``             registers ``emberline trials``
=========================  ====================================================================

A trial is a whole ``emberline swarm`` mission; nothing here re-implements one.
Names load on first use (PEP 562).
"""

from __future__ import annotations

import importlib
from typing import Any

#: public name -> module that defines it
_EXPORTS: dict[str, str] = {
    "KEY_METRICS": "trials.grid",
    "Trial": "trials.grid",
    "TrialGrid": "trials.grid",
    "link_spec_for": "trials.grid",
    "RunResult": "trials.runner",
    "SubprocessRunner": "trials.runner",
    "run_grid": "trials.runner",
    "subprocess_runner": "trials.runner",
    "flatten_summary": "trials.table",
    "read_csv": "trials.table",
    "write_csv": "trials.table",
    "SettingStats": "trials.stats",
    "aggregate": "trials.stats",
    "goal_checks": "trials.stats",
    "mean_ci": "trials.stats",
    "t_quantile": "trials.stats",
    "write_markdown": "trials.report",
    "write_plots": "trials.report",
    "ProgressBar": "trials.progress",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module_name = _EXPORTS.get(name)
    if module_name is None:
        raise AttributeError(f"module 'trials' has no attribute {name!r}")
    value = getattr(importlib.import_module(module_name), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
