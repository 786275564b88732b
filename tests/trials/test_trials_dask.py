"""The trial grid on real Dask clusters: the same tiny in-process grid with ``--jobs 1``, with
``--jobs 2`` (a LocalCluster of 2 worker processes) and with ``--cluster`` on a scheduler and two
workers started as separate OS processes (the ``dask`` command line, on loopback) gives the same
CSV but for the where-and-when columns; a worker killed mid-cell, a cell that raises and a cell
whose worker always dies; a version mismatch at connect; Ctrl-C on a real ``emberline trials``
of Zenoh missions leaves no process behind."""

from __future__ import annotations

import contextlib
import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from trials import MissionRunner, Trial, read_csv, run_grid
from trials.cluster import version_mismatch
from trials.executor import Cell, pending, run_cells
from trials.stats import where_and_when

ROOT = Path(__file__).resolve().parents[2]
DASK = str(Path(sys.executable).parent / "dask")

#: 3 short in-process missions: one worker flies them in turn, two share them unevenly
GRID = "trials --loss 0,0.1,0.2 --burst 1 --beacon-hz 5 --seeds 1 --duration 2 --agents 2 --inproc"


def _trials_cmd(out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "emberline", *GRID.split(), "--out", str(out), *extra]


def _trials(out: Path, *extra: str, timeout_s: float = 300) -> subprocess.CompletedProcess:
    cmd = _trials_cmd(out, *extra)
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s, cwd=ROOT)


def _wait_for(condition, timeout_s: float, what: str):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.1)
    raise AssertionError(f"no {what} within {timeout_s:g} s")


def _stop(procs: list[subprocess.Popen]) -> None:
    for proc in reversed(procs):
        for sig in (signal.SIGTERM, signal.SIGKILL):
            if proc.poll() is not None:
                break
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, sig)
            with contextlib.suppress(subprocess.TimeoutExpired):
                proc.wait(timeout=10)


