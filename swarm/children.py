"""The launcher's child processes: each leads its own process group and talks over stdio; the
command line of each agent."""

from __future__ import annotations

import contextlib
import os
import select
import signal
import subprocess
import time

from sim.options import override_argv

__all__ = ["Child", "agent_argv", "agent_clock_skew_s", "ground_argv", "read_line"]


class Child:
    """One child process of the launcher, leading its own process group."""

    def __init__(self, name: str, popen: subprocess.Popen) -> None:
        self.name = name
        self.popen = popen
        self.pid = popen.pid

    def alive(self) -> bool:
        return self.popen.poll() is None

    def terminate(self, timeout_s: float) -> None:
        """SIGTERM, and SIGKILL when it has not exited within ``timeout_s``."""
        self.signal(signal.SIGTERM)
        try:
            self.popen.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.signal(signal.SIGKILL)
            with contextlib.suppress(subprocess.TimeoutExpired):
                self.popen.wait(timeout=timeout_s)

    def close_pipes(self) -> None:
        for stream in (self.popen.stdin, self.popen.stdout):
            if stream is not None:
                with contextlib.suppress(OSError):
                    stream.close()

    def signal(self, signum: int) -> None:
        # Each child leads its own process group: signal the group, grandchildren included.
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(self.pid, signum)


def read_line(child: Child, timeout_s: float) -> str:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and child.alive():
        readable, _, _ = select.select([child.popen.stdout], [], [], 0.2)
        if readable:
            return child.popen.stdout.readline().decode(errors="replace").strip()
    return ""


def agent_clock_skew_s(skew_s: float, agent_id: int) -> float:
    """An agent's clock skew in a skewed mission: 0 for agent 0, +S for odd ids, -S for the
    other even ids (neighbours then differ by S, two followers by up to 2 S)."""
    if agent_id == 0 or not skew_s:
        return 0.0
    return skew_s if agent_id % 2 else -skew_s


def agent_argv(o, agent_id: int, swarm: str, endpoint: str) -> list[str]:
    """The ``emberline agent`` arguments of one agent of a launcher's mission (``o`` is its
    ``SwarmOptions``); the agent reads the epoch from stdin."""
    argv = [
        "agent",
        "--id", str(agent_id),
        "--agents", str(o.n_agents),
        "--swarm", swarm,
        "--connect", endpoint,
        "--scenario", o.scenario,
        "--seed", str(o.seed),
        "--epoch", "-",
        "--beacon-hz", str(o.beacon_hz),
        "--guidance-hz", str(o.guidance_hz),
        "--formation", o.formation,
    ]  # fmt: skip
    if o.link:
        argv += ["--link", o.link]
    argv += override_argv(o.scenario_overrides)
    if o.key_file:
        argv += ["--key-file", o.key_file]
    if o.tls_dir:
        argv += ["--tls", o.tls_dir]
    skew = agent_clock_skew_s(o.clock_skew_s, agent_id)
    if skew:
        argv += ["--clock-skew-s", repr(skew)]
    warm = o.warm_perception
    if warm == "auto":
        warm = "all" if o.kill_leader_at_s is not None or o.n_agents <= 8 else "leader"
    argv += ["--warm-perception", warm]
    if o.zenoh_mode == "peer":
        host = endpoint.split("/")[1].rsplit(":", 1)[0]
        argv += ["--mode", "peer", "--listen", f"tcp/{host}:0"]
    return [*argv, *o.agent_args]


def ground_argv(o, swarm: str, endpoint: str) -> list[str]:
    """The ``emberline ground`` arguments of the bridge beside a launcher's team (``o`` is its
    ``SwarmOptions``, whose ``ground_argv`` holds the output flags)."""
    argv = ["ground", "--connect", endpoint, "--swarm", swarm, "--scenario", o.scenario]
    knobs = dict(o.scenario_overrides)
    if {"origin_lat_deg", "origin_lon_deg", "origin_alt_m"} & knobs.keys():
        from sim.scenarios import scenario

        sc = scenario(o.scenario, **knobs)
        argv += ["--origin", f"{sc.origin_lat_deg!r},{sc.origin_lon_deg!r},{sc.origin_alt_m!r}"]
    if o.key_file:
        argv += ["--key-file", o.key_file]
    if o.tls_dir:
        argv += ["--tls", o.tls_dir]
    return [*argv, *o.ground_argv]
