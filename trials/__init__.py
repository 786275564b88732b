"""Trials: grids of missions over loss × burst × beacon rate × seed, their statistics and reports.

=========================  ====================================================================
``trials.grid``            ``TrialGrid`` and its ``Trial`` runs, the link spec of a grid point
``trials.executor``        the executor seam: ``run_cells`` runs ``Cell`` tasks on Dask
``trials.cluster``         a local cluster or a running scheduler, the workers' version check
``trials.runner``          ``run_grid`` (resume, a crash is a row) and ``MissionRunner``
``trials.cells``           the cell functions: one mission in the worker, or its processes
``trials.table``           ``trials.csv`` written and read back
``trials.stats``           mean ± Student-t CI over seeds, per setting, and the goal checks
``trials.report``          ``trials.md`` and the PNG plots
``trials.progress``        the progress bar with its ETA
``trials.cli``             registers ``emberline trials``
=========================  ====================================================================

A trial is a whole ``emberline swarm`` mission; nothing here re-implements one.
Names load on first use (PEP 562, through ``lazy_loader``).
"""

import lazy_loader

__getattr__, __dir__, __all__ = lazy_loader.attach(
    __name__,
    submod_attrs={
        "grid": ["KEY_METRICS", "Trial", "TrialGrid", "link_spec_for"],
        "runner": ["MissionRunner", "RunResult", "run_grid"],
        "cells": ["fly_inproc", "fly_processes"],
        "table": ["flatten_summary", "read_csv", "write_csv"],
        "stats": [
            "SettingStats",
            "aggregate",
            "goal_checks",
            "mean_ci",
            "status_counts",
            "t_quantile",
            "where_and_when",
        ],
        "report": ["write_markdown", "write_plots"],
        "progress": ["ProgressBar"],
        "executor": ["Cell", "CellOutcome", "pending", "run_cells"],
        "cluster": ["ClusterError", "WorkerVersionMismatch"],
    },
)
