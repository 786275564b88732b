"""Running a grid: one run function per trial, results as rows, resume, jobs, interruption.

Sans-CLI: :func:`run_grid` takes the function that performs one run (:func:`subprocess_runner`
starts ``python -m emberline swarm ...``; tests inject a fake), so the grid, resume, crash
handling and aggregation are testable without processes.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from pathlib import Path

from trials.grid import Trial
from trials.shape import GridMismatch, difference, family, run_shape
from trials.table import flatten_summary, write_csv

__all__ = [
    "GridMismatch",
    "RunFn",
    "RunResult",
    "SubprocessRunner",
    "check_out_dir",
    "run_grid",
    "subprocess_runner",
]


@dataclass(frozen=True)
class RunResult:
    """What one run produced: ``status`` in STATUSES, the summary when there is one."""

    status: str
    summary: dict | None = None
    returncode: int | None = None
    wall_s: float = 0.0
    message: str = ""


RunFn = Callable[[Trial, Path], RunResult]


def _read_summary(run_dir: Path) -> dict | None:
    try:
        data = json.loads((run_dir / "summary.json").read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


class SubprocessRunner:
    """A run function that starts ``python -m emberline swarm ...`` for each trial.

    Each run gets its own process group so that a timed-out launcher is stopped together with
    the router and agent processes it started; :meth:`stop_all` stops every run still going
    (the grid calls it when interrupted).
    """

    def __init__(
        self,
        *,
        inproc: bool,
        timeout_s: float,
        python: str = sys.executable,
        extra_args: Sequence[str] = (),
    ) -> None:
        self.inproc, self.timeout_s, self.python = inproc, timeout_s, python
        self.extra_args = tuple(extra_args)
        self._live: set[subprocess.Popen] = set()
        self._lock = threading.Lock()

    def shape(self) -> dict:
        """How this runner makes a run, beside the trial's own parameters (``trials.shape``)."""
        return {"inproc": self.inproc, "args": list(self.extra_args)}

    def command(self, trial: Trial, run_dir: Path) -> list[str]:
        """The swarm command line of one trial (the contract of ``emberline swarm``)."""
        cmd = [self.python, "-m", "emberline", "swarm", "--agents", str(trial.agents)]
        cmd += ["--scenario", trial.scenario, "--seed", str(trial.seed)]
        cmd += ["--duration", f"{trial.duration_s:g}", "--link", trial.link]
        cmd += ["--beacon-hz", f"{trial.beacon_hz:g}", *self.extra_args]
        return [*cmd, *(["--inproc"] if self.inproc else []), "--out", str(run_dir)]

    def __call__(self, trial: Trial, run_dir: Path) -> RunResult:
        start = time.monotonic()
        with open(run_dir / "run.log", "wb") as log:
            proc = subprocess.Popen(
                self.command(trial, run_dir),
                stdout=log,
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )
            with self._lock:
                self._live.add(proc)
            try:
                returncode = proc.wait(timeout=self.timeout_s)
            except subprocess.TimeoutExpired:
                _stop_group(proc)
                wall_s = time.monotonic() - start
                message = f"no result after {self.timeout_s:g} s"
                return RunResult("timeout", None, None, wall_s, message)
            except BaseException:
                _stop_group(proc)  # Ctrl-C: leave no run behind
                raise
            finally:
                with self._lock:
                    self._live.discard(proc)
        wall_s = time.monotonic() - start
        summary = _read_summary(run_dir)
        if summary is None:
            return RunResult("crashed", None, returncode, wall_s, _log_tail(run_dir / "run.log"))
        return RunResult("ok", summary, returncode, wall_s)

    def stop_all(self) -> None:
        """Stop every run still going (SIGINT to its group, then SIGKILL)."""
        with self._lock:
            live = list(self._live)
        for proc in live:
            _stop_group(proc)


def subprocess_runner(
    *, inproc: bool, timeout_s: float, python: str = sys.executable, extra_args: Sequence[str] = ()
) -> SubprocessRunner:
    """The default run function: a :class:`SubprocessRunner`."""
    return SubprocessRunner(
        inproc=inproc, timeout_s=timeout_s, python=python, extra_args=extra_args
    )


def _stop_group(proc: subprocess.Popen) -> None:
    for sig, wait_s in ((signal.SIGINT, 5.0), (signal.SIGKILL, 5.0)):
        if proc.poll() is not None:
            return
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(timeout=wait_s)
        except subprocess.TimeoutExpired:
            continue


