"""The loss trials: a grid of swarm runs over loss × burst × beacon rate × seed, and its tables.

Sans-CLI: :func:`run_grid` takes the function that performs one run (:func:`subprocess_runner`
starts ``python -m agents.cli swarm ...``; tests inject a fake), so the grid, resume, crash
handling and aggregation are testable without processes. ``agents.cli_trials`` adds the command
line, the progress bar and the plots; ``agents.trial_stats`` the statistics over seeds (mean ±
Student-t CI, aggregation per setting, goal checks), re-exported here.

Layout of an output directory::

    DIR/runs/<setting>/summary.json   one run (written by ``emberline swarm``)
    DIR/runs/<setting>/trial.json     how the grid saw that run (status, exit code, wall time)
    DIR/runs/<setting>/run.log        the run's stdout and stderr
    DIR/trials.csv                    one row per run
    DIR/trials.md                     mean ± 95 % CI per setting (Student t), and the goals
"""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from pathlib import Path

# The statistics over seeds live in agents.trial_stats; importers of agents.trials keep them.
from agents.trial_stats import (
    RUN_COLUMNS,
    SETTING_COLUMNS,
    SettingStats,
    aggregate,
    goal_checks,
    mean_ci,
    t_quantile,
)

__all__ = [
    "KEY_METRICS",
    "RunResult",
    "SettingStats",
    "SubprocessRunner",
    "Trial",
    "TrialGrid",
    "aggregate",
    "flatten_summary",
    "goal_checks",
    "link_spec_for",
    "mean_ci",
    "read_csv",
    "run_grid",
    "subprocess_runner",
    "t_quantile",
    "write_csv",
]

#: Figures tabulated and plotted (when the summaries carry them), in display order.
KEY_METRICS: tuple[str, ...] = (
    "formation_rms_m",
    "min_separation_m",
    "perimeter_iou",
    "guidance_age_ms_p95",
    "path_length_norm",
    "handovers",
)
STATUSES: tuple[str, ...] = ("ok", "crashed", "timeout")


def link_spec_for(loss: float, burst: float) -> str:
    """The netem spec of one grid point: none at 0 loss, Bernoulli for burst <= 1, else GE."""
    if loss <= 0.0:
        return "none"
    if burst <= 1.0:
        return f"loss={loss:g}"
    return f"ge:loss={loss:g},burst={burst:g}"


@dataclass(frozen=True)
class Trial:
    """One swarm run of the grid."""

    loss: float
    burst: float
    beacon_hz: float
    seed: int
    scenario: str
    agents: int
    duration_s: float

    @property
    def link(self) -> str:
        return link_spec_for(self.loss, self.burst)

    @property
    def setting(self) -> str:
        """Directory name of the run: every grid coordinate, filesystem-safe."""
        return (
            f"{self.scenario}_loss{self.loss:.3f}_burst{self.burst:g}_beacon{self.beacon_hz:g}hz"
            f"_seed{self.seed}"
        )


