"""``emberline router`` and ``emberline agent`` started by hand, as on separate hosts: agents
given an explicit epoch run, exchange guidance, and stop by themselves with a final report;
SIGTERM stops the router. Bounded polls only."""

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
        for proc in agents:
            assert proc.wait(timeout=20) == 0, proc.stderr.read().decode()
        router.send_signal(signal.SIGTERM)
        assert router.wait(timeout=20) == 0
    finally:
        if observer is not None:
            observer.close()
        for proc in [*agents, router]:
            if proc.poll() is None:
                proc.kill()
                proc.wait(10)
    for proc in [*agents, router]:
        assert not psutil.pid_exists(proc.pid)
