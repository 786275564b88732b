"""Where the cells run: an in-process Dask ``LocalCluster`` or a running scheduler.

:func:`open_client` gives a connected ``distributed.Client`` (and closes whatever it started);
:func:`check_worker_versions` is the connect-time check that every worker runs the emberline
this client runs. Dask's own logging is kept off the console (WARNING and up), and goes to a
file when one is given.

Everything that imports ``dask`` does so inside a function, so that ``emberline --help`` never
pays for it.
"""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Iterator, Mapping
from importlib import metadata

__all__ = [
    "DISTRIBUTIONS",
    "ClusterError",
    "WorkerVersionMismatch",
    "check_worker_versions",
    "default_jobs",
    "installed_versions",
    "open_client",
    "version_mismatch",
    "worker_threads",
]

#: The distributions whose versions must agree between the client and every worker.
DISTRIBUTIONS: tuple[str, ...] = ("emberline", "emberline-codec")

#: Seconds to wait for a running scheduler to answer, and for its first worker to join.
CONNECT_TIMEOUT_S = 10.0
WORKER_WAIT_S = 30.0

#: Dask's loggers, kept at WARNING on the console.
_DASK_LOGGERS = ("distributed", "dask", "tornado", "bokeh")


class ClusterError(RuntimeError):
    """The cluster could not be started or reached (the message says which and why)."""


class WorkerVersionMismatch(ClusterError):
    """A worker runs another emberline or emberline-codec than this client (the message names
    the worker and both sets of versions)."""


def installed_versions() -> dict[str, str]:
    """``{distribution: version}`` for :data:`DISTRIBUTIONS` in this process (``"missing"``
    when one is not installed). Module-level, so a worker can run it."""
    out = {}
    for name in DISTRIBUTIONS:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "missing"
    return out


def version_mismatch(mine: Mapping[str, str], theirs: Mapping[str, Mapping[str, str]]) -> str:
    """The first worker whose versions differ from ``mine``, in words (empty when all agree)."""
    for address in sorted(theirs):
        versions = theirs[address]
        if dict(versions) != dict(mine):
            return (
                f"worker {address} runs {_words(versions)}; this client runs {_words(mine)}: "
                "install the same versions on every worker"
            )
    return ""


def _words(versions: Mapping[str, str]) -> str:
    return ", ".join(f"{name} {versions.get(name, 'missing')}" for name in DISTRIBUTIONS)


def check_worker_versions(client) -> None:
    """WorkerVersionMismatch when a connected worker runs other versions than this client."""
    why = version_mismatch(installed_versions(), client.run(installed_versions))
    if why:
        raise WorkerVersionMismatch(why)


def worker_threads(client) -> int:
    """Threads of the connected workers (at least 1): how many cells may run at once."""
    return max(1, sum(client.nthreads().values()))


def default_jobs() -> int:
    """Workers of the default local cluster: the cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def _quiet_console(level: int) -> None:
    """Dask's console handlers (stream handlers that are not files) at ``level``."""
    for name in _DASK_LOGGERS:
        for handler in logging.getLogger(name).handlers:
            if type(handler) is logging.StreamHandler:
                handler.setLevel(level)


@contextlib.contextmanager
def _log_file(log_path: os.PathLike | None) -> Iterator[None]:
    """Dask's log, INFO and up, to ``log_path`` for the duration (nothing without one).
    Added after the local cluster started: its ``silence_logs`` sets every stream handler's
    level, a file's included."""
    if log_path is None:
        yield
        return
    handler = logging.FileHandler(log_path)
    handler.setFormatter(logging.Formatter("%(asctime)s %(name)s %(levelname)s %(message)s"))
    handler.setLevel(logging.INFO)
    for name in _DASK_LOGGERS[:2]:
        logging.getLogger(name).addHandler(handler)
    try:
        yield
    finally:
        for name in _DASK_LOGGERS[:2]:
            logging.getLogger(name).removeHandler(handler)
        handler.close()


