"""The trial grid without processes (an in-process stand-in for the Dask executor and a fake
mission), its statistics and outputs, the process-mission cell against a stand-in executable,
the command line, and a short Zenoh trial of real agent processes through Dask. The grid on
real Dask clusters is in test_trials_dask.py."""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
import stat
import subprocess
import sys
from pathlib import Path

import pytest

import netem
from emberline import cli
from trials import (
    MissionRunner,
    Trial,
    TrialGrid,
    aggregate,
    flatten_summary,
    goal_checks,
    link_spec_for,
    mean_ci,
    read_csv,
    run_grid,
    t_quantile,
)
from trials.cells import fly_processes
from trials.executor import Cell, CellOutcome
from trials.progress import ProgressBar
from trials.report import write_markdown, write_plots

SMALL = TrialGrid(losses=(0.0, 0.2), bursts=(1.0, 3.0), beacon_hz=(2.0, 5.0), seeds=3)


def _fake_summary(trial: Trial) -> dict:
    return {
        "formation_rms_m": 1.0 + 2.0 * trial.loss + 0.1 * trial.seed,
        "min_separation_m": 8.0 - trial.loss,
        "perimeter_iou": 0.95 - 0.1 * trial.loss,
        "guidance_age_ms_p95": 500.0 * (1 + trial.loss) / trial.beacon_hz,
        "path_length_norm": 1.2,
        "jitter_gsd": 0.5 + trial.loss,
        "handovers": [],
        "guidance_latency_ms": {"p50": 0.4, "p95": 0.9, "p99": 1.5},
        "messages": {"sent": 100, "received": 90, "malformed": 0},
        "agents": [{"id": 0, "pid": 1}],
    }


def fake_mission(*, run_dir, scenario, seed, agents, duration_s, link, beacon_hz, **kw) -> dict:
    """Stands in for a mission cell: writes a summary.json like the swarm does; crashes or
    raises when told to."""
    if kw.get("raise_"):
        raise RuntimeError("launcher exploded")
    if kw.get("crash"):
        return {"status": "crashed", "summary": None, "returncode": 1, "message": "Traceback: boom"}
    loss = float(link.split("loss=")[1].split(",")[0]) if "loss=" in link else 0.0
    summary = _fake_summary(Trial(loss, 1.0, beacon_hz, seed, scenario, agents, duration_s))
    (Path(run_dir) / "summary.json").write_text(json.dumps(summary))
    return {"status": "ok", "summary": summary, "returncode": 0, "message": ""}


@dataclasses.dataclass(frozen=True)
class FakeRunner(MissionRunner):
    """A mission runner whose cells are :func:`fake_mission`; crashes or raises on chosen
    (loss, burst, beacon, seed) points."""

    inproc: bool = True
    timeout_s: float = 10.0
    crash: frozenset = frozenset()
    raise_on: frozenset = frozenset()

    def cell(self, trial, run_dir):
        point = (trial.loss, trial.burst, trial.beacon_hz, trial.seed)
        kwargs = dict(super().cell(trial, run_dir).kwargs)
        kwargs.update(crash=point in self.crash, raise_=point in self.raise_on)
        return Cell(trial.setting, fake_mission, kwargs)


class Inline:
    """Stands in for ``trials.executor.run_cells``: runs each cell here, in order (or in
    reverse), an exception an "error" outcome; raises KeyboardInterrupt at the Nth cell."""

    def __init__(self, interrupt_at=None, reverse=False):
        self.ran: list[dict] = []
        self.interrupt_at, self.reverse = interrupt_at, reverse

    def __call__(self, cells, *, on_outcome, **_options):
        outcomes = []
        for cell in reversed(cells) if self.reverse else cells:
            if self.interrupt_at is not None and len(self.ran) + 1 == self.interrupt_at:
                raise KeyboardInterrupt
            self.ran.append(dict(cell.kwargs))
            try:
                outcome = CellOutcome(cell.key, "ok", cell.fn(**cell.kwargs), "", 1, "here", 0.5)
            except Exception as exc:
                outcome = CellOutcome(
                    cell.key, "error", None, f"{type(exc).__name__}: {exc}", 1, "here", 0.5
                )
            on_outcome(outcome)
            outcomes.append(outcome)
        return outcomes

    @property
    def seeds(self):
        return [kw["seed"] for kw in self.ran]


