"""Running an evaluation: plan, skip what DIR already holds, run the rest through
``trials.executor`` (each result written as it arrives), then the tables, plots and report.

:func:`write_report` rebuilds every output from the cell records alone, so a report can be
redrawn from a finished (or partly finished) folder without running anything.
"""

from __future__ import annotations

import fnmatch
import json
import os
import platform
import shlex
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from trials.evaluate import cells as cell_fns
from trials.evaluate import embedded
from trials.evaluate.claims import build_claims
from trials.evaluate.plan import CellSpec, Size, build_plan
from trials.evaluate.plots import write_plots
from trials.evaluate.report import build_blocks
from trials.evaluate.report_html import write_html
from trials.evaluate.report_md import write_markdown
from trials.evaluate.sections import build_tables
from trials.evaluate.store import (
    EvaluateError,
    finished,
    load_records,
    write_json,
    write_record,
)
from trials.evaluate.tables import CI_LEVEL, Table, write_table

__all__ = ["EvaluateError", "Outcome", "cell_command", "evaluate", "select", "write_report"]


@dataclass(frozen=True)
class Outcome:
    cells: int
    skipped: int
    ran: int
    failed: int
    wall_s: float
    out_dir: Path


def cell_command(size: Size, seeds: int, key: str, out_dir: Path) -> str:
    """The command that runs this one cell again (into its own folder)."""
    return shlex.join(
        [
            "emberline",
            "evaluate",
            "--size",
            size.name,
            "--seeds",
            str(seeds),
            "--only",
            key,
            "--out",
            str(Path(out_dir) / "rerun" / key),
        ]
    )


def select(specs: Sequence[CellSpec], patterns: Sequence[str]) -> list[CellSpec]:
    """The cells whose key matches one of the glob ``patterns`` (all without patterns)."""
    if not patterns:
        return list(specs)
    out = [s for s in specs if any(fnmatch.fnmatchcase(s.key, p) for p in patterns)]
    if not out:
        raise EvaluateError(f"--only {' '.join(patterns)}: matches no cell of this plan")
    return out


