"""The grid's cell functions: one mission each, run on a Dask worker (``trials.executor``).

:func:`fly_inproc` flies the mission in the worker's own process on simulated time (what
``emberline swarm --inproc`` runs, through ``swarm.inproc.run_mission``); :func:`fly_processes`
starts ``emberline swarm`` from the worker, which starts its router and agent processes. Both
write the mission's files into ``run_dir`` on the worker's machine and return the summary, so
the client keeps its table when the worker ran elsewhere.

Both take only JSON-able keyword arguments and return a JSON-able dict ``{"status", "summary",
"returncode", "message"}`` with ``status`` in ``ok``, ``crashed`` (no summary came out) and
``timeout`` (no result within ``timeout_s``). A mission's result is a function of these
arguments alone: the same cell gives the same summary on any worker.
"""

from __future__ import annotations

import contextlib
import ctypes
import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path

__all__ = ["fly_inproc", "fly_processes", "read_summary", "swarm_argv"]

#: The Linux prctl option that sends a signal to a child when its parent thread ends.
_PR_SET_PDEATHSIG = 1

#: What a Dask nanny sets in its workers by default; it turns off glibc's adaptive mmap
#: threshold, and a mission then costs about 1.7x the CPU (frame-sized arrays mmapped and
#: unmapped each time).
_TRIM_VAR = "MALLOC_TRIM_THRESHOLD_"
#: glibc mallopt parameters, and the values that keep frame-sized arrays on the heap
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3
_MMAP_THRESHOLD_B, _TRIM_THRESHOLD_B = 64 << 20, 128 << 20


class _WallClockLimit(Exception):
    """Raised from the mission's progress callback when the cell ran out of wall time."""