def _points(*points):
    return frozenset(points)


# -- the grid -------------------------------------------------------------------------------------


def test_default_grid_runs_zero_loss_once_per_beacon_rate_and_seed():
    trials = TrialGrid().trials()
    assert len(trials) == 3 * 3 + 4 * 2 * 3 * 3  # 0 % loss needs no burst axis
    assert {t.burst for t in trials if t.loss == 0.0} == {1.0}
    assert len({t.setting for t in trials}) == len(trials)


def test_burst_one_is_bernoulli_and_longer_bursts_are_gilbert_elliott():
    assert link_spec_for(0.0, 3.0) == "none"
    assert link_spec_for(0.2, 1.0) == "loss=0.2"
    assert link_spec_for(0.2, 3.0) == "ge:loss=0.2,burst=3"
    spec = netem.parse_spec(link_spec_for(0.15, 3.0))
    assert spec.expected_loss == pytest.approx(0.15)


@pytest.mark.parametrize(
    ("kwargs", "named"),
    [
        ({"losses": (1.0,)}, "--loss 1"),
        ({"bursts": (0.5,)}, "--burst 0.5"),
        ({"beacon_hz": (0.0,)}, "--beacon-hz 0"),
        ({"seeds": 0}, "--seeds 0"),
        ({"agents": 1}, "--agents 1"),
        ({"duration_s": -1.0}, "--duration -1"),
    ],
)
def test_grid_rejects_bad_axes_naming_the_option(kwargs, named):
    with pytest.raises(ValueError, match=named):
        TrialGrid(**kwargs)


# -- running it -----------------------------------------------------------------------------------


def _grid(trials, out_dir, runner=None, execute=None, **kw):
    return run_grid(trials, out_dir, runner or FakeRunner(), execute=execute or Inline(), **kw)


def test_grid_writes_one_csv_row_per_run_with_the_summary_figures(tmp_path):
    trials = SMALL.trials()
    rows = _grid(trials, tmp_path)
    assert len(rows) == len(trials) == 2 * 3 + 2 * 2 * 3
    with open(tmp_path / "trials.csv", newline="") as fh:
        reader = csv.DictReader(fh)
        header = reader.fieldnames
        table = list(reader)
    assert header[:6] == ["loss", "burst", "beacon_hz", "seed", "scenario", "status"]
    for name in ("formation_rms_m", "perimeter_iou", "guidance_age_ms_p95", "jitter_gsd"):
        assert name in header
    assert "guidance_latency_ms_p95" in header and "messages_received" in header
    assert header[-3:] == ["reused", "attempts", "worker"]  # where and how it ran, last
    assert len(table) == len(trials)
    assert {r["status"] for r in table} == {"ok"}
    assert {r["handovers"] for r in table} == {"0"}  # a list is reported by its length
    assert {(r["attempts"], r["worker"]) for r in table} == {("1", "here")}
    for t in trials:
        record = json.loads((tmp_path / "runs" / t.setting / "trial.json").read_text())
        assert record["attempts"] == 1 and record["command"][2:4] == ["emberline", "swarm"]


def test_a_crashed_or_raising_run_is_a_row_and_the_grid_goes_on(tmp_path):
    runner = FakeRunner(crash=_points((0.2, 3.0, 5.0, 1)), raise_on=_points((0.0, 1.0, 2.0, 0)))
    trials = SMALL.trials()
    execute = Inline()
    rows = _grid(trials, tmp_path, runner, execute)
    assert len(execute.ran) == len(trials)
    crashed = [r for r in rows if r["status"] == "crashed"]
    assert len(crashed) == 2
    assert any(r["message"] == "RuntimeError: launcher exploded" for r in crashed)
    table = read_csv(tmp_path / "trials.csv")
    assert sum(r["status"] == "crashed" for r in table) == 2
    assert all("formation_rms_m" not in r for r in table if r["status"] == "crashed")


