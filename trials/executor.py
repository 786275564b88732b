"""The executor seam: every cell of a grid is one Dask task.

A :class:`Cell` is a module-level function and its JSON-able keyword arguments under a stable
key; :func:`run_cells` runs them on a local cluster or a running scheduler (``trials.cluster``)
and hands each :class:`CellOutcome` to the caller as it completes (the caller persists it
there). A cell that raises is an ``"error"`` outcome, a cell whose worker died more often than
the retries allow is ``"lost"``; neither stops the grid. Which cells still need running (resume)
is the caller's to say, since it knows its output folder: :func:`pending` keeps that one line.

Attempts are counted from the workers themselves: each start of a cell logs an event to the
scheduler under the cell's own topic before the cell runs, so an outcome says how often its
cell was run again after a worker died, whoever restarted it.
"""

from __future__ import annotations

import contextlib
import json
import os
import sys
import time
import traceback
import uuid
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from trials.cluster import (
    check_worker_versions,
    installed_versions,
    open_client,
    version_mismatch,
    worker_threads,
)

__all__ = ["STATUSES", "Cell", "CellOutcome", "pending", "run_cells"]

#: What became of a cell.
STATUSES: tuple[str, ...] = ("ok", "error", "lost")


@dataclass(frozen=True)
class Cell:
    """One task: ``fn(**kwargs)`` returns a JSON-able dict."""

    key: str  # unique, stable id of the cell (resume and the Dask key use it)
    fn: Callable[..., dict]  # a module-level (picklable) function returning a JSON-able dict
    kwargs: Mapping[str, Any] = field(default_factory=dict)  # its keyword arguments (JSON-able)


@dataclass(frozen=True)
class CellOutcome:
    """What became of one cell."""

    key: str
    status: str  # "ok" | "error" (raised; `error` is "<Type>: <message>") | "lost" (worker died)
    value: dict | None
    error: str
    attempts: int  # 1 when it ran once; >1 when Dask retried it after a worker died
    worker: str  # address of the worker it ran on (last one, for a lost cell)
    wall_s: float
    traceback: str = ""  # the worker's traceback of an "error"


def pending(cells: Sequence[Cell], finished: Collection[str]) -> list[Cell]:
    """The cells whose key is not in ``finished``, in order (what a resumed grid runs)."""
    done = set(finished)
    return [cell for cell in cells if cell.key not in done]


def _run_on_worker(
    fn: Callable[..., dict], kwargs: dict, versions: dict[str, str], topic: str, limit: int
) -> dict:
    """The task itself: note this start under the cell's ``topic`` on the scheduler, check the
    worker's versions, run the cell; it never raises (an exception is the record's error).

    The start is logged through a synchronous call before the cell runs, so that a worker
    killed a moment later has still told the scheduler; the number of starts so far is this
    attempt's. Past ``limit`` (the scheduler restarted it after more deaths than the retries
    allow), the cell is not run again: the record says it was lost.
    """
    from distributed import get_client, get_worker

    worker, client = get_worker(), get_client()
    client.log_event(topic, worker.address)
    attempt = len(client.get_events(topic))
    record = {"status": "ok", "value": None, "error": "", "traceback": "", "attempts": attempt}
    record["worker"] = worker.address
    if attempt > limit:
        return {**record, "status": "lost", "error": _lost(limit), "attempts": limit, "wall_s": 0.0}
    started = time.perf_counter()
    try:
        why = version_mismatch(versions, {worker.address: installed_versions()})
        if why:  # a worker that joined after the connect-time check
            raise RuntimeError(why)
        value = fn(**kwargs)
        if not isinstance(value, dict):
            raise TypeError(f"a cell returns a dict, {fn.__name__} returned {type(value).__name__}")
        record["value"] = json.loads(json.dumps(value))  # JSON-able, and as a reader sees it
    except Exception as exc:
        record.update(
            status="error",
            error=f"{type(exc).__name__}: {exc}",
            traceback=traceback.format_exc(limit=20),
        )
    record["wall_s"] = time.perf_counter() - started
    return record


def _lost(attempts: int) -> str:
    return f"its worker died each of the {attempts} times it ran"


def _default_progress(total: int) -> Callable[[int, int, CellOutcome], None]:
    from trials.progress import ProgressBar

    bar = ProgressBar(sys.stderr, total)

    def show(done: int, total: int, outcome: CellOutcome) -> None:
        bar.step(done, total, outcome.key, failed=outcome.status != "ok")

    show.close = bar.close  # type: ignore[attr-defined]
    return show


