"""``emberline router`` and ``emberline agent`` started by hand, as on separate hosts: agents
given an explicit epoch run, exchange guidance, show a status line and stop by themselves
with a final report and a closing line; SIGTERM stops the router (143), Ctrl-C an agent
(130). Bounded polls only."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
import uuid

import psutil
import pytest

from transport.router import READY_PREFIX, free_tcp_endpoint
from transport.zenoh_bus import ZenohBus

pytestmark = pytest.mark.slow
CLI = [sys.executable, "-m", "emberline"]


def _readline(proc, timeout_s: float) -> str:
    import select

    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and proc.poll() is None:
        if select.select([proc.stdout], [], [], 0.2)[0]:
            return proc.stdout.readline().decode()
    return ""


def test_hand_started_router_and_agents_with_an_explicit_epoch():
    endpoint = free_tcp_endpoint()
    swarm = "h" + uuid.uuid4().hex[:8]
    router = subprocess.Popen([*CLI, "router", "--listen", endpoint], stdout=subprocess.PIPE)
    agents = []
    observer = None
    try:
        assert _readline(router, 30).startswith(READY_PREFIX)
        observer = ZenohBus(
            255,
            swarm,
            connect=[endpoint],
            mode="client",
            subscriptions=("truth/**",),
            liveliness=False,
        )
        # An agent that starts after the epoch simply joins late; the margin only makes
        # it likely that both start together.
        epoch = time.time() + 4.0
        for i in (0, 1):
            argv = ["agent", "--id", str(i), "--agents", "2", "--swarm", swarm]
            argv += ["--scenario", "calm", "--connect", endpoint]
            argv += ["--epoch", repr(epoch), "--duration", "4"]
            agents.append(subprocess.Popen([*CLI, *argv], stderr=subprocess.PIPE))
        finals, rx = {}, []
        deadline = time.monotonic() + 60
        while len(finals) < 2 and time.monotonic() < deadline:
            observer.wait(0.1)
            for key, sender, payload in observer.receive(0.0):
                if key.endswith("/final"):
                    finals[sender] = json.loads(payload)
                elif key == "truth/1":
                    rx += json.loads(payload).get("guidance_rx", [])
        assert sorted(finals) == [0, 1]
        assert any(g[2] == 0 for g in rx), "agent 1 heard no guidance from agent 0"
        for i, proc in enumerate(agents):
            assert proc.wait(timeout=20) == 0, proc.stderr.read().decode()
            err = proc.stderr.read().decode()
            assert f"agent {i}: t=" in err and "peers" in err  # the status line, off a tty
            assert f"agent {i}: stopped at t=" in err and "malformed" in err
        router.send_signal(signal.SIGTERM)
        assert router.wait(timeout=20) == 128 + signal.SIGTERM
    finally:
        if observer is not None:
            observer.close()
        for proc in [*agents, router]:
            if proc.poll() is None:
                proc.kill()
                proc.wait(10)
    for proc in [*agents, router]:
        assert not psutil.pid_exists(proc.pid)


def test_an_agent_stopped_by_ctrl_c_exits_130_with_its_closing_line():
    argv = ["agent", "--id", "0", "--agents", "2", "--scenario", "calm", "--mode", "peer"]
    argv += ["--listen", free_tcp_endpoint(), "--epoch", repr(time.time())]
    proc = subprocess.Popen([*CLI, *argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        line, deadline = "", time.monotonic() + 60
        while "running" not in line and time.monotonic() < deadline and proc.poll() is None:
            line = _readline_err(proc, deadline - time.monotonic())
        assert "running" in line
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=20) == 130
        err = proc.stderr.read().decode()
        assert "agent 0: stopped at t=" in err and "Traceback" not in err
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)


def _readline_err(proc, timeout_s: float) -> str:
    import select

    if select.select([proc.stderr], [], [], max(0.0, timeout_s))[0]:
        return proc.stderr.readline().decode()
    return ""
