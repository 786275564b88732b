"""``emberline swarm`` stopped by SIGTERM (as a service manager or ``timeout`` would) shuts
down like Ctrl-C: it writes what was recorded and exits with 128 + SIGTERM."""

from __future__ import annotations

import json
import select
import signal
import subprocess
import sys
import time

import pytest


def _wait_for_line(stream, marker: str, timeout_s: float) -> str:
    """Read stderr lines until one holds ``marker`` (bounded by ``timeout_s``)."""
    deadline = time.monotonic() + timeout_s
    seen = []
    while time.monotonic() < deadline:
        ready, _, _ = select.select([stream], [], [], max(0.0, deadline - time.monotonic()))
        if not ready:
            break
        line = stream.readline()
        if not line:
            break
        seen.append(line)
        if marker in line:
            return line
    raise AssertionError(f"no {marker!r} line within {timeout_s} s: {''.join(seen)!r}")


@pytest.mark.slow
def test_sigterm_on_an_inproc_swarm_writes_the_summary_and_exits_143(tmp_path):
    out = tmp_path / "run"
    argv = ["swarm", "--inproc", "--agents", "2", "--duration", "900", "--out", str(out)]
    code = "import sys; from emberline.cli import main; sys.exit(main(sys.argv[1:]))"
    proc = subprocess.Popen(
        [sys.executable, "-c", code, *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        _wait_for_line(proc.stderr, "t=", 180.0)  # the mission loop is running
        proc.send_signal(signal.SIGTERM)
        stdout, stderr = proc.communicate(timeout=180.0)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 128 + signal.SIGTERM, stderr
    assert "Traceback" not in stderr
    assert "interrupted" in stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted_at_s"] is not None
    assert summary["interrupted_at_s"] < 900
    assert (out / "events.jsonl").exists()
    assert "summary.json" in stdout
