"""``emberline ground`` as a person sees it: it says when it is connected, shows a status line
while it runs (periodic off a terminal), ends with one closing line, exits 130 on Ctrl-C, and
says a bad endpoint or a Zenoh failure other than a missing router in one line instead of
retrying it."""

from __future__ import annotations

import select
import signal
import subprocess
import sys
import time

import pytest

from emberline.cli import main
from transport.router import READY_PREFIX, free_tcp_endpoint

CLI = [sys.executable, "-m", "emberline"]


def _wait_for(stream, marker: str, timeout_s: float) -> list[str]:
    seen, deadline = [], time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if not select.select([stream], [], [], max(0.0, deadline - time.monotonic()))[0]:
            break
        line = stream.readline().decode()
        if not line:
            break
        seen.append(line)
        if marker in line:
            return seen
    raise AssertionError(f"no {marker!r} within {timeout_s} s: {''.join(seen)!r}")


def test_an_endpoint_without_a_port_number_is_one_line_and_not_retried(tmp_path, capsys):
    argv = ["ground", "--connect", "tcp/127.0.0.1:abc", "--origin", "1,2,3", "--duration", "5"]
    started = time.monotonic()
    assert main([*argv, "--geojson", str(tmp_path / "g.geojson")]) == 2
    assert time.monotonic() - started < 4.0
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith("emberline ground: error: --connect 'tcp/127.0.0.1:abc': the port")
    assert "retrying" not in line


def test_a_zenoh_failure_other_than_no_router_is_one_line_and_verbose_keeps_its_text(
    tmp_path, capsys, monkeypatch
):
    import transport.zenoh_bus
    from transport.zenoh_config import ZenohBusError

    def refuse(*args, **kwargs):
        raise ZenohBusError("tls/h:1: TLS: no private key", detail="the full text", kind="tls")

    monkeypatch.setattr(transport.zenoh_bus, "ZenohBus", refuse)
    argv = ["ground", "--connect", "tcp/127.0.0.1:1", "--origin", "1,2,3", "--duration", "5"]
    assert main([*argv, "--verbose"]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert lines[-2:] == [
        "emberline ground: error: tls/h:1: TLS: no private key",
        "emberline ground: zenoh said: the full text",
    ]
    assert not any("retrying" in line for line in lines)


@pytest.mark.slow
def test_connected_it_shows_a_status_line_and_ctrl_c_exits_130_with_a_closing_line(tmp_path):
    endpoint = free_tcp_endpoint()
    router = subprocess.Popen([*CLI, "router", "--listen", endpoint], stdout=subprocess.PIPE)
    ground = None
    try:
        assert _wait_for(router.stdout, READY_PREFIX, 30)
        out = tmp_path / "g.geojson"
        argv = ["ground", "--connect", endpoint, "--origin", "1,2,3", "--geojson", str(out)]
        ground = subprocess.Popen([*CLI, *argv], stderr=subprocess.PIPE)
        seen = _wait_for(ground.stderr, "emberline ground: t=", 30)
        assert any(f"connected to {endpoint}" in line for line in seen)
        assert "0 UAVs, leader -" in seen[-1]
        ground.send_signal(signal.SIGINT)
        assert ground.wait(timeout=20) == 130
        rest = ground.stderr.read().decode()
        assert "no file written" in rest and "Traceback" not in rest
        assert not out.exists()
    finally:
        for proc in (ground, router):
            if proc is not None and proc.poll() is None:
                proc.kill()
                proc.wait(10)