def _record(spec: CellSpec, size: Size, seeds: int, out_dir: Path, outcome) -> dict:
    return {
        "key": spec.key,
        "fn": f"trials.evaluate.cells.{spec.fn}",
        "kwargs": spec.kwargs,
        "sections": spec.sections,
        "seed": spec.seed,
        "command": cell_command(size, seeds, spec.key, out_dir),
        "call": f"trials.evaluate.cells.{spec.fn}(**{json.dumps(spec.kwargs, sort_keys=True)})",
        "status": outcome.status,
        "value": outcome.value,
        "error": outcome.error,
        "traceback": getattr(outcome, "traceback", ""),
        "attempts": outcome.attempts,
        "worker": outcome.worker,
        "wall_s": outcome.wall_s,
        "finished_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }


def evaluate(
    out_dir: Path,
    size: Size,
    seeds: int | None = None,
    *,
    resume: bool = False,
    only: Sequence[str] = (),
    jobs: int | None = None,
    cluster: str | None = None,
    retries: int = 2,
    progress=True,
    argv: Sequence[str] = (),
) -> Outcome:
    """Run the evaluation into ``out_dir`` and write its report; see the module docstring."""
    from trials.executor import Cell, run_cells

    n_seeds = size.seeds if seeds is None else int(seeds)
    specs = select(build_plan(size, n_seeds), only)
    out_dir = Path(out_dir)
    records = load_records(out_dir)
    if records and not resume:
        raise EvaluateError(
            f"--out {out_dir}: holds cells of an earlier run; pass --resume to go on with it "
            "(finished cells are kept), or choose a new --out"
        )
    done = finished(records, specs)
    todo = [s for s in specs if s.key not in done]
    out_dir.mkdir(parents=True, exist_ok=True)
    started = time.time()
    plan = {
        "size": size.name,
        "seeds": n_seeds,
        "only": list(only),
        "argv": list(argv),
        "cells": [s.key for s in specs],
        "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(started)),
        "loadavg_start": os.getloadavg()[0],
    }
    write_json(out_dir / "plan.json", plan)
    by_key = {s.key: s for s in todo}
    failed = 0

    def keep(outcome) -> None:
        nonlocal failed
        failed += outcome.status != "ok"
        write_record(out_dir, _record(by_key[outcome.key], size, n_seeds, out_dir, outcome))

    cells = [Cell(s.key, getattr(cell_fns, s.fn), s.kwargs) for s in todo]
    try:
        run_cells(
            cells,
            jobs=jobs,
            cluster=cluster,
            retries=retries,
            on_outcome=keep,
            progress=progress,
            log_path=out_dir / "dask.log",
        )
    finally:
        plan.update(wall_s=time.time() - started, loadavg_end=os.getloadavg()[0])
        write_json(out_dir / "plan.json", plan)
        write_report(out_dir, specs, size, n_seeds, wall_s=time.time() - started, argv=argv)
    return Outcome(len(specs), len(done), len(todo), failed, time.time() - started, out_dir)


def _cells_tables(specs, records) -> tuple[Table, Table]:
    cols = ["key", "sections", "seed", "status", "attempts", "wall_s", "worker", "error", "command"]
    cells = Table("cells", "Every cell", cols)
    fails = Table("failures", "Cells that did not finish", ["key", "status", "error", "command"])
    for s in specs:
        r = records.get(s.key) or {"status": "not run", "attempts": 0, "command": "", "error": ""}
        row = {
            "key": s.key,
            "sections": " ".join(s.sections),
            "seed": s.seed,
            "status": r["status"],
            "attempts": r.get("attempts"),
            "wall_s": r.get("wall_s"),
            "worker": r.get("worker", ""),
            "error": (r.get("error") or "").splitlines()[0] if r.get("error") else "",
            "command": r.get("command", ""),
        }
        cells.add(row)
        if r["status"] != "ok":
            fails.add(row)
    cells.display = ["key", "seed", "status", "attempts", "wall_s", "command"]
    return cells, fails


def _run_table(size, seeds, specs, records, wall_s, argv) -> Table:
    host = embedded.host_cpu()
    ok = sum(1 for s in specs if (records.get(s.key) or {}).get("status") == "ok")
    t = Table("run", "This run", ["field", "value"])
    for k, v in (
        ("size", size.name),
        ("seeds", seeds),
        ("agents per mission", size.agents),
        ("mission duration (s)", size.duration_s),
        ("confidence level (%)", 100 * CI_LEVEL),
        ("cells", len(specs)),
        ("cells ok", ok),
        ("cells not ok", len(specs) - ok),
        ("wall time of this invocation (s)", wall_s),
        (
            "cell time, all cells summed (s)",
            sum((r.get("wall_s") or 0.0) for r in records.values()),
        ),
        ("cpu model", host["cpu_model"]),
        ("cpu clock reported (MHz)", host["cpu_mhz"]),
        ("python", platform.python_version()),
        ("command", shlex.join(["emberline", "evaluate", *argv])),
    ):
        t.add({"field": k, "value": v})
    return t


def _scaling_table() -> Table:
    t = Table("scaling", "The scaling factor and where it comes from", ["quantity", "value"])
    host = embedded.host_cpu()
    for k, v in (
        ("central factor (host core time to Cortex-A76 core time)", embedded.SCALE_FACTOR),
        ("pessimistic factor", embedded.SCALE_FACTOR_HIGH),
        ("source", embedded.SCALE_SOURCE),
        ("the factor holds for", embedded.SCALE_HOST),
        ("host cpu", host["cpu_model"]),
        ("host clock reported (MHz)", host["cpu_mhz"]),
    ):
        t.add({"quantity": k, "value": v})
    return t


def write_report(
    out_dir: Path, specs: Sequence[CellSpec], size: Size, seeds: int, *, wall_s=None, argv=None
) -> None:
    """Every CSV, plot and the report from the records in ``out_dir`` for ``specs``; without
    ``wall_s`` and ``argv`` (a redraw), the run table shows the last run's from plan.json."""
    out_dir = Path(out_dir)
    try:
        last = json.loads((out_dir / "plan.json").read_text())
    except (OSError, ValueError):
        last = {}
    if wall_s is None or argv is None:
        wall_s = last.get("wall_s") if wall_s is None else wall_s
        argv = last.get("argv", []) if argv is None else argv
    records = {k: r for k, r in load_records(out_dir).items() if k in {s.key for s in specs}}
    tables = build_tables(records)
    tables["claims"] = build_claims(tables)
    tables["cells"], tables["failures"] = _cells_tables(specs, records)
    tables["run"] = _run_table(size, seeds, specs, records, wall_s, argv)
    for when in ("start", "end"):
        load = last.get(f"loadavg_{when}")
        tables["run"].add({"field": f"host load average at the {when} (1 min)", "value": load})
    tables["scaling"] = _scaling_table()
    for t in tables.values():
        write_table(out_dir, t)
    write_plots(out_dir, tables)
    blocks = build_blocks(tables)
    write_markdown(out_dir, blocks)
    write_html(out_dir, blocks)