def run_cells(
    cells: Sequence[Cell],
    *,
    jobs: int | None = None,
    cluster: str | None = None,
    retries: int = 2,
    on_outcome: Callable[[CellOutcome], None] | None = None,
    progress: bool | Callable = True,
    log_path: os.PathLike | None = None,
    client=None,
) -> list[CellOutcome]:
    """Run every cell as one Dask task: `jobs` workers (one thread each) on an in-process
    LocalCluster, or a running scheduler at `cluster` ("tcp://HOST:8786"); default: a local cluster
    sized to the machine. Calls on_outcome as each completes (the caller persists rows there);
    a progress bar with ETA on stderr driven by completed futures. Ctrl-C cancels the futures,
    closes the cluster (no worker process left behind) and re-raises KeyboardInterrupt. Checks at
    connect that the workers run the same emberline (and emberline-codec) version, raising a named
    error that says which worker has which version.

    Parameters
    ----------
    retries : int
        Re-runs of a cell whose worker died while running it; past them the cell is ``"lost"``.
        A cell that raises is not re-run: it is an ``"error"`` outcome.
    progress : bool or callable (done, total, outcome)
        True: the default bar on stderr; a callable is called after each outcome instead.
    log_path : path, optional
        Dask's own log (INFO and up, client and local scheduler) goes there; the console then
        shows only what is critical (without it, Dask's warnings).
    client : distributed.Client, optional
        Run on this connected client instead (``jobs``, ``cluster`` and ``log_path`` unused);
        its workers' versions are checked all the same, and it stays open.

    Returns
    -------
    list of CellOutcome
        In the order of ``cells``.

    Raises
    ------
    ValueError
        Two cells share a key, or ``jobs``/``retries`` is out of range.
    trials.cluster.ClusterError
        The scheduler cannot be reached or has no worker; WorkerVersionMismatch (a subclass)
        when a worker runs other versions.
    """
    seen: set[str] = set()
    for cell in cells:
        if cell.key in seen:
            raise ValueError(f"cell key {cell.key!r} is given twice: keys must be unique")
        seen.add(cell.key)
    if retries < 0:
        raise ValueError(f"retries {retries}: must be >= 0")
    if not cells:
        return []
    outcomes: dict[str, CellOutcome] = {}
    with contextlib.ExitStack() as stack:
        if client is None:
            client = stack.enter_context(open_client(jobs=jobs, cluster=cluster, log_path=log_path))
        else:
            check_worker_versions(client)
        # the bar's clock starts once the workers are up: its ETA is the cells' own
        show = _default_progress(len(cells)) if progress is True else (progress or None)
        try:
            _submit_and_collect(client, cells, retries, outcomes, on_outcome, show)
        finally:
            close = getattr(show, "close", None)
            if close is not None:
                close()
    return [outcomes[cell.key] for cell in cells]


def _submit_and_collect(client, cells, retries, outcomes, on_outcome, show) -> None:
    """Keep as many cells in flight as the workers have threads, submitting the next as one
    completes (cells start in grid order, and a worker holds little besides the cell it runs).

    Retries are counted here and by the task, not by the scheduler: a local scheduler fails a
    task at its worker's first death (``allowed-failures`` 0) and this loop submits it again
    while the cell has started at most ``retries`` times; a cell that had not started (it was
    only queued on the dead worker) is submitted again without counting an attempt. A running
    scheduler restarts tasks by itself (its own ``allowed-failures``); the task counts its
    starts all the same and declines to run past ``retries + 1`` (:func:`_run_on_worker`).
    """
    from distributed import as_completed

    token = uuid.uuid4().hex[:8]  # this run's tasks and events, apart from any other client's
    limit = retries + 1
    futures: dict[str, Any] = {}  # cell key -> its future, while in flight
    submissions: dict[str, int] = {}
    versions = installed_versions()
    queue = list(cells)[::-1]  # popped from the end: grid order
    by_key = {cell.key: cell for cell in cells}
    by_future: dict[str, str] = {}  # dask key -> cell key
    running = as_completed()

    def topic(cell_key: str) -> str:
        return f"emberline-cell-{token}-{cell_key}"

    def submit(cell: Cell) -> None:
        n = submissions[cell.key] = submissions.get(cell.key, 0) + 1
        future = client.submit(
            _run_on_worker,
            cell.fn,
            dict(cell.kwargs),
            versions,
            topic(cell.key),
            limit,
            # one key prefix: the cells are one task group (one bar on a dashboard)
            key=topic(cell.key) + (f"-retry{n - 1}" if n > 1 else ""),
            pure=False,
        )
        futures[cell.key], by_future[future.key] = future, cell.key
        running.add(future)

    def submit_more() -> None:
        while queue and len(futures) < worker_threads(client):
            submit(queue.pop())

    try:
        submit_more()
        for future in running:
            cell_key = by_future.pop(future.key)
            del futures[cell_key]
            cell = by_key[cell_key]
            if _worker_died(future):
                started = client.get_events(topic(cell_key))
                unstarted_ok = submissions[cell_key] <= limit + _UNSTARTED_RESUBMITS
                if len(started) < limit and unstarted_ok:
                    future.release()
                    submit(cell)  # its worker died: run it again
                    continue
                worker = str(started[-1][1]) if started else ""
                outcome = CellOutcome(
                    cell_key, "lost", None, _lost(len(started)), len(started), worker, 0.0
                )
            else:
                outcome = _outcome(cell, future)
            future.release()
            outcomes[cell_key] = outcome
            if on_outcome is not None:
                on_outcome(outcome)
            if show is not None:
                show(len(outcomes), len(cells), outcome)
            submit_more()
    except BaseException:
        client.cancel(list(futures.values()), force=True)
        raise


#: Times beyond its retries a cell is submitted again after dying unstarted in a worker's queue.
_UNSTARTED_RESUBMITS = 3


def _worker_died(future) -> bool:
    if future.status != "error":
        return False
    from distributed import KilledWorker

    return isinstance(future.exception(), KilledWorker)


def _outcome(cell: Cell, future) -> CellOutcome:
    if future.status == "finished":
        r = future.result()
        return CellOutcome(
            cell.key,
            r["status"],
            r["value"],
            r["error"],
            r["attempts"],
            r["worker"],
            r["wall_s"],
            r["traceback"],
        )
    exc = future.exception()  # the task failed outside the cell (its arguments unpicklable, say)
    return CellOutcome(cell.key, "error", None, f"{type(exc).__name__}: {exc}", 1, "", 0.0)
