"""Chaos while flying: the faults a launcher injects into a running team of processes.

``apply(launcher, now_s)`` runs from the launcher's watch loop. The schedule is in its
``SwarmOptions``: ``stop_leader_s`` (SIGSTOP the current leader, then SIGCONT it),
``router_outage_s`` (SIGKILL the router, then start it again on the same endpoint),
``restart_follower_s`` (SIGKILL a follower, then start it again at the current mission time).
What happened is kept on the launcher (``stopped_leader``, ``router_down``, ``restarted``) and
written to ``events.jsonl``.
"""

from __future__ import annotations

import contextlib
import signal
import subprocess

from swarm.children import agent_argv

__all__ = ["apply"]


def apply(launcher, now_s: float) -> None:
    """Run the faults due by ``now_s`` on ``launcher`` (a ``SwarmLauncher``)."""
    o = launcher.opts
    if o.stop_leader_s is not None:
        t_stop, t_cont = o.stop_leader_s
        if launcher.stopped_leader is None and now_s >= t_stop:
            victim = launcher.current_leader()
            launcher.agents[victim].signal(signal.SIGSTOP)
            launcher.stopped_leader = {"agent": victim, "t_s": now_s, "resumed_s": None}
            launcher.log_event(now_s, "sigstop", agent=victim)
        elif (
            launcher.stopped_leader is not None
            and launcher.stopped_leader["resumed_s"] is None
            and now_s >= t_cont
        ):
            victim = launcher.stopped_leader["agent"]
            launcher.agents[victim].signal(signal.SIGCONT)
            launcher.stopped_leader["resumed_s"] = now_s
            launcher.log_event(now_s, "sigcont", agent=victim)
    if o.router_outage_s is not None and launcher.router is not None:
        t_down, t_up = o.router_outage_s
        if launcher.router_down is None and now_s >= t_down:
            launcher.router.signal(signal.SIGKILL)
            with contextlib.suppress(subprocess.TimeoutExpired):
                launcher.router.popen.wait(timeout=5.0)
            launcher.router_down = {"t_s": now_s, "up_s": None}
            launcher.log_event(now_s, "router_killed", pid=launcher.router.pid)
        elif (
            launcher.router_down is not None
            and launcher.router_down["up_s"] is None
            and now_s >= t_up
        ):
            launcher.router.close_pipes()
            launcher.router = launcher._spawn_router(name="router-restarted")
            launcher.router_down["up_s"] = launcher.mission_now_s()
            launcher.log_event(
                launcher.router_down["up_s"], "router_restarted", pid=launcher.router.pid
            )

    if o.restart_follower_s is not None:
        _restart_follower(launcher, now_s, *o.restart_follower_s)
    if o.partition_s is not None and launcher.netns is not None:
        _partition(launcher, now_s, *o.partition_s)


def _partition(launcher, now_s: float, t_cut: float, t_heal: float) -> None:
    host = launcher.placement.n_hosts
    if launcher.partitioned is None and now_s >= t_cut:
        launcher.netns.set_link(host, up=False)
        launcher.partitioned = {"host": host, "t_s": now_s, "healed_s": None}
        launcher.log_event(now_s, "partition", host=host)
    elif (
        launcher.partitioned is not None
        and launcher.partitioned["healed_s"] is None
        and now_s >= t_heal
    ):
        launcher.netns.set_link(host, up=True)
        launcher.partitioned["healed_s"] = now_s
        launcher.log_event(now_s, "partition_healed", host=host)


def _restart_follower(launcher, now_s: float, t_kill: float, t_start: float) -> None:
    if launcher.restarted is None and now_s >= t_kill:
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
    elif (
        launcher.restarted is not None
        and launcher.restarted["started_s"] is None
        and now_s >= t_start
    ):
        victim = launcher.restarted["agent"]
        launcher.agents[victim].close_pipes()
        # the epoch on the command line: the agent starts at the current mission time
        host = launcher.agent_host(victim)
        argv = agent_argv(launcher.opts, victim, launcher.swarm, launcher._endpoint_of(host))
        argv[argv.index("--epoch") + 1] = repr(launcher.epoch_unix_s)
        launcher.agents[victim] = launcher._popen(f"agent{victim}-restarted", argv, host=host)
        launcher.dead.discard(victim)
        launcher.restarted["started_s"] = now_s
        launcher.log_event(
            now_s, "follower_restarted", agent=victim, pid=launcher.agents[victim].pid
        )