def test_a_lost_run_is_a_row_that_says_how_often_it_was_tried(tmp_path):
    trials = SMALL.trials()[:2]

    def lose_the_second(cells, *, on_outcome, **_options):
        first = CellOutcome(cells[0].key, "ok", fake_mission(**cells[0].kwargs), "", 1, "w1", 1.0)
        why = "its worker died each of the 3 times it ran"
        for outcome in (first, CellOutcome(cells[1].key, "lost", None, why, 3, "w2", 0.0)):
            on_outcome(outcome)

    rows = _grid(trials, tmp_path, execute=lose_the_second)
    assert [(r["status"], r["attempts"], r["worker"]) for r in rows] == [
        ("ok", 1, "w1"),
        ("lost", 3, "w2"),
    ]
    assert "3 times" in rows[1]["message"]
    again = Inline()
    assert [r["status"] for r in _grid(trials, tmp_path, execute=again, resume=True)] == [
        "ok",
        "ok",
    ]
    assert again.seeds == [trials[1].seed]  # only the lost one runs again


def test_interrupted_grid_resumes_without_redoing_finished_runs(tmp_path):
    trials = SMALL.trials()
    with pytest.raises(KeyboardInterrupt):
        _grid(trials, tmp_path, execute=Inline(interrupt_at=5))
    assert len(read_csv(tmp_path / "trials.csv")) == 4  # finished rows survive the interrupt

    second = Inline()
    rows = _grid(trials, tmp_path, execute=second, resume=True)
    assert len(second.ran) == len(trials) - 4
    assert [r["reused"] for r in rows[:4]] == [1, 1, 1, 1]
    assert rows[0]["formation_rms_m"] == _fake_summary(trials[0])["formation_rms_m"]


def test_resume_reuses_only_runs_made_with_the_same_parameters(tmp_path):
    from trials.runner import GridMismatch

    trials = SMALL.trials()[:3]
    _grid(trials, tmp_path)
    # another duration in the same directory: refused before anything runs, nothing rewritten
    longer = [dataclasses.replace(t, duration_s=t.duration_s + 10) for t in trials]
    before = (tmp_path / "trials.csv").read_text()
    for resume in (True, False):
        with pytest.raises(GridMismatch, match="duration_s"):
            _grid(longer, tmp_path, resume=resume)
    with pytest.raises(GridMismatch, match="args"):  # other knobs are another grid too
        _grid(trials, tmp_path, FakeRunner(extra_args=("--set", "wind_mps=8")), resume=True)
    assert (tmp_path / "trials.csv").read_text() == before
    # one run's record says it was made otherwise (an older version): that one runs again
    record_path = tmp_path / "runs" / trials[1].setting / "trial.json"
    record = json.loads(record_path.read_text())
    record["shape"]["runner"] = {"inproc": True, "args": ["--set", "wind_mps=8"]}
    record_path.write_text(json.dumps(record))
    again = Inline()
    with pytest.raises(GridMismatch):  # its family differs: the directory is mixed
        _grid(trials, tmp_path, execute=again, resume=True)
    record["shape"]["runner"] = {"inproc": True, "args": []}
    record["shape"]["seed"] = 99  # same family, but not this trial's parameters
    record_path.write_text(json.dumps(record))
    rows = _grid(trials, tmp_path, execute=again, resume=True)
    assert again.seeds == [trials[1].seed]
    assert [r["reused"] for r in rows] == [1, 0, 1]


def test_a_smaller_grid_resumed_keeps_the_bigger_ones_runs_in_its_table(tmp_path):
    trials = SMALL.trials()[:3]
    _grid(trials, tmp_path)
    again = Inline()
    rows = _grid(trials[:1], tmp_path, execute=again, resume=True)
    assert again.ran == []
    table = read_csv(tmp_path / "trials.csv")
    assert len(rows) == len(table) == 3  # the table covers every run of the directory
    assert sorted(r["seed"] for r in table) == sorted(float(t.seed) for t in trials)


def test_resume_retries_crashed_runs(tmp_path):
    trials = SMALL.trials()[:3]
    _grid(trials, tmp_path, FakeRunner(crash=_points((0.0, 1.0, 2.0, 1))))
    again = Inline()
    rows = _grid(trials, tmp_path, execute=again, resume=True)
    assert again.seeds == [1]
    assert {r["status"] for r in rows} == {"ok"}


def test_without_resume_a_stale_summary_cannot_mask_a_crash(tmp_path):
    trials = SMALL.trials()[:1]
    _grid(trials, tmp_path)
    rows = _grid(trials, tmp_path, FakeRunner(crash=_points((0.0, 1.0, 2.0, 0))))
    assert rows[0]["status"] == "crashed"
    assert not (tmp_path / "runs" / trials[0].setting / "summary.json").exists()