class Cluster:
    """A ``dask scheduler`` and ``dask worker`` processes on loopback, each its own group."""

    def __init__(self, root: Path) -> None:
        self.root, self.procs = root, []
        self.env = {**os.environ, "PYTHONPATH": str(ROOT)}  # the test's cells import from here
        scheduler_file = root / "scheduler.json"
        self._start(
            "scheduler",
            [DASK, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard"],
            ["--scheduler-file", str(scheduler_file)],
        )
        _wait_for(scheduler_file.exists, 60, "scheduler file")
        self.address = _wait_for(
            lambda: json.loads(scheduler_file.read_text() or "{}").get("address"), 30, "address"
        )

    def _start(self, name: str, cmd: list[str], extra: list[str] = ()) -> subprocess.Popen:
        log = open(self.root / f"{name}.log", "wb")  # noqa: SIM115 (closed with the process)
        proc = subprocess.Popen(
            [*cmd, *extra],
            stdout=log,
            stderr=subprocess.STDOUT,
            env=self.env,
            cwd=self.root,
            start_new_session=True,  # stopped with its worker processes (_stop)
        )
        log.close()
        self.procs.append(proc)
        return proc

    def add_worker(self, name: str, *extra: str) -> subprocess.Popen:
        cmd = [DASK, "worker", self.address, "--nthreads", "1", "--host", "127.0.0.1"]
        return self._start(name, [*cmd, "--no-dashboard", "--name", name, *extra])

    def workers(self) -> dict[str, str]:
        """Worker address -> name, as the scheduler sees them."""
        from distributed import Client

        with Client(self.address, timeout=10) as client:
            info = client.scheduler_info(n_workers=-1)["workers"]
        return {address: str(w.get("name")) for address, w in info.items()}

    def close(self) -> None:
        _stop(self.procs)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    c = Cluster(tmp_path_factory.mktemp("cluster"))
    try:
        c.add_worker("w0")
        c.add_worker("w1")
        _wait_for(lambda: len(c.workers()) == 2, 90, "two workers")
        yield c
    finally:
        c.close()


def _table(path: Path) -> tuple[list[str], list[dict]]:
    with open(path, newline="") as fh:
        reader = csv.DictReader(fh)
        return list(reader.fieldnames), list(reader)


def _what(path: Path) -> tuple[list[str], list[list[str]]]:
    """The CSV's header and its cells without the where-and-when columns, as text."""
    header, rows = _table(path)
    kept = [c for c in header if not where_and_when(c)]
    return header, [[row[c] for c in kept] for row in rows]


@pytest.mark.slow
def test_the_same_grid_gives_the_same_csv_on_one_two_or_a_cluster_of_workers(cluster, tmp_path):
    runs = {
        "jobs1": ["--jobs", "1"],
        "jobs2": ["--jobs", "2", "--no-record"],  # a recording changes no figure
        "cluster": ["--cluster", cluster.address],
    }
    # all three at once: each spends much of its time starting workers and importing
    procs = {
        name: subprocess.Popen(
            _trials_cmd(tmp_path / name, *extra),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            cwd=ROOT,
        )
        for name, extra in runs.items()
    }
    try:
        for name, proc in procs.items():
            _, err = proc.communicate(timeout=300)
            assert proc.returncode == 0, (name, err[-2000:])
            assert "Traceback" not in err and "distributed." not in err, err
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                proc.kill()
                proc.wait(timeout=10)
    header, first = _what(tmp_path / "jobs1" / "trials.csv")
    assert len(first) == 3 and "perimeter_iou" in header and "loop_ms_p50" in header
    for name in ("jobs2", "cluster"):
        assert _what(tmp_path / name / "trials.csv") == (header, first), name
    recorded = {name: sorted((tmp_path / name).glob("runs/*/mission.mcap")) for name in runs}
    assert len(recorded["jobs1"]) == 3 and recorded["jobs2"] == [], recorded
    # where they ran: one local worker, two, and the cluster's own workers
    workers = {
        name: {r["worker"] for r in _table(tmp_path / name / "trials.csv")[1]} for name in runs
    }
    assert len(workers["jobs1"]) == 1
    assert workers["cluster"] <= set(cluster.workers())
    assert {r["status"] for r in read_csv(tmp_path / "cluster" / "trials.csv")} == {"ok"}
    assert (tmp_path / "cluster" / "trials.md").exists()
    # resumed, every run is reused wherever it ran: no cluster is even started
    again = _trials(tmp_path / "cluster", "--resume", "--jobs", "2")
    assert again.returncode == 0, again.stderr[-2000:]
    assert [r["reused"] for r in read_csv(tmp_path / "cluster" / "trials.csv")] == [1.0] * 3
    assert _what(tmp_path / "cluster" / "trials.csv")[1] == first


# -- faults ------------------------------------------------------------------------------------


def die_once_then_answer(*, marker: str, value: int, deaths: int = 1) -> dict:
    """A cell that kills its own worker process mid-cell ``deaths`` times, then answers."""
    path = Path(marker)
    died = int(path.read_text()) if path.exists() else 0
    time.sleep(0.3)  # mid-cell: the worker has told the scheduler it started
    if died < deaths:
        path.write_text(str(died + 1))
        os.kill(os.getpid(), signal.SIGKILL)
    return {"value": value, "died": died}


def raise_value_error(**_kwargs) -> dict:
    raise ValueError("the cell's own fault")


def _fault_cells(tmp_path: Path) -> list[Cell]:
    def dying(name: str, value: int, deaths: int) -> dict:
        return {"marker": str(tmp_path / name), "value": value, "deaths": deaths}

    return [
        Cell("once", die_once_then_answer, dying("once", 1, 1)),
        Cell("raises", raise_value_error, {}),
        Cell("always", die_once_then_answer, dying("always", 2, 9)),
        Cell("fine", die_once_then_answer, dying("fine", 3, 0)),
    ]


def _check_faults(outcomes, retries: int) -> None:
    by_key = {o.key: o for o in outcomes}
    assert [o.key for o in outcomes] == ["once", "raises", "always", "fine"]
    once = by_key["once"]
    assert (once.status, once.value, once.attempts) == ("ok", {"value": 1, "died": 1}, 2)
    raised = by_key["raises"]
    assert (raised.status, raised.attempts) == ("error", 1)
    assert raised.error == "ValueError: the cell's own fault" and "raise_value_error" in (
        raised.traceback
    )
    always = by_key["always"]
    assert always.status == "lost" and always.attempts == retries + 1 and always.value is None
    assert (by_key["fine"].status, by_key["fine"].attempts) == ("ok", 1)


class FaultyRunner(MissionRunner):
    """Seed 0's worker is killed mid-run once, seed 1's mission raises, seed 2's worker dies
    every time, seed 3 flies."""

    def cell(self, trial, run_dir):
        root = run_dir.parent.parent
        if trial.seed == 1:
            return Cell(trial.setting, raise_value_error, {})
        deaths = {0: 1, 2: 9}.get(trial.seed, 0)
        kwargs = {"marker": str(root / f"died-{trial.seed}"), "seed": trial.seed, "deaths": deaths}
        return Cell(trial.setting, fake_mission_dying, kwargs)


def fake_mission_dying(*, marker: str, seed: int, deaths: int) -> dict:
    """A mission cell whose worker is killed mid-run ``deaths`` times."""
    die_once_then_answer(marker=marker, value=seed, deaths=deaths)
    summary = {"formation_rms_m": 1.0 + seed}
    return {"status": "ok", "summary": summary, "returncode": 0, "message": ""}


@pytest.mark.slow
def test_a_local_cluster_retries_a_killed_worker_s_run_and_the_row_says_so(tmp_path):
    trials = [Trial(0.0, 1.0, 5.0, seed, "calm", 2, 3.0) for seed in range(4)]
    rows = run_grid(trials, tmp_path, FaultyRunner(inproc=True, timeout_s=60), jobs=2, retries=1)
    assert [(r["status"], r["attempts"]) for r in rows] == [
        ("ok", 2),  # killed mid-run, run again
        ("crashed", 1),  # raised: its own row, not retried
        ("lost", 2),  # its worker died both times it ran
        ("ok", 1),
    ]
    assert rows[1]["message"] == "ValueError: the cell's own fault"
    assert rows[0]["formation_rms_m"] == 1.0 and "formation_rms_m" not in rows[2]
    table = read_csv(tmp_path / "trials.csv")
    assert [r["attempts"] for r in table] == [2.0, 1.0, 2.0, 1.0]
    record = json.loads((tmp_path / "runs" / trials[0].setting / "trial.json").read_text())
    assert (record["attempts"], record["status"]) == (2, "ok")
    # Dask's word on the deaths went to its log file, not to the console
    assert "died" in (tmp_path / "dask.log").read_text()


@pytest.mark.slow
def test_a_running_scheduler_s_own_restarts_are_counted_and_cut_off(cluster, tmp_path):
    # `dask scheduler` restarts a task 3 times by itself: the executor still says how often a
    # cell started and stops it after its own retries
    outcomes = run_cells(_fault_cells(tmp_path), cluster=cluster.address, retries=1, progress=False)
    _check_faults(outcomes, retries=1)
    _wait_for(lambda: len(cluster.workers()) == 2, 60, "the killed workers back")


def test_cell_keys_must_be_unique_and_pending_keeps_grid_order():
    cells = [Cell(k, raise_value_error, {}) for k in ("a", "b", "c")]
    with pytest.raises(ValueError, match="cell key 'a' is given twice"):
        run_cells([*cells, cells[0]], jobs=1)
    assert [c.key for c in pending(cells, {"b"})] == ["a", "c"]
    assert run_cells([], jobs=1) == []  # nothing to run starts no cluster


def test_a_version_mismatch_names_the_worker_and_both_versions():
    mine = {"emberline": "0.1.0", "emberline-codec": "2.0.0"}
    theirs = {"tcp://10.0.0.7:4000": {"emberline": "0.1.0", "emberline-codec": "1.9.0"}}
    assert version_mismatch(mine, {"tcp://a:1": dict(mine)}) == ""
    assert version_mismatch(mine, theirs) == (
        "worker tcp://10.0.0.7:4000 runs emberline 0.1.0, emberline-codec 1.9.0; this client "
        "runs emberline 0.1.0, emberline-codec 2.0.0: install the same versions on every worker"
    )


# a worker whose emberline-codec says 1.9.0 (the preload may run more than once: keep the real)
PRELOAD_OLD_CODEC = """
from importlib import metadata
real = metadata.__dict__.setdefault("real_version", metadata.version)
metadata.version = lambda name: "1.9.0" if name == "emberline-codec" else real(name)
"""


@pytest.mark.slow
def test_a_worker_with_another_codec_is_refused_at_connect(cluster, tmp_path):
    preload = tmp_path / "old_codec.py"
    preload.write_text(PRELOAD_OLD_CODEC)
    odd = cluster.add_worker("odd", "--preload", str(preload))
    try:
        _wait_for(lambda: "odd" in cluster.workers().values(), 90, "the odd worker")
        odd_address = next(a for a, n in cluster.workers().items() if n == "odd")
        done = _trials(tmp_path / "refused", "--cluster", cluster.address)
        assert done.returncode == 2
        last = done.stderr.strip().splitlines()[-1]
        where = f"emberline trials: error: --cluster {cluster.address}: worker {odd_address} "
        assert last.startswith(where + "runs emberline 0.1.0, emberline-codec 1.9.0; this ")
        assert not (tmp_path / "refused" / "trials.csv").exists()
    finally:
        _stop([odd])
        cluster.procs.remove(odd)
    _wait_for(lambda: "odd" not in cluster.workers().values(), 60, "the odd worker gone")


# -- Ctrl-C -------------------------------------------------------------------------------------


@pytest.mark.slow
def test_ctrl_c_on_a_grid_of_zenoh_missions_leaves_no_process_behind(tmp_path):
    args = "trials --loss 0 --burst 1 --beacon-hz 5 --seeds 2 --duration 60 --agents 2 --jobs 1"
    cmd = [sys.executable, "-m", "emberline", *args.split(), "--out", str(tmp_path)]
    # its own process group, interrupted as a terminal's Ctrl-C does: the whole group at once
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=ROOT, start_new_session=True
    )
    seen: dict[int, psutil.Process] = {}
    try:
        me = psutil.Process(proc.pid)

        def agents_flying() -> bool:
            for child in me.children(recursive=True):
                seen.setdefault(child.pid, child)
            with contextlib.suppress(psutil.Error):
                return sum("agent" in p.cmdline() for p in seen.values()) >= 2  # emberline agent
            return False

        _wait_for(agents_flying, 120, "agent processes")
        agents_flying()  # every descendant up to the moment of the interrupt
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == 130, err[-2000:]
        said = f"emberline trials: interrupted; 0 finished run(s) kept in {tmp_path}/trials.csv"
        assert err.decode().strip() == said  # and nothing else: no Dask traceback
        _, alive = psutil.wait_procs(list(seen.values()), timeout=30)
        assert not alive, [(p.pid, p.cmdline()) for p in alive if p.is_running()]
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
        for child in seen.values():
            with contextlib.suppress(psutil.Error):
                child.kill()
