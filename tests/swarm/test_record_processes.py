"""The flight recorder on real processes: a one-agent process mission stopped by SIGTERM finalises
mission.mcap (and it rebuilds the summary the launcher wrote); an ``emberline swarm --inproc``
killed with SIGKILL (the same recorder, in the mission's own process) leaves a recording whose
chunks up to the last are still read."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time

import pytest

from ground.recording import TOPICS, read_recording
from swarm.rebuild import rebuild

_CODE = "import sys; from emberline.cli import main; sys.exit(main(sys.argv[1:]))"


def _start(argv):
    return subprocess.Popen(
        [sys.executable, "-c", _CODE, *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _wait_for_truth(path, agents: set[int], proc, timeout_s: float, past_s: float = 0.0) -> int:
    """Wait (bounded) until the recording on disk holds truth records of every agent in
    ``agents`` (and one later than mission time ``past_s``); the number of truth records then."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.stderr.read()
        if path.exists() and path.stat().st_size > 0:
            rec = read_recording(path, topics={TOPICS["truth"]})
            truth = [json.loads(d) for _, _, d in rec.messages]
            if {r["id"] for r in truth} >= agents and max(r["t_s"] for r in truth) > past_s:
                return len(truth)
        time.sleep(0.2)  # polling a file another process writes: bounded by the deadline
    raise AssertionError(f"no truth of agents {sorted(agents)} in {path} within {timeout_s} s")


def _stop(proc):
    if proc.poll() is None:
        proc.kill()
    proc.communicate(timeout=30)


@pytest.mark.slow
@pytest.mark.timeout(240)
def test_sigterm_finalises_a_process_missions_recording_and_it_rebuilds_the_summary(tmp_path):
    out = tmp_path / "procs"
    argv = ["swarm", "--agents", "1", "--scenario", "calm", "--duration", "60", "--out", str(out)]
    proc = _start([*argv, "--quiet"])
    try:
        _wait_for_truth(out / "mission.mcap", {0}, proc, 120.0)
        proc.send_signal(signal.SIGTERM)
        _, stderr = proc.communicate(timeout=60)
    finally:
        _stop(proc)
    assert proc.returncode == 128 + signal.SIGTERM, stderr
    rec = read_recording(out / "mission.mcap", topics=set())
    assert rec.complete, rec.stopped
    assert rec.mission["mode"] == "processes"
    assert rec.outcome["clean_exit"] == {"0": 0}  # the agent stopped cleanly
    rebuilt = rebuild(out / "mission.mcap")
    summary = json.loads((out / "summary.json").read_text())
    assert json.loads(json.dumps(rebuilt.summary)) == summary


@pytest.mark.slow
@pytest.mark.timeout(120)
def test_after_sigkill_the_recording_is_read_up_to_its_last_chunk(tmp_path):
    out = tmp_path / "killed"
    argv = ["swarm", "--inproc", "--agents", "2", "--duration", "900", "--out", str(out)]
    proc = _start([*argv, "--quiet"])
    try:
        # past t = 1 s: on a loaded host the first chunk may hold only the t = 0 records
        n_before = _wait_for_truth(out / "mission.mcap", {0, 1}, proc, 90.0, past_s=1.0)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        _stop(proc)
    rec = read_recording(out / "mission.mcap")
    assert not rec.complete  # no footer: the writer never finished
    truth = [json.loads(d) for t, _, d in rec.messages if t == TOPICS["truth"]]
    assert len(truth) >= n_before
    times = [r["t_s"] for r in truth]
    assert times == sorted(times)  # in mission order, none torn
    rebuilt = rebuild(out / "mission.mcap")
    assert not rebuilt.complete
    assert rebuilt.summary["n_agents"] == 2 and rebuilt.summary["duration_s"] > 0