def test_runs_arriving_out_of_order_give_the_rows_in_grid_order(tmp_path):
    trials = SMALL.trials()
    in_order = _grid(trials, tmp_path / "in-order")
    reversed_ = _grid(trials, tmp_path / "reversed", execute=Inline(reverse=True))
    assert reversed_ == in_order
    assert (tmp_path / "reversed" / "trials.csv").read_text() == (
        tmp_path / "in-order" / "trials.csv"
    ).read_text()


def test_a_summary_that_only_came_back_in_the_outcome_is_kept_here(tmp_path):
    # a worker on another machine writes its files there: the client keeps the summary
    trials = SMALL.trials()[:1]

    def elsewhere(cells, *, on_outcome, **_options):
        value = fake_mission(**{**cells[0].kwargs, "run_dir": str(tmp_path / "worker-side")})
        on_outcome(CellOutcome(cells[0].key, "ok", value, "", 1, "tcp://elsewhere:1", 1.0))

    (tmp_path / "worker-side").mkdir()
    _grid(trials, tmp_path / "grid", execute=elsewhere)
    kept = json.loads((tmp_path / "grid" / "runs" / trials[0].setting / "summary.json").read_text())
    assert kept == _fake_summary(trials[0])
    again = Inline()
    rows = _grid(trials, tmp_path / "grid", execute=again, resume=True)
    assert again.ran == [] and rows[0]["reused"] == 1 and rows[0]["worker"] == "tcp://elsewhere:1"


def test_flatten_summary_keeps_scalars_flattens_dicts_and_counts_lists():
    flat = flatten_summary(
        {
            "a_m": 1.5,
            "lat": {"p50": 1, "p99": 3},
            "handovers": [{"t_s": 1}],
            "agents": [{}],
            "ok": True,
            "name": "x",
        }
    )
    assert flat == {"a_m": 1.5, "lat_p50": 1, "lat_p99": 3, "handovers": 1, "ok": 1, "name": "x"}


# -- statistics -----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("df", "expected"), [(1, 12.7062), (2, 4.3027), (4, 2.7764), (10, 2.2281), (29, 2.0452)]
)
def test_t_quantile_matches_the_table(df, expected):
    assert t_quantile(0.975, df) == pytest.approx(expected, abs=1e-4)


def test_t_quantile_tends_to_the_normal_and_is_symmetric():
    assert t_quantile(0.975, 1e6) == pytest.approx(1.959964, abs=1e-4)
    assert t_quantile(0.025, 5) == pytest.approx(-t_quantile(0.975, 5))


def test_mean_ci_is_the_student_t_interval():
    mean, half, n = mean_ci([1.0, 2.0, 3.0, float("nan"), None])
    assert (mean, n) == (2.0, 3)
    assert half == pytest.approx(t_quantile(0.975, 2) * 1.0 / math.sqrt(3))
    assert math.isnan(mean_ci([4.0])[1]) and mean_ci([4.0])[0] == 4.0
    assert mean_ci([])[2] == 0


def test_aggregate_groups_by_setting_and_ignores_failed_runs(tmp_path):
    rows = _grid(SMALL.trials(), tmp_path, FakeRunner(crash=_points((0.2, 3.0, 5.0, 1))))
    stats = aggregate(rows)
    assert len(stats) == 2 + 2 * 2
    cell = next(s for s in stats if (s.loss, s.burst, s.beacon_hz) == (0.2, 3.0, 5.0))
    assert (cell.runs, cell.ok) == (3, 2)
    mean, half, n = cell.metrics["formation_rms_m"]
    values = [1.4 + 0.0, 1.4 + 0.2]  # seeds 0 and 2
    assert n == 2 and mean == pytest.approx(sum(values) / 2)
    assert half == pytest.approx(t_quantile(0.975, 1) * 0.2 / math.sqrt(2) / math.sqrt(2))


def test_goal_checks_compare_twenty_percent_with_zero(tmp_path):
    stats = aggregate(_grid(SMALL.trials(), tmp_path))
    checks = goal_checks(stats)
    ratios = [c for c in checks if c["check"].startswith("formation_rms_m")]
    assert len(ratios) == 4  # 2 bursts x 2 beacon rates
    assert all(c["value"] == pytest.approx(1.5 / 1.1) and c["pass"] for c in ratios)
    assert all(c["pass"] for c in checks if "IoU" in c["check"])