@contextlib.contextmanager
def open_client(
    *,
    jobs: int | None = None,
    cluster: str | None = None,
    log_path: os.PathLike | None = None,
) -> Iterator:
    """A connected ``distributed.Client``, closed (with the cluster it started) on exit.

    With ``cluster`` (``tcp://HOST:PORT``) it connects to that scheduler and waits for a worker
    to join; otherwise it starts a ``LocalCluster`` of ``jobs`` worker processes (default
    :func:`default_jobs`), one thread each, on loopback, without a dashboard. Each worker's
    versions are checked (:func:`check_worker_versions`).

    A local scheduler fails a task at its worker's first death (``allowed-failures`` 0): the
    executor counts the attempts and submits it again (``trials.executor``). A running
    scheduler keeps its own setting.
    """
    import dask
    from distributed import Client, LocalCluster

    if jobs is not None and jobs < 1:
        raise ValueError(f"jobs {jobs}: need at least one worker")
    # with a log file Dask's console shows only what is critical, else its warnings
    console_level = logging.WARNING if log_path is None else logging.CRITICAL
    _quiet_console(console_level)
    settings = {
        "distributed.scheduler.allowed-failures": 0,
        # a one-thread worker holds only the task it runs: nothing queued dies with it
        "distributed.scheduler.worker-saturation": 1.0,
        "distributed.admin.tick.limit": "60s",  # a long cell is not "an unresponsive loop"
        "distributed.worker.daemon": False,  # a cell may start processes of its own
        # Dask's default also sets MALLOC_TRIM_THRESHOLD_, which turns off glibc's adaptive
        # mmap threshold: every frame-sized array is then mmapped and unmapped, and a mission
        # costs about 1.7x the CPU. One thread per BLAS/OpenMP pool stays (one cell per core).
        "distributed.nanny.pre-spawn-environ": {
            "OMP_NUM_THREADS": 1,
            "MKL_NUM_THREADS": 1,
            "OPENBLAS_NUM_THREADS": 1,
        },
    }
    with dask.config.set(settings), contextlib.ExitStack() as stack:
        if cluster is None:
            local = stack.enter_context(
                LocalCluster(
                    n_workers=jobs or default_jobs(),
                    threads_per_worker=1,
                    processes=True,
                    host="127.0.0.1",
                    scheduler_port=0,
                    dashboard_address=None,
                    worker_dashboard_address=None,
                    # its health/metrics HTTP server on a free port, not 8787 (taken by any
                    # other cluster on the machine: a warning on the console)
                    scheduler_kwargs={"dashboard": False, "dashboard_address": ":0"},
                    silence_logs=console_level,
                )
            )
            stack.enter_context(_log_file(log_path))
            client = stack.enter_context(Client(local))
        else:
            stack.enter_context(_log_file(log_path))
            client = stack.enter_context(_connect(cluster))
        check_worker_versions(client)
        try:
            yield client
        except BaseException:
            # stopping on purpose (Ctrl-C) or on a failure already raised: the scheduler's
            # complaints about comms closing under it are not news
            _quiet_console(logging.CRITICAL + 1)
            raise


def _connect(address: str):
    from distributed import Client

    if not address.startswith(("tcp://", "tls://", "ucx://", "inproc://")):
        raise ClusterError(f"{address!r}: a scheduler address is tcp://HOST:PORT")
    try:
        client = Client(address, timeout=CONNECT_TIMEOUT_S)
    except (OSError, TimeoutError) as exc:
        raise ClusterError(
            f"no scheduler answered at {address} within {CONNECT_TIMEOUT_S:g} s ({exc})"
        ) from None
    try:
        client.wait_for_workers(1, timeout=WORKER_WAIT_S)
    except (OSError, TimeoutError):
        client.close()
        raise ClusterError(
            f"the scheduler at {address} has no worker after {WORKER_WAIT_S:g} s: "
            f"start one with `dask worker {address}`"
        ) from None
    return client
