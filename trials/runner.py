"""Running a grid: one Dask task per trial (``trials.executor``), results as rows, resume.

:class:`MissionRunner` says how a trial's mission is flown (in the worker's process on simulated
time, or ``emberline swarm`` with its router and agent processes, ``trials.cells``) and makes
its :class:`~trials.executor.Cell`; :func:`run_grid` resumes, submits the cells that are left
and writes each row as its outcome arrives. ``execute`` (default ``trials.executor.run_cells``)
is injectable, so the grid, resume, crash handling and aggregation are testable without
processes.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

from trials import cells as mission_cells
from trials.executor import Cell, CellOutcome
from trials.grid import Trial
from trials.shape import GridMismatch, difference, family, run_shape
from trials.table import flatten_summary, write_csv

__all__ = [
    "GridMismatch",
    "MissionRunner",
    "RunResult",
    "check_out_dir",
    "run_grid",
]


@dataclass(frozen=True)
class RunResult:
    """What one run produced: ``status`` in STATUSES, the summary when there is one."""

    status: str
    summary: dict | None = None
    returncode: int | None = None
    wall_s: float = 0.0
    message: str = ""
    attempts: int = 1
    worker: str = ""


@dataclass(frozen=True)
class MissionRunner:
    """How each trial's mission is flown: ``inproc`` (on simulated time, in the worker's own
    process) or real agent processes over Zenoh; extra ``swarm`` arguments (``--set``), and
    the wall-clock limit of one mission; ``record``: each run writes its ``mission.mcap`` (off
    for big grids: it changes no figure, so it is not part of the run's shape)."""

    inproc: bool
    timeout_s: float
    extra_args: tuple[str, ...] = ()
    knobs: tuple[tuple[str, object], ...] = ()
    record: bool = True

    def _swarm_args(self) -> tuple[str, ...]:
        return self.extra_args if self.record else (*self.extra_args, "--no-record")

    def shape(self) -> dict:
        """How this runner makes a run, beside the trial's own parameters (``trials.shape``)."""
        return {"inproc": self.inproc, "args": list(self.extra_args)}

    def command(self, trial: Trial, run_dir: Path) -> list[str]:
        """The ``emberline swarm`` command line that flies the same mission by hand."""
        argv = mission_cells.swarm_argv(
            **_mission_kwargs(trial), extra_args=self._swarm_args(), inproc=self.inproc
        )
        return [sys.executable, "-m", "emberline", *argv, "--out", str(run_dir)]

    def cell(self, trial: Trial, run_dir: Path) -> Cell:
        """The task of one trial, keyed by its setting (the run directory's name)."""
        kwargs = {**_mission_kwargs(trial), "run_dir": str(run_dir), "timeout_s": self.timeout_s}
        if self.inproc:
            kwargs["overrides"] = [list(pair) for pair in self.knobs]
            kwargs["record"] = self.record
            return Cell(trial.setting, mission_cells.fly_inproc, kwargs)
        kwargs["extra_args"] = list(self._swarm_args())
        return Cell(trial.setting, mission_cells.fly_processes, kwargs)


def _mission_kwargs(trial: Trial) -> dict:
    return {
        "scenario": trial.scenario,
        "seed": trial.seed,
        "agents": trial.agents,
        "duration_s": trial.duration_s,
        "link": trial.link,
        "beacon_hz": trial.beacon_hz,
    }


def _result_of(outcome: CellOutcome) -> RunResult:
    """A cell's outcome as a run's result: a cell that raised is a crashed run, one whose
    worker kept dying a lost one."""
    common = {"wall_s": outcome.wall_s, "attempts": outcome.attempts, "worker": outcome.worker}
    if outcome.status == "ok" and outcome.value is not None:
        v = outcome.value
        return RunResult(v["status"], v["summary"], v["returncode"], message=v["message"], **common)
    status = "lost" if outcome.status == "lost" else "crashed"
    return RunResult(status, None, None, message=outcome.error, **common)


def _row(trial: Trial, result: RunResult, reused: bool) -> dict:
    row: dict = {
        "loss": trial.loss,
        "burst": trial.burst,
        "beacon_hz": trial.beacon_hz,
        "seed": trial.seed,
        "scenario": trial.scenario,
        "status": result.status,
        "agents": trial.agents,
        "duration_s": trial.duration_s,
        "link": trial.link,
        "returncode": "" if result.returncode is None else result.returncode,
        "wall_s": round(result.wall_s, 3),
        "reused": int(reused),
        "attempts": result.attempts,
        "worker": result.worker,
    }
    if result.summary is not None:
        for key, value in flatten_summary(result.summary).items():
            row.setdefault(key, value)
    if result.message:
        row["message"] = result.message
    return row


def run_grid(
    trials: Sequence[Trial],
    out_dir: Path,
    runner: MissionRunner,
    *,
    resume: bool = False,
    on_done: Callable[[int, int, Trial, dict], None] | None = None,
    jobs: int | None = None,
    cluster: str | None = None,
    retries: int = 2,
    execute: Callable | None = None,
) -> list[dict]:
    """Run every trial as one Dask task, one row each; a crash, timeout or lost run is a row,
    never an abort.

    Parameters
    ----------
    trials : sequence of Trial
    out_dir : Path
        Output directory; each run writes under ``out_dir/runs/<setting>`` (on the machine of
        the worker that flies it; its ``summary.json`` and ``trial.json`` are written here by
        this process whatever the worker), Dask's log goes to ``out_dir/dask.log``.
    runner : MissionRunner
        How each mission is flown (it makes the cells).
    resume : bool
        Reuse every run whose ``summary.json`` exists and whose recorded shape (``trial.json``,
        :mod:`trials.shape`) is the trial's: a run made with another duration, team, scenario,
        link, runner or version is run again. Finished runs of the same family that this grid
        does not list (a smaller grid resumed in a bigger one's directory) stay in the table.
        Without it, a stale summary is removed first so that it cannot mask a crash.
    on_done : callable (done, total, trial, row), optional
        Called after each run, in completion order (the progress bar).
    jobs, cluster, retries :
        Where the cells run and how often one is re-run after its worker died
        (:func:`trials.executor.run_cells`).
    execute : callable, optional
        Stands in for :func:`trials.executor.run_cells` (tests).

    Returns
    -------
    list of dict
        The rows in grid order (then the kept rows of earlier grids), also written to
        ``out_dir/trials.csv`` as each run arrives (so an interrupted grid leaves its finished
        rows behind).

    Raises
    ------
    GridMismatch
        Before anything runs, when ``out_dir`` holds runs of another family (another
        duration, team, scenario, runner or version): they are never mixed nor overwritten.
    """
    if execute is None:
        from trials.executor import run_cells as execute
    out_dir = Path(out_dir).resolve()  # a worker elsewhere gets a path that means the same
    shapes = _shapes(trials, runner)
    earlier = _earlier_runs(out_dir, trials, shapes)
    out_dir.mkdir(parents=True, exist_ok=True)
    rows: dict[int, dict] = {}
    kept = [_row(_trial_of(rec), _recorded_result(summ, rec), reused=True) for rec, summ in earlier]
    kept = kept if resume else []

    def finish(index: int, row: dict) -> None:
        rows[index] = row
        write_csv(out_dir / "trials.csv", [*(rows[i] for i in sorted(rows)), *kept])
        if on_done is not None:
            on_done(len(rows), len(trials), trials[index], row)

    cells, index_of = [], {}
    for index, trial in enumerate(trials):
        reused = _reused_row(trial, out_dir, shapes[index]) if resume else None
        if reused is not None:
            finish(index, reused)
            continue
        run_dir = out_dir / "runs" / trial.setting
        run_dir.mkdir(parents=True, exist_ok=True)
        (run_dir / "summary.json").unlink(missing_ok=True)
        cells.append(runner.cell(trial, run_dir))
        index_of[trial.setting] = index

    def arrived(outcome: CellOutcome) -> None:
        index = index_of[outcome.key]
        finish(index, _record(trials[index], out_dir, runner, shapes[index], outcome))

    execute(
        cells,
        jobs=jobs,
        cluster=cluster,
        retries=retries,
        on_outcome=arrived,
        progress=False,
        log_path=out_dir / "dask.log",
    )
    return [*(rows[i] for i in range(len(trials))), *kept]


def _shapes(trials: Sequence[Trial], runner: MissionRunner) -> list[dict]:
    return [run_shape(t, runner.shape()) for t in trials]


def check_out_dir(trials: Sequence[Trial], out_dir: Path, runner: MissionRunner) -> None:
    """GridMismatch when ``out_dir`` holds runs of another family than ``trials`` made by
    ``runner`` (what :func:`run_grid` refuses), so a command can say so before it starts."""
    _earlier_runs(out_dir, trials, _shapes(trials, runner))


def _earlier_runs(out_dir: Path, trials: Sequence[Trial], shapes: list[dict]):
    """The finished runs in ``out_dir`` that this grid does not list, as (record, summary);
    GridMismatch when any run there (listed or not) is of another family."""
    if not trials or not (out_dir / "runs").is_dir():
        return []
    wanted = family(shapes[0])
    listed = {t.setting for t in trials}
    out = []
    for run_dir in sorted(p for p in (out_dir / "runs").iterdir() if p.is_dir()):
        record = _read_trial_record(run_dir)
        if not record and not (run_dir / "summary.json").exists():
            continue  # an empty directory: nothing recorded
        why = difference(family(record.get("shape") or {}) if record else None, wanted)
        if why:
            raise GridMismatch(
                f"{out_dir} holds runs of another grid ({run_dir.name}: {why}); give another "
                "--out, or move that directory away: its runs are not mixed nor overwritten"
            )
        summary = None if run_dir.name in listed else mission_cells.read_summary(run_dir)
        if summary is not None:
            out.append((record, summary))
    return out


def _trial_of(record: dict) -> Trial:
    shape = record["shape"]
    return Trial(**{k: shape[k] for k in Trial.__dataclass_fields__})


def _recorded_result(summary: dict, record: dict) -> RunResult:
    return RunResult(
        "ok",
        summary,
        record.get("returncode"),
        record.get("wall_s", 0.0),
        attempts=record.get("attempts", 1),
        worker=record.get("worker", ""),
    )


def _reused_row(trial: Trial, out_dir: Path, shape: dict) -> dict | None:
    run_dir = out_dir / "runs" / trial.setting
    summary = mission_cells.read_summary(run_dir)
    if summary is None:
        return None
    record = _read_trial_record(run_dir)
    if record.get("shape") != shape:
        return None  # made another way: run it again
    return _row(trial, _recorded_result(summary, record), reused=True)


def _record(
    trial: Trial, out_dir: Path, runner: MissionRunner, shape: dict, outcome: CellOutcome
) -> dict:
    """Keep one arrived run here: its summary (when the worker's files are elsewhere) and
    ``trial.json``; its row."""
    run_dir = out_dir / "runs" / trial.setting
    run_dir.mkdir(parents=True, exist_ok=True)
    result = _result_of(outcome)
    if result.summary is not None and not (run_dir / "summary.json").exists():
        (run_dir / "summary.json").write_text(json.dumps(result.summary, indent=2))
    record = {**asdict(trial), "link": trial.link, "status": result.status, "shape": shape}
    record |= {"returncode": result.returncode, "wall_s": result.wall_s, "message": result.message}
    record |= {"attempts": result.attempts, "worker": result.worker}
    record["command"] = runner.command(trial, run_dir)
    (run_dir / "trial.json").write_text(json.dumps(record))
    return _row(trial, result, reused=False)


def _read_trial_record(run_dir: Path) -> dict:
    try:
        data = json.loads((run_dir / "trial.json").read_text())
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}