# -- outputs --------------------------------------------------------------------------------------


def test_markdown_and_plots_are_written(tmp_path):
    rows = _grid(SMALL.trials(), tmp_path, FakeRunner(crash=_points((0.2, 1.0, 2.0, 0))))
    stats = aggregate(rows)
    write_markdown(tmp_path / "trials.md", stats, rows, title="test", wall_s=12.0)
    text = (tmp_path / "trials.md").read_text()
    assert "| loss | burst | beacon Hz | ok/runs | formation_rms_m |" in text
    assert "| 0.2 | 1 | 2 | 2/3 |" in text
    assert " ± " in text and "## Goals" in text and "## Failed runs" in text
    plots = write_plots(tmp_path, stats)
    names = {p.name for p in plots}
    assert {"formation_rms_m.png", "guidance_age_ms_p95.png", "perimeter_iou.png"} <= names
    assert {"path_length_norm.png", "jitter_gsd.png"} <= names
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in plots)


def test_progress_bar_shows_count_and_eta():
    clock = iter([0.0, 10.0, 20.0]).__next__
    stream = io.StringIO()
    bar = ProgressBar(stream, 4, clock=clock)
    trial = SMALL.trials()[0]
    bar.update(1, 4, trial, {"status": "ok", "wall_s": 10.0, "reused": 0})
    bar.update(2, 4, trial, {"status": "crashed", "wall_s": 30.0, "reused": 0})
    first, second = stream.getvalue().splitlines()
    assert "1/4" in first and "ETA 0m30s" in first
    assert "2/4" in second and "ETA 0m20s" in second and "failed 1" in second


# -- the process-mission cell, against a stand-in for python -----------------------------------

FAKE_PYTHON = """#!/bin/sh
# stands in for `python -c PROLOGUE swarm ... --out DIR`: the last argument is DIR
for last; do :; done
case "$FAKE_MODE" in
  ok) echo '{"formation_rms_m": 1.0}' > "$last/summary.json" ;;
  crash) echo "Traceback: swarm died" >&2; exit 3 ;;
  hang) exec sleep 30 ;;
esac
"""


@pytest.fixture
def fake_python(tmp_path):
    path = tmp_path / "fake-python"
    path.write_text(FAKE_PYTHON)
    path.chmod(path.stat().st_mode | stat.S_IEXEC)
    return str(path)


def _process_cell_kwargs(run_dir, trial, **kw):
    runner = MissionRunner(inproc=False, timeout_s=1.0)
    cell = runner.cell(trial, run_dir)
    assert cell.fn is fly_processes
    return {**cell.kwargs, **kw}


@pytest.mark.parametrize(
    ("mode", "status"), [("ok", "ok"), ("crash", "crashed"), ("hang", "timeout")]
)
def test_the_process_mission_cell_reports_ok_crash_and_timeout(
    tmp_path, fake_python, monkeypatch, mode, status
):
    monkeypatch.setenv("FAKE_MODE", mode)
    run_dir = tmp_path / "run"
    result = fly_processes(**_process_cell_kwargs(run_dir, SMALL.trials()[0], python=fake_python))
    json.dumps(result)  # what a cell returns travels as JSON
    assert result["status"] == status
    if mode == "crash":
        assert result["returncode"] == 3 and "swarm died" in result["message"]
    if mode == "ok":
        assert result["summary"] == {"formation_rms_m": 1.0}


def test_the_process_mission_cell_passes_the_swarm_contract_arguments(tmp_path):
    recorder = tmp_path / "record-python"
    recorder.write_text('#!/bin/sh\nfor last; do :; done\nshift 2\necho "$@" > "$last/argv.txt"\n')
    recorder.chmod(0o755)
    run_dir = tmp_path / "run"
    trial = Trial(0.2, 3.0, 5.0, 2, "calm", 4, 30.0)
    fly_processes(**_process_cell_kwargs(run_dir, trial, python=str(recorder)))
    argv = (run_dir / "argv.txt").read_text().split()
    expected = ["swarm", "--agents", "4", "--scenario", "calm", "--seed", "2", "--duration"]
    expected += ["30", "--link", "ge:loss=0.2,burst=3", "--beacon-hz", "5"]
    assert argv == [*expected, "--out", str(run_dir)]
    by_hand = MissionRunner(inproc=True, timeout_s=1.0).command(trial, run_dir)
    assert by_hand[1:] == ["-m", "emberline", *expected, "--inproc", "--out", str(run_dir)]