def _log_tail(path: Path, lines: int = 3) -> str:
    try:
        text = path.read_text(errors="replace").strip().splitlines()
    except OSError:
        return ""
    return " | ".join(text[-lines:])[:300]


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
    run_fn: RunFn,
    *,
    resume: bool = False,
    on_done: Callable[[int, int, Trial, dict], None] | None = None,
    jobs: int = 1,
) -> list[dict]:
    """Run every trial, one row each; a crash or timeout is a row, never an abort.

    Parameters
    ----------
    trials : sequence of Trial
    out_dir : Path
        Output directory; each run writes under ``out_dir/runs/<setting>``.
    run_fn : callable (Trial, run_dir) -> RunResult
        With a ``stop_all()`` method, it is called when the grid is interrupted.
    resume : bool
        Reuse every run whose ``summary.json`` exists and whose recorded shape (``trial.json``,
        :mod:`trials.shape`) is the trial's: a run made with another duration, team, scenario,
        link, runner or version is run again. Finished runs of the same family that this grid
        does not list (a smaller grid resumed in a bigger one's directory) stay in the table.
        Without it, a stale summary is removed first so that it cannot mask a crash.
    on_done : callable (done, total, trial, row), optional
        Called after each run, in completion order (the progress bar).
    jobs : int
        Runs at once (threads waiting on run_fn); 1 runs them one after the other, in order.

    Returns
    -------
    list of dict
        The rows in grid order (then the kept rows of earlier grids), also written to
        ``out_dir/trials.csv`` after every run (so an interrupted grid leaves its finished
        rows behind).

    Raises
    ------
    GridMismatch
        Before anything runs, when ``out_dir`` holds runs of another family (another
        duration, team, scenario, runner or version): they are never mixed nor overwritten.
    """
    shapes = _shapes(trials, run_fn)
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

    todo = []
    for index, trial in enumerate(trials):
        reused = _reused_row(trial, out_dir, shapes[index]) if resume else None
        if reused is None:
            todo.append(index)
        else:
            finish(index, reused)
    if jobs <= 1:
        for index in todo:
            finish(index, _execute(trials[index], out_dir, run_fn, shapes[index]))
    else:
        pool = ThreadPoolExecutor(max_workers=jobs, thread_name_prefix="trial")
        futures = {pool.submit(_execute, trials[i], out_dir, run_fn, shapes[i]): i for i in todo}
        try:
            for future in as_completed(futures):
                finish(futures[future], future.result())
        except BaseException:
            for future in futures:
                future.cancel()
            stop_all = getattr(run_fn, "stop_all", None)
            if stop_all is not None:
                stop_all()
            raise
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
    return [*(rows[i] for i in range(len(trials))), *kept]


def _shapes(trials: Sequence[Trial], run_fn: RunFn) -> list[dict]:
    runner_shape = getattr(run_fn, "shape", dict)()
    return [run_shape(t, runner_shape) for t in trials]


def check_out_dir(trials: Sequence[Trial], out_dir: Path, run_fn: RunFn) -> None:
    """GridMismatch when ``out_dir`` holds runs of another family than ``trials`` made by
    ``run_fn`` (what :func:`run_grid` refuses), so a command can say so before it starts."""
    _earlier_runs(out_dir, trials, _shapes(trials, run_fn))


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
        summary = None if run_dir.name in listed else _read_summary(run_dir)
        if summary is not None:
            out.append((record, summary))
    return out


def _trial_of(record: dict) -> Trial:
    shape = record["shape"]
    return Trial(**{k: shape[k] for k in Trial.__dataclass_fields__})


def _recorded_result(summary: dict, record: dict) -> RunResult:
    return RunResult("ok", summary, record.get("returncode"), record.get("wall_s", 0.0))


def _reused_row(trial: Trial, out_dir: Path, shape: dict) -> dict | None:
    run_dir = out_dir / "runs" / trial.setting
    summary = _read_summary(run_dir)
    if summary is None:
        return None
    record = _read_trial_record(run_dir)
    if record.get("shape") != shape:
        return None  # made another way: run it again
    return _row(trial, _recorded_result(summary, record), reused=True)


def _execute(trial: Trial, out_dir: Path, run_fn: RunFn, shape: dict) -> dict:
    run_dir = out_dir / "runs" / trial.setting
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "summary.json").unlink(missing_ok=True)
    try:
        result = run_fn(trial, run_dir)
    except Exception as exc:  # a broken runner is a crashed row, not a lost grid
        result = RunResult("crashed", None, None, 0.0, f"{type(exc).__name__}: {exc}")
    record = {**asdict(trial), "link": trial.link, "status": result.status, "shape": shape}
    record |= {"returncode": result.returncode, "wall_s": result.wall_s, "message": result.message}
    if hasattr(run_fn, "command"):
        record["command"] = run_fn.command(trial, run_dir)
    (run_dir / "trial.json").write_text(json.dumps(record))
    return _row(trial, result, reused=False)


def _read_trial_record(run_dir: Path) -> dict:
    try:
        data = json.loads((run_dir / "trial.json").read_text())
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}
