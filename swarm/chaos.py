"""Chaos while flying: the faults a launcher injects into a running team of processes.

``apply(launcher, now_s)`` runs from the launcher's watch loop. The schedule is in its
``SwarmOptions``: ``stop_leader_s`` (SIGSTOP the current leader, then SIGCONT it),
``router_outage_s`` (SIGKILL the router, then start it again on the same endpoint),
``restart_follower_s`` (SIGKILL a follower, then start it again at the current mission time,
its airframe where the killed process last reported it: a multirotor holds position when its
companion computer goes quiet).
What happened is kept on the launcher (``stopped_leader``, ``router_down``, ``restarted``) and
written to ``events.jsonl``.
"""

from __future__ import annotations

import contextlib
import signal
import subprocess

from swarm.children import agent_argv
from swarm.options import start_pose_text

__all__ = ["apply"]


def _due(record: dict | None, window: tuple[float, float], now_s: float, end_key: str):
    """Which end of a fault's window is due: "start" (not begun, its start passed), "end"
    (begun, not ended, its end passed), or None."""
    start_s, end_s = window
    if record is None:
        return "start" if now_s >= start_s else None
    return "end" if record[end_key] is None and now_s >= end_s else None


def apply(launcher, now_s: float) -> None:
    """Run the faults due by ``now_s`` on ``launcher`` (a ``SwarmLauncher``)."""
    o = launcher.opts
    if o.stop_leader_s is not None:
        _freeze_leader(
            launcher, now_s, _due(launcher.stopped_leader, o.stop_leader_s, now_s, "resumed_s")
        )
    if o.router_outage_s is not None and launcher.router is not None:
        _router_outage(
            launcher, now_s, _due(launcher.router_down, o.router_outage_s, now_s, "up_s")
        )
    if o.restart_follower_s is not None:
        _restart_follower(
            launcher, now_s, _due(launcher.restarted, o.restart_follower_s, now_s, "started_s")
        )
    if o.partition_s is not None and launcher.netns is not None:
        _partition(launcher, now_s, _due(launcher.partitioned, o.partition_s, now_s, "healed_s"))


def _freeze_leader(launcher, now_s: float, due) -> None:
    if due == "start":
        victim = launcher.current_leader()
        launcher.agents[victim].signal(signal.SIGSTOP)
        launcher.stopped_leader = {"agent": victim, "t_s": now_s, "resumed_s": None}
        launcher.log_event(now_s, "sigstop", agent=victim)
    elif due == "end":
        victim = launcher.stopped_leader["agent"]
        launcher.agents[victim].signal(signal.SIGCONT)
        launcher.stopped_leader["resumed_s"] = now_s
        launcher.log_event(now_s, "sigcont", agent=victim)


def _router_outage(launcher, now_s: float, due) -> None:
    if due == "start":
        launcher.router.signal(signal.SIGKILL)
        with contextlib.suppress(subprocess.TimeoutExpired):
            launcher.router.popen.wait(timeout=5.0)
        launcher.router_down = {"t_s": now_s, "up_s": None}
        launcher.log_event(now_s, "router_killed", pid=launcher.router.pid)
    elif due == "end":
        launcher.router.close_pipes()
        launcher.router = launcher._spawn_router(name="router-restarted")
        launcher.router_down["up_s"] = launcher.mission_now_s()
        launcher.log_event(
            launcher.router_down["up_s"], "router_restarted", pid=launcher.router.pid
        )


def _partition(launcher, now_s: float, due) -> None:
    host = launcher.placement.n_hosts
    if due == "start":
        launcher.netns.set_link(host, up=False)
        launcher.partitioned = {"host": host, "t_s": now_s, "healed_s": None}
        launcher.log_event(now_s, "partition", host=host)
    elif due == "end":
        launcher.netns.set_link(host, up=True)
        launcher.partitioned["healed_s"] = now_s
        launcher.log_event(now_s, "partition_healed", host=host)


def _restart_follower(launcher, now_s: float, due) -> None:
    if due == "start":
        leader = launcher.current_leader()
        live = [i for i in launcher.agents if i not in launcher.dead and i != leader]
        if not live:
            return
        victim = max(live)
        launcher.agents[victim].signal(signal.SIGKILL)
        with contextlib.suppress(subprocess.TimeoutExpired):
            launcher.agents[victim].popen.wait(timeout=5.0)
        launcher.dead.add(victim)
        launcher.restarted = {"agent": victim, "killed_s": now_s, "started_s": None}
        launcher.log_event(now_s, "follower_killed", agent=victim)
    elif due == "end":
        victim = launcher.restarted["agent"]
        launcher.agents[victim].close_pipes()
        # the epoch on the command line: the agent starts at the current mission time
        host = launcher.agent_host(victim)
        argv = agent_argv(launcher.opts, victim, launcher.swarm, launcher._endpoint_of(host))
        argv[argv.index("--epoch") + 1] = repr(launcher.epoch_unix_s)
        last = launcher.latest.get(victim)
        if last is not None:  # its airframe held where the dead process left it
            pose = (last["x"], last["y"], last["z"], last["yaw"])
            argv.append(f"--start-pose={start_pose_text(pose)}")  # '=': X may be negative
        launcher.agents[victim] = launcher._popen(f"agent{victim}-restarted", argv, host=host)
        launcher.dead.discard(victim)
        launcher.restarted["started_s"] = now_s
        launcher.log_event(
            now_s, "follower_restarted", agent=victim, pid=launcher.agents[victim].pid
        )