def test_no_record_reaches_both_kinds_of_mission_and_leaves_the_shape_alone(tmp_path):
    trial = Trial(0.2, 3.0, 5.0, 2, "calm", 4, 30.0)
    on, off = (MissionRunner(inproc=True, timeout_s=1.0, record=r) for r in (True, False))
    assert on.cell(trial, tmp_path).kwargs["record"] is True
    assert off.cell(trial, tmp_path).kwargs["record"] is False
    procs = MissionRunner(inproc=False, timeout_s=1.0, record=False)
    assert procs.cell(trial, tmp_path).kwargs["extra_args"][-1] == "--no-record"
    assert "--no-record" in procs.command(trial, tmp_path)
    assert on.shape() == off.shape()  # a run recorded or not is the same run for --resume


def test_the_process_mission_prologue_becomes_emberline_with_its_arguments():
    from trials.cells import _DIE_WITH_PARENT

    probe = _DIE_WITH_PARENT.replace("'-m', 'emberline', ", "'-c', 'import sys; print(sys.argv)', ")
    done = subprocess.run(
        [sys.executable, "-c", probe, "swarm", "--agents", "3"],
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "['-c', 'swarm', '--agents', '3']"


# -- the command line ------------------------------------------------------------------------------


def test_cli_rejects_an_impossible_loss_burst_pair(capsys):
    assert cli.main(["trials", "--loss", "0.7", "--burst", "1.2"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("emberline trials: error:") and "burst=1.2" in err


def test_cli_rejects_an_unknown_scenario_and_bad_jobs(capsys, tmp_path):
    assert cli.main(["trials", "--scenario", "nope", "--out", str(tmp_path)]) == 2
    assert "--scenario: unknown scenario 'nope'" in capsys.readouterr().err
    assert cli.main(["trials", "--jobs", "0", "--out", str(tmp_path)]) == 2
    assert "--jobs 0" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "named"),
    [
        (["--cluster", "localhost:8786"], "--cluster 'localhost:8786': want a scheduler address"),
        (["--cluster", "tcp://h:port"], "--cluster 'tcp://h:port'"),
        (["--cluster", "tcp://127.0.0.1:8786", "--jobs", "2"], "--jobs sizes a local cluster"),
        (["--retries", "-1"], "--retries -1: must be >= 0"),
    ],
)
def test_cli_rejects_bad_cluster_options_naming_them(capsys, tmp_path, argv, named):
    assert cli.main(["trials", *argv, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("emberline trials: error:") and named in err and err.count("\n") == 1
    assert not (tmp_path / "trials.csv").exists()


def test_cli_says_when_no_scheduler_answers(capsys, tmp_path, monkeypatch):
    import socket

    import trials.cluster

    monkeypatch.setattr(trials.cluster, "CONNECT_TIMEOUT_S", 1.0)
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    argv = ["trials", "--loss", "0", "--beacon-hz", "5", "--seeds", "1", "--inproc"]
    assert cli.main([*argv, "--cluster", f"tcp://127.0.0.1:{port}", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.startswith(f"emberline trials: error: --cluster tcp://127.0.0.1:{port}: no ")
    assert "scheduler answered" in err


def test_cli_rejects_a_bad_list(capsys):
    with pytest.raises(SystemExit) as info:
        cli.main(["trials", "--loss", "0.1,abc"])
    assert info.value.code == 2
    assert "comma-separated" in capsys.readouterr().err


def test_cli_runs_a_grid_through_the_executor(tmp_path, monkeypatch, capsys):
    import trials.executor

    seen = []

    class FakeMissions(Inline):
        def __call__(self, cells, **options):
            seen.append((options["jobs"], options["cluster"], options["retries"]))
            assert all(c.fn.__name__ == "fly_inproc" for c in cells)
            fakes = [Cell(c.key, fake_mission, c.kwargs) for c in cells]
            return super().__call__(fakes, **options)

    execute = FakeMissions()
    monkeypatch.setattr(trials.executor, "run_cells", execute)
    argv = [
        "trials",
        "--loss",
        "0,0.2",
        "--burst",
        "1",
        "--beacon-hz",
        "5",
        "--seeds",
        "2",
        "--inproc",
        "--out",
        str(tmp_path),
    ]
    assert cli.main([*argv, "--retries", "1"]) == 0
    assert len(execute.ran) == 4 and seen == [(None, None, 1)]
    out = capsys.readouterr()
    assert "4 runs (4 ok, 0 crashed, 0 timed out, 0 lost)" in out.out and "4/4" in out.err
    assert (tmp_path / "trials.md").exists() and (tmp_path / "formation_rms_m.png").exists()
    assert cli.main([*argv, "--resume", "--jobs", "3"]) == 0
    assert len(execute.ran) == 4  # everything reused
    capsys.readouterr()
    assert cli.main([*argv, "--duration", "5", "--resume"]) == 2  # not mixed with 30 s runs
    err = capsys.readouterr().err
    assert "holds runs of another grid" in err and "duration_s 30.0 there, 5.0 here" in err
    assert len(execute.ran) == 4 and "30 s runs" in (tmp_path / "trials.md").read_text()


# -- a real grid --------------------------------------------------

#: absolute slack (m) on the single-seed "within 1.5x of the 0 % run" check
FORMATION_SLACK_M = 0.25


@pytest.mark.slow
def test_a_short_zenoh_trial_at_twenty_percent_loss_holds_formation(tmp_path):
    # real agent processes over Zenoh; each receiver's links lose 20 % (Bernoulli). The 0 %
    # baseline runs alongside (--jobs 2), so both see the same machine load.
    args = "trials --loss 0,0.2 --burst 1 --beacon-hz 5 --seeds 1 --duration 16 --agents 3"
    cmd = [sys.executable, "-m", "emberline", *args.split(), "--jobs", "2", "--out", str(tmp_path)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    rows = {r["loss"]: r for r in read_csv(tmp_path / "trials.csv")}
    assert sorted(rows) == [0.0, 0.2]
    base, lossy = rows[0.0], rows[0.2]
    for row in (base, lossy):
        assert row["status"] == "ok" and row.get("transport") == "zenoh"
        assert row["collision_violations"] == 0
        assert row["handovers"] == 0
        assert row["perimeter_iou"] >= 0.9
    # issue 6: formation RMS at 20 % within 1.5x of the 0 % run measured here; one seed each,
    # so a small absolute slack keeps a near-zero baseline from making the ratio pure noise
    assert lossy["formation_rms_m"] <= 1.5 * base["formation_rms_m"] + FORMATION_SLACK_M


def test_the_package_exports_the_statistics_from_trials_stats():
    import trials
    from trials import stats

    for name in ("SettingStats", "aggregate", "goal_checks", "mean_ci", "t_quantile"):
        assert name in stats.__all__ and name in trials.__all__
        assert getattr(trials, name) is getattr(stats, name)


def test_plot_axes_carry_the_unit_from_the_metric_name() -> None:
    from trials.report import axis_label

    assert axis_label("formation_rms_m") == "formation error, RMS (m)"
    assert axis_label("guidance_age_ms_p95") == "guidance age, 95th percentile (ms)"
    assert axis_label("boundary_jitter_gsd") == "boundary jitter (GSD)"  # from its name
    assert axis_label("perimeter_iou") == "perimeter IoU against the truth (0-1)"
    assert axis_label("messages_lost_frac") == "messages lost frac"


def test_markdown_table_rows_match_the_header_when_every_run_failed(tmp_path):
    trials = SMALL.trials()
    everything = frozenset((t.loss, t.burst, t.beacon_hz, t.seed) for t in trials)
    rows = _grid(trials, tmp_path, FakeRunner(crash=everything))
    stats = aggregate(rows)
    write_markdown(tmp_path / "trials.md", stats, rows, title="test", wall_s=1.0)
    table = [ln for ln in (tmp_path / "trials.md").read_text().splitlines() if ln.startswith("|")]
    widths = {ln.count("|") for ln in table[: len(stats) + 2]}
    assert len(widths) == 1, table[:3]