def read_summary(run_dir: Path) -> dict | None:
    """A run directory's ``summary.json`` as a dict, or None (missing or unreadable)."""
    try:
        data = json.loads((run_dir / "summary.json").read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def _fresh_run_dir(run_dir: str) -> Path:
    """The run's directory on this machine, made, without a summary of an earlier run."""
    out = Path(run_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.json").unlink(missing_ok=True)
    return out


def _heap_for_frames() -> None:
    """In a worker started with Dask's default ``MALLOC_TRIM_THRESHOLD_`` (a ``dask worker``
    of someone else's cluster), raise glibc's mmap and trim thresholds so that frame-sized
    arrays come from the heap again; nothing elsewhere."""
    if _TRIM_VAR not in os.environ or not sys.platform.startswith("linux"):
        return
    with contextlib.suppress(OSError, AttributeError):
        libc = ctypes.CDLL(None)
        libc.mallopt(_M_MMAP_THRESHOLD, _MMAP_THRESHOLD_B)
        libc.mallopt(_M_TRIM_THRESHOLD, _TRIM_THRESHOLD_B)


def fly_inproc(
    *,
    run_dir: str,
    scenario: str,
    seed: int,
    agents: int,
    duration_s: float,
    link: str,
    beacon_hz: float,
    overrides: Sequence[Sequence] = (),
    timeout_s: float,
    record: bool = True,
) -> dict:
    """One in-process mission on simulated time, in this worker's process (``record``: its
    ``mission.mcap`` too)."""
    from swarm.inproc import MissionConfig, run_mission

    _heap_for_frames()
    out = _fresh_run_dir(run_dir)
    config = MissionConfig(
        n_agents=int(agents),
        scenario=scenario,
        seed=int(seed),
        duration_s=float(duration_s),
        link_spec=None if link == "none" else link,
        beacon_hz=float(beacon_hz),
        scenario_overrides=tuple((str(name), value) for name, value in overrides),
        out_dir=str(out),
        record=bool(record),
    )
    deadline = time.monotonic() + timeout_s

    def watchdog(_status: dict) -> None:
        if time.monotonic() > deadline:
            raise _WallClockLimit

    try:
        summary = run_mission(config, progress=watchdog)
    except _WallClockLimit:
        return _result("timeout", None, None, f"no result after {timeout_s:g} s")
    return _result("ok", json.loads(json.dumps(summary)), 0, "")


def swarm_argv(
    *,
    scenario: str,
    seed: int,
    agents: int,
    duration_s: float,
    link: str,
    beacon_hz: float,
    extra_args: Sequence[str] = (),
    inproc: bool = False,
) -> list[str]:
    """The ``emberline swarm`` arguments of one mission (the contract of that command)."""
    argv = ["swarm", "--agents", str(agents), "--scenario", scenario, "--seed", str(seed)]
    argv += ["--duration", f"{duration_s:g}", "--link", link, "--beacon-hz", f"{beacon_hz:g}"]
    return [*argv, *extra_args, *(["--inproc"] if inproc else [])]


def fly_processes(
    *,
    run_dir: str,
    scenario: str,
    seed: int,
    agents: int,
    duration_s: float,
    link: str,
    beacon_hz: float,
    extra_args: Sequence[str] = (),
    timeout_s: float,
    python: str | None = None,
) -> dict:
    """One mission of real agent processes over Zenoh: ``emberline swarm`` started from this
    worker (with ``python``, default this worker's interpreter), its output in
    ``run_dir/run.log``.

    The swarm leads its own process group (a timed-out mission is stopped with its router and
    agents) and dies with the worker thread that started it (``PR_SET_PDEATHSIG``; its own
    children die with it), so a worker that is closed or killed leaves no mission behind.
    """
    out = _fresh_run_dir(run_dir)
    argv = swarm_argv(
        scenario=scenario,
        seed=seed,
        agents=agents,
        duration_s=duration_s,
        link=link,
        beacon_hz=beacon_hz,
        extra_args=extra_args,
    )
    cmd = [python or sys.executable, "-c", _DIE_WITH_PARENT, *argv, "--out", str(out)]
    with open(out / "run.log", "wb") as log:
        env = {k: v for k, v in os.environ.items() if k != _TRIM_VAR}  # see _TRIM_VAR
        proc = subprocess.Popen(
            cmd, stdout=log, stderr=subprocess.STDOUT, start_new_session=True, env=env
        )
        try:
            returncode = proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            _stop_group(proc)
            return _result("timeout", None, None, f"no result after {timeout_s:g} s")
        except BaseException:
            _stop_group(proc)
            raise
    summary = read_summary(out)
    if summary is None:
        return _result("crashed", None, returncode, _log_tail(out / "run.log"))
    return _result("ok", summary, returncode, "")


#: ``python -c`` prologue: die with the worker thread (Linux), then become ``emberline ARGV``.
_DIE_WITH_PARENT = (
    "import ctypes, os, signal, sys\n"
    "if sys.platform.startswith('linux'):\n"
    f"    ctypes.CDLL(None, use_errno=True).prctl({_PR_SET_PDEATHSIG}, signal.SIGTERM)\n"
    "    if os.getppid() == 1: sys.exit(143)\n"
    "os.execv(sys.executable, [sys.executable, '-m', 'emberline', *sys.argv[1:]])\n"
)


def _result(status: str, summary: dict | None, returncode: int | None, message: str) -> dict:
    return {"status": status, "summary": summary, "returncode": returncode, "message": message}


def _stop_group(proc: subprocess.Popen) -> None:
    """SIGINT to the mission's process group (it writes what it recorded), then SIGKILL."""
    for sig, wait_s in ((signal.SIGINT, 5.0), (signal.SIGKILL, 5.0)):
        if proc.poll() is not None:
            return
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        with contextlib.suppress(subprocess.TimeoutExpired):
            proc.wait(timeout=wait_s)


def _log_tail(path: Path, lines: int = 3) -> str:
    try:
        text = path.read_text(errors="replace").strip().splitlines()
    except OSError:
        return ""
    return " | ".join(text[-lines:])[:300]