@dataclass(frozen=True)
class TrialGrid:
    """The grid's axes and the run parameters shared by every trial."""

    losses: tuple[float, ...] = (0.0, 0.05, 0.1, 0.15, 0.2)
    bursts: tuple[float, ...] = (1.0, 3.0)
    beacon_hz: tuple[float, ...] = (2.0, 5.0, 10.0)
    seeds: int = 3
    scenario: str = "wind-driven"
    agents: int = 4
    duration_s: float = 30.0

    def __post_init__(self) -> None:
        for loss in self.losses:
            if not 0.0 <= loss < 1.0:
                raise ValueError(f"--loss {loss:g}: a loss must be in [0, 1)")
        for burst in self.bursts:
            if not burst >= 1.0:
                raise ValueError(f"--burst {burst:g}: a mean burst length must be >= 1")
        from agents.runtime import BEACON_HZ_MAX

        for rate in self.beacon_hz:
            if not 0.0 < rate <= BEACON_HZ_MAX:
                raise ValueError(
                    f"--beacon-hz {rate:g}: a beacon rate must be in (0, {BEACON_HZ_MAX:g}] Hz"
                )
        if self.seeds < 1:
            raise ValueError(f"--seeds {self.seeds}: need at least one seed")
        if self.agents < 2:
            raise ValueError(f"--agents {self.agents}: a swarm needs at least 2 agents")
        if not self.duration_s > 0.0:
            raise ValueError(f"--duration {self.duration_s:g}: must be > 0 seconds")

    def trials(self) -> list[Trial]:
        """Every run, in grid order. At 0 % loss the burst length is moot: it is run once (burst
        1) and shared by every burst's curve."""
        out: list[Trial] = []
        for loss in self.losses:
            bursts = (1.0,) if loss == 0.0 else self.bursts
            for burst in dict.fromkeys(bursts):
                for rate in self.beacon_hz:
                    for seed in range(self.seeds):
                        args = (loss, burst, rate, seed, self.scenario, self.agents)
                        out.append(Trial(*args, self.duration_s))
        return out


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
    """A run function that starts ``python -m agents.cli swarm ...`` for each trial.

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

    def command(self, trial: Trial, run_dir: Path) -> list[str]:
        """The swarm command line of one trial (the contract of ``emberline swarm``)."""
        cmd = [self.python, "-m", "agents.cli", "swarm", "--agents", str(trial.agents)]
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


def flatten_summary(summary: dict) -> dict[str, float | int | str]:
    """The scalar figures of a ``summary.json``, under the same names.

    Nested dicts are flattened with ``_`` (``guidance_latency_ms.p95`` becomes
    ``guidance_latency_ms_p95``), lists become their length (``handovers`` → the number of
    handovers); the ``agents`` list and other non-scalar leaves are left out.
    """
    flat: dict[str, float | int | str] = {}

    def walk(prefix: str, value: object) -> None:
        if isinstance(value, bool):
            flat[prefix] = int(value)
        elif isinstance(value, int | float | str):
            flat[prefix] = value
        elif isinstance(value, dict):
            for key, sub in value.items():
                walk(f"{prefix}_{key}" if prefix else str(key), sub)
        elif isinstance(value, list) and prefix and prefix != "agents":
            flat[prefix] = len(value)

    walk("", summary)
    return flat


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
        Reuse every run whose ``summary.json`` exists (a finished run) instead of redoing it.
        Without it, a stale summary is removed first so that it cannot mask a crash.
    on_done : callable (done, total, trial, row), optional
        Called after each run, in completion order (the progress bar).
    jobs : int
        Runs at once (threads waiting on run_fn); 1 runs them one after the other, in order.

    Returns
    -------
    list of dict
        The rows in grid order, also written to ``out_dir/trials.csv`` after every run (so an
        interrupted grid leaves its finished rows behind).
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    rows: dict[int, dict] = {}

    def finish(index: int, row: dict) -> None:
        rows[index] = row
        write_csv(out_dir / "trials.csv", [rows[i] for i in sorted(rows)])
        if on_done is not None:
            on_done(len(rows), len(trials), trials[index], row)

    todo = []
    for index, trial in enumerate(trials):
        reused = _reused_row(trial, out_dir) if resume else None
        if reused is None:
            todo.append(index)
        else:
            finish(index, reused)
    if jobs <= 1:
        for index in todo:
            finish(index, _execute(trials[index], out_dir, run_fn))
    else:
        pool = ThreadPoolExecutor(max_workers=jobs, thread_name_prefix="trial")
        futures = {pool.submit(_execute, trials[i], out_dir, run_fn): i for i in todo}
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
    return [rows[i] for i in range(len(trials))]


def _reused_row(trial: Trial, out_dir: Path) -> dict | None:
    run_dir = out_dir / "runs" / trial.setting
    summary = _read_summary(run_dir)
    if summary is None:
        return None
    previous = _read_trial_record(run_dir)
    result = RunResult("ok", summary, previous.get("returncode"), previous.get("wall_s", 0.0))
    return _row(trial, result, reused=True)


def _execute(trial: Trial, out_dir: Path, run_fn: RunFn) -> dict:
    run_dir = out_dir / "runs" / trial.setting
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "summary.json").unlink(missing_ok=True)
    try:
        result = run_fn(trial, run_dir)
    except Exception as exc:  # a broken runner is a crashed row, not a lost grid
        result = RunResult("crashed", None, None, 0.0, f"{type(exc).__name__}: {exc}")
    record = {**asdict(trial), "link": trial.link, "status": result.status}
    record |= {"returncode": result.returncode, "wall_s": result.wall_s, "message": result.message}
    (run_dir / "trial.json").write_text(json.dumps(record))
    return _row(trial, result, reused=False)


def _read_trial_record(run_dir: Path) -> dict:
    try:
        data = json.loads((run_dir / "trial.json").read_text())
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def _columns(rows: Iterable[dict]) -> list[str]:
    seen: dict[str, None] = {}
    for row in rows:
        seen.update(dict.fromkeys(row))
    head = [*SETTING_COLUMNS, *(k for k in KEY_METRICS if k in seen)]
    rest = sorted(k for k in seen if k not in head and k not in RUN_COLUMNS and k != "message")
    tail = [k for k in (*RUN_COLUMNS, "message") if k in seen]
    return [*head, *rest, *tail]


def write_csv(path: Path, rows: Sequence[dict]) -> None:
    """One row per run; columns: the setting, the status, then every figure seen in any row."""
    columns = _columns(rows)
    tmp = path.with_suffix(".csv.tmp")
    with open(tmp, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=columns, restval="", extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
    tmp.replace(path)  # a reader never sees a half-written table


def read_csv(path: Path) -> list[dict]:
    """Rows of a ``trials.csv``, numbers parsed back (empty cells dropped)."""
    rows = []
    with open(path, newline="") as fh:
        for raw in csv.DictReader(fh):
            row: dict = {}
            for key, text in raw.items():
                if text == "" or text is None:
                    continue
                try:
                    row[key] = float(text) if key not in ("scenario", "status", "link") else text
                except ValueError:
                    row[key] = text
            rows.append(row)
    return rows
