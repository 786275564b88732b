"""Start a router and N agent processes, watch them, stop them cleanly: ``emberline swarm``.

Process model: the router and each agent are separate processes started with ``subprocess``
(never a fork of a process holding a Zenoh session), each in its own session/process group
so that a terminal's Ctrl-C reaches only the launcher, which then stops everyone in order.
Children also die with the launcher (``PR_SET_PDEATHSIG`` plus a parent-pid check). With
``ground_argv`` an ``emberline ground`` bridge runs beside the team as one more child.

Start-up handshake (out of band, over the children's stdio): each agent prints ``ready``
once its runtime is built; when all are ready (bounded wait) the launcher writes the mission
epoch (Unix seconds, a moment in the near future) to every agent's stdin, so all of them
start mission time t = 0 together however long the imports took.

Everything the launcher reports comes from the truth channel (``truth/...`` keys, never
impaired): the runtimes' records and events, the agents' transport reports and final counters.
Records and events are appended to ``truth.jsonl`` and ``events.jsonl`` as they arrive (one
JSON object a line, flushed), so a launcher that dies mid-mission loses nothing recorded; only
the latest record per agent (for the live status) stays in memory, and ``finish`` reads the
files back to summarize.
"""

from __future__ import annotations

import contextlib
import json
import os
import select
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from ground.recording import mission_s, s_to_ns
from swarm import chaos
from swarm.children import Child, agent_argv, ground_argv, read_line
from swarm.firemap_figures import observer_for
from swarm.records import (
    JsonlSink,
    TeeSink,
    apply_final_counters,
    read_jsonl,
    rewrite_jsonl,
    summarize_processes,
)
from transport.router import free_tcp_endpoint

__all__ = ["LaunchError", "SwarmLauncher", "SwarmOptions"]

_READY_TIMEOUT_S = 30.0
_READY_PER_AGENT_S = 4.0
_EPOCH_MARGIN_S = 1.0
_STOP_TIMEOUT_S = 8.0


class LaunchError(RuntimeError):
    """A child process failed to start or to become ready (the message says which)."""


@dataclass(frozen=True)
class SwarmOptions:
    """One process-based mission (``emberline swarm`` flags)."""

    n_agents: int = 4
    scenario: str = "wind-driven"
    seed: int = 0
    duration_s: float = 60.0
    kill_leader_at_s: float | None = None
    #: Chaos: SIGSTOP the current leader at the first mission time, SIGCONT it at the second.
    stop_leader_s: tuple[float, float] | None = None
    #: Chaos: SIGKILL the router at the first mission time, start it again (same endpoint) at
    #: the second.
    router_outage_s: tuple[float, float] | None = None
    #: Chaos: SIGKILL a follower (the highest id that does not lead) at the first mission
    #: time, start it again at the second (it joins mid-mission at that mission time).
    restart_follower_s: tuple[float, float] | None = None
    #: Chaos: clock skew, s: agent 0 on the true clock, odd ids this far ahead, even ids behind.
    clock_skew_s: float = 0.0
    #: Spread the team over this many network-namespace "hosts" (``swarm.hosts``; root), a
    #: router per host, joined router to router (None: one host).
    hosts: int | None = None
    #: Chaos, with ``hosts``: cut the last host off the others at the first mission time and
    #: join it again at the second.
    partition_s: tuple[float, float] | None = None
    #: Scenario knobs (``--set``) every agent's world is built with.
    scenario_overrides: tuple[tuple[str, object], ...] = ()
    link: str | None = None
    beacon_hz: float = 5.0
    guidance_hz: float = 2.0
    formation: str = "offset"
    out_dir: str | None = None
    swarm: str | None = None
    router_listen: str | None = None
    status_period_s: float = 0.5
    #: "client": every agent talks through the router; "peer": agents also listen on loopback
    #: and connect to each other directly (the router only introduces them).
    zenoh_mode: str = "client"
    #: Agents that build perception before t = 0 ("all", "leader", "none"); "auto": all of
    #: them when a leader kill is planned or the team is small (fast handover), else the
    #: starting leader only (each warm agent holds ~140 MB more).
    warm_perception: str = "auto"
    #: File holding the swarm's authentication secret (``--key-file``), passed to every agent.
    key_file: str | None = None
    #: Key directory (``--tls``): mutual TLS on every link, the router enforcing access rules.
    tls_dir: str | None = None
    #: Extra ``emberline router`` arguments (e.g. ``("--no-rate-limit",)``).
    router_args: tuple[str, ...] = ()
    agent_args: tuple[str, ...] = ()
    #: ``emberline ground`` output arguments: a bridge starts beside the team (None: none)
    ground_argv: tuple[str, ...] | None = None
    #: write ``out_dir/mission.mcap`` (``swarm.recorder``)
    record: bool = True
    #: the leader's thermal and RGB frames in the recording, Hz (0: none)
    record_frames_hz: float = 0.0


class SwarmLauncher:
    """Run one mission as processes. ``run()`` returns the summary; ``stop()`` is idempotent.

    Parameters
    ----------
    options : SwarmOptions
    status : callable(str) or None
        Receives the live status line about every ``status_period_s`` (the CLI prints it).
    """

    def __init__(self, options: SwarmOptions, *, status=None) -> None:
        self.opts = options
        self.status = status
        self.swarm = options.swarm or f"swarm{os.getpid()}"
        if options.tls_dir is not None:
            from transport.pki import read_manifest

            # the router's access rules are written for the key directory's swarm
            self.swarm = read_manifest(options.tls_dir)["swarm"]
        self.endpoint = options.router_listen or free_tcp_endpoint()
        if options.tls_dir is not None:
            from transport.tls import tls_endpoint

            self.endpoint = tls_endpoint(self.endpoint)
        self.out_dir = Path(options.out_dir or f"runs/swarm-{time.strftime('%Y%m%d-%H%M%S')}")
        self.router: Child | None = None
        self.site_routers: list[Child] = []  # with hosts: the routers of hosts 2..n
        self.netns = None
        self.placement = None
        self.partitioned: dict | None = None  # chaos: the cut-off host
        if options.hosts:
            from swarm.hosts import NetnsHosts, plan

            self.placement = plan(options.hosts, options.n_agents)
            self.netns = NetnsHosts(options.hosts)
            # this process (the recorder) sits in the root namespace, on the bridge
            self.endpoint = self.placement.router_endpoint(1)
        self.ground: Child | None = None
        self.agents: dict[int, Child] = {}
        self.bus = None
        self.epoch_unix_s: float | None = None
        self.truth_log = JsonlSink(self.out_dir / "truth.jsonl")
        self.event_log = TeeSink(JsonlSink(self.out_dir / "events.jsonl"))
        self.recorder = None  # the flight recorder, from mission t = 0 (start)
        self.latest: dict[int, dict] = {}
        self.finals: dict[int, dict] = {}
        self.bus_reports: dict[int, dict] = {}
        self.transport_latency_ms: list[float] = []
        self.killed: dict | None = None
        self.stopped_leader: dict | None = None  # chaos: the SIGSTOPped leader
        self.router_down: dict | None = None  # chaos: the router's outage
        self.restarted: dict | None = None  # chaos: the killed and restarted follower
        self.observer = None  # the fire map's figures, once the world is built (start)
        self.dead: set[int] = set()
        self._stopped = False
        self._logs = []

    # -- lifecycle ------------------------------------------------------------------------

    def start(self) -> None:
        """Start the router and the agents; return once mission time is about to start."""
        self.out_dir.mkdir(parents=True, exist_ok=True)
        if self.netns is not None:
            self.netns.__enter__()
            self.router = self._spawn_router(host=1)
            self.site_routers = [
                self._spawn_router(name=f"router{h}", host=h)
                for h in range(2, self.placement.n_hosts + 1)
            ]
        else:
            self.router = self._spawn_router()
        if self.opts.ground_argv is not None:
            host = None if self.placement is None else self.placement.ground_host
            argv = ground_argv(self.opts, self.swarm, self._endpoint_of(host))
            self.ground = self._popen("ground", argv, host=host)
        for i in range(self.opts.n_agents):
            self.agents[i] = self._spawn_agent(i)
        # Open our own session only now: nothing is forked after a Zenoh session exists here.
        from transport.zenoh_bus import ZenohBus

        tls = None
        if self.opts.tls_dir is not None:
            from transport.pki import RECORDER
            from transport.tls import identity

            tls = identity(self.opts.tls_dir, RECORDER)
        self.bus = ZenohBus(
            255,
            self.swarm,
            connect=[self.endpoint],
            mode="client",
            tls=tls,
            # truth, and the radio as a ground station with a perfect link hears it (the
            # fire map's figures)
            subscriptions=("truth/**", "guidance", "state/*"),
            capacity=65536,
            liveliness=False,
        )
        self._await_ready()
        self.observer = observer_for(
            self.opts.scenario, self.opts.seed, self.opts.key_file, self.opts.scenario_overrides
        )
        self.epoch_unix_s = time.time() + _EPOCH_MARGIN_S
        if self.opts.record:
            self._open_recorder()
        else:  # not another mission's recording beside this summary
            from swarm.recorder import remove_recording

            remove_recording(self.out_dir)
        for child in self.agents.values():
            with contextlib.suppress(BrokenPipeError, OSError):
                child.popen.stdin.write(f"{self.epoch_unix_s!r}\n".encode())
                child.popen.stdin.flush()

    def _open_recorder(self) -> None:
        from swarm.recorder import open_mission_recorder

        o = self.opts
        self.recorder = open_mission_recorder(
            self.out_dir,
            "processes",
            o,
            self.observer.world,
            base_ns=round(self.epoch_unix_s * 1e9),
            frames_hz=o.record_frames_hz,
            link=o.link,
            swarm=self.swarm,
            signed=o.key_file is not None or o.tls_dir is not None,
            epoch_unix_s=self.epoch_unix_s,
        )
        self.event_log.also = self.recorder.event

    def _finish_recording(self) -> None:
        """The recording's outcome and footer (after the children have exited)."""
        if self.recorder is None or self.recorder.closed:
            return
        self.event_log.also = None
        outcome = {"kill": self.killed, "pids": self.pids(), "clean_exit": self.clean_exit()}
        self.recorder.finish(outcome)

    def run(self) -> dict:
        """Start (if needed), run the mission to its end, stop, write outputs; the summary."""
        try:
            if self.epoch_unix_s is None:
                self.start()
            self.watch()
        finally:
            self.stop()
        return self.finish()

    def mission_now_s(self) -> float:
        return time.time() - (self.epoch_unix_s or time.time())

    def stop(self) -> None:
        """Stop agents (SIGTERM, then SIGKILL after a bounded wait), then the router."""
        if self._stopped:
            return
        self._stopped = True
        try:
            if self.stopped_leader is not None and self.stopped_leader["resumed_s"] is None:
                # a stopped process cannot act on SIGTERM: let it run again first
                self.agents[self.stopped_leader["agent"]].signal(signal.SIGCONT)
            live = [c for c in self.agents.values() if c.alive()]
            for child in live:
                child.signal(signal.SIGTERM)
            deadline = time.monotonic() + _STOP_TIMEOUT_S
            while any(c.alive() for c in live) and time.monotonic() < deadline:
                self._drain(0.05)
            self._drain(0.0)
            for child in live:
                if child.alive():
                    child.signal(signal.SIGKILL)
            for child in self.agents.values():
                with contextlib.suppress(subprocess.TimeoutExpired):
                    child.popen.wait(timeout=5.0)
            # A final report may still be in flight from the last agent to exit.
            end = time.monotonic() + 0.5
            while len(self.finals) < len(self.agents) - len(self.dead) and time.monotonic() < end:
                self._drain(0.05)
            if self.bus is not None:
                self.bus.close()
            others = [c for c in (self.ground, *self.site_routers, self.router) if c is not None]
            for child in others:  # the bridge, then the router everyone talks through
                child.terminate(5.0)
            for child in [*self.agents.values(), *others]:
                child.close_pipes()
            for f in self._logs:
                f.close()
            self.truth_log.close()
            self.event_log.close()
        finally:  # a second Ctrl-C during the teardown still leaves a finalised recording
            self._finish_recording()
        if self.netns is not None:
            self.netns.close()

    def clean_exit(self) -> dict[str, int | None]:
        return {str(i): self.agents[i].popen.returncode for i in sorted(self.agents)}

    def pids(self) -> dict[str, int]:
        out = {f"agent{i}": c.pid for i, c in self.agents.items()}
        if self.router is not None:
            out["router"] = self.router.pid
        if self.ground is not None:
            out["ground"] = self.ground.pid
        return out

    # -- children -------------------------------------------------------------------------

    def _log_file(self, name: str):
        logs = self.out_dir / "logs"
        logs.mkdir(exist_ok=True)
        f = open(logs / f"{name}.log", "wb")  # noqa: SIM115 (closed in stop)
        self._logs.append(f)
        return f

    def _endpoint_of(self, host: int | None) -> str:
        return self.endpoint if host is None else self.placement.router_endpoint(host)

    def _popen(self, name: str, argv: list[str], host: int | None = None) -> Child:
        cmd = [sys.executable, "-m", "emberline", *argv, "--parent-pid", str(os.getpid())]
        if host is not None:
            cmd = [*self.netns.exec_prefix(host), *cmd]
        env = dict(os.environ)
        # N processes share a few cores: per-process BLAS thread pools only oversubscribe them.
        for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
            env.setdefault(var, "1")
        popen = subprocess.Popen(
            cmd,
            env=env,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=self._log_file(name),
            start_new_session=True,
            close_fds=True,
        )
        return Child(name, popen)

    def _spawn_router(self, name: str = "router", host: int | None = None) -> Child:
        from transport.router import READY_PREFIX

        endpoint = self._endpoint_of(host)
        argv = ["router", "--listen", endpoint, "--agents", str(self.opts.n_agents)]
        if host is not None:
            for other in self.placement.router_connects(host):
                argv += ["--connect", other]
        if self.opts.tls_dir is not None:
            argv += ["--tls", self.opts.tls_dir]
        child = self._popen(name, [*argv, *self.opts.router_args], host=host)
        line = read_line(child, 20.0)
        if not line.startswith(READY_PREFIX):
            child.signal(signal.SIGKILL)
            raise LaunchError(
                f"the router on {endpoint} did not start (see {self.out_dir}/logs/{name}.log)"
            )
        return child

    def agent_host(self, agent_id: int) -> int | None:
        return None if self.placement is None else self.placement.agent_host[agent_id]

    def _spawn_agent(self, agent_id: int) -> Child:
        host = self.agent_host(agent_id)
        argv = agent_argv(self.opts, agent_id, self.swarm, self._endpoint_of(host))
        return self._popen(f"agent{agent_id}", argv, host=host)

    def _await_ready(self) -> None:
        timeout_s = _READY_TIMEOUT_S + _READY_PER_AGENT_S * self.opts.n_agents
        deadline = time.monotonic() + timeout_s
        waiting = dict(self.agents)
        while waiting:
            remaining = deadline - time.monotonic()
            dead = [i for i, c in waiting.items() if not c.alive()]
            if dead or remaining <= 0:
                what = f"agent {dead[0]} exited" if dead else f"agents {sorted(waiting)} not ready"
                raise LaunchError(
                    f"{what} during start-up ({timeout_s:.0f} s allowed; see {self.out_dir}/logs)"
                )
            streams = {c.popen.stdout: i for i, c in waiting.items()}
            readable, _, _ = select.select(list(streams), [], [], min(0.2, remaining))
            for stream in readable:
                i = streams[stream]
                line = stream.readline().decode(errors="replace").strip()
                if line == "ready":
                    del waiting[i]
            self._drain(0.0)

    # -- the watch loop -------------------------------------------------------------------

    def watch(self) -> None:
        """Run the mission to its end: leader kill, crash detection, status, truth collection."""
        o = self.opts
        next_status = 0.0
        while True:
            now = self.mission_now_s()
            if now >= o.duration_s:
                break
            if o.kill_leader_at_s is not None and self.killed is None and now >= o.kill_leader_at_s:
                self._kill_leader(now)
            chaos.apply(self, now)
            for i, child in self.agents.items():
                if i not in self.dead and not child.alive():
                    self.dead.add(i)
                    code = child.popen.returncode
                    self.event_log.write(
                        {"t_s": round(now, 3), "agent": i, "kind": "exited", "code": code}
                    )
            if self.status is not None and now >= next_status:
                next_status = now + o.status_period_s
                self.status(self.status_line(now))
            self._drain(min(0.05, max(0.0, o.duration_s - now)))

    def status_line(self, now_s: float) -> str:
        from swarm.status import format_status

        return format_status(
            now_s, self.opts.duration_s, self.latest, self.opts.n_agents, sorted(self.dead)
        )

    def current_leader(self) -> int:
        """The live agent that leads by the latest truth (highest term), else the lowest live id."""
        leaders = [
            (rec.get("term", 0), -i)
            for i, rec in self.latest.items()
            if rec.get("role") == "leader" and i not in self.dead
        ]
        if leaders:
            return -max(leaders)[1]
        return min(i for i in self.agents if i not in self.dead)

    def log_event(self, now_s: float, kind: str, **fields) -> None:
        """Write one event (``t_s``, ``kind``, fields) to events.jsonl."""
        self.event_log.write({"t_s": round(now_s, 3), "kind": kind, **fields})

    def _kill_leader(self, now_s: float) -> None:
        victim = self.current_leader()
        self.agents[victim].signal(signal.SIGKILL)
        self.killed = {"t_s": now_s, "agent": victim}
        self.dead.add(victim)
        self.event_log.write(
            {
                "t_s": round(now_s, 3),
                "agent": victim,
                "kind": "killed",
                "pid": self.agents[victim].pid,
            }
        )

    def _drain(self, wait_s: float) -> None:
        if self.bus is None or self.bus.closed:
            return
        if wait_s > 0:
            self.bus.wait(wait_s)
        now = self.mission_now_s()
        # the time as the recording holds it (to the ns), so that a report rebuilds the map
        t_heard = mission_s(s_to_ns(now), 0)
        rec = self.recorder
        for key, sender, payload in self.bus.receive(now):
            if not key.startswith("truth/"):
                if self.observer is not None and self.epoch_unix_s is not None:
                    self.observer.offer(key, sender, payload, t_heard)
                    if rec is not None:
                        rec.radio(key, sender, payload, t_heard)
                continue
            try:
                obj = json.loads(payload)
            except ValueError:
                continue
            parts = key.split("/")
            if len(parts) == 2:
                self.truth_log.write(obj)
                self.latest[sender] = obj
                if rec is not None:
                    rec.truth(payload, obj)
            elif parts[2] == "events":
                for event in obj if isinstance(obj, list) else [obj]:
                    self.event_log.write(event)
            elif parts[2] == "bus":
                self.bus_reports[sender] = obj
                self.transport_latency_ms.extend(obj.get("guidance_latency_ms", []))
                if rec is not None:
                    rec.report(sender, "bus", obj, now)
            elif parts[2] == "final":
                self.finals[sender] = obj
                if rec is not None:
                    rec.report(sender, "final", obj, now)
                if obj.get("error"):
                    t_s = round(self.mission_now_s(), 3)
                    crash = {"t_s": t_s, "agent": sender, "kind": "crashed", "error": obj["error"]}
                    self.event_log.write(crash)
                self.transport_latency_ms.extend(obj.get("guidance_latency_ms", []))
        if rec is not None:
            rec.tick(now)

    # -- outputs --------------------------------------------------------------------------

    def truth_records(self) -> list[dict]:
        """Every truth record received so far (read back from ``truth.jsonl``)."""
        return read_jsonl(self.truth_log.path)

    def finish(self) -> dict:
        """Summarize with ``swarm.report`` and write summary.json, events.jsonl, tracks.png.

        truth.jsonl is rewritten (atomically) with the clean-exit counters on each agent's last
        record; until then it holds the records exactly as they arrived.
        """
        import sim
        from swarm.report import write_outputs

        o = self.opts
        self.truth_log.close()
        self.event_log.close()
        truth = self.truth_records()
        events = read_jsonl(self.event_log.path)
        apply_final_counters(truth, self.finals)
        scenario = sim.scenario(o.scenario, seed=o.seed, **dict(o.scenario_overrides))
        world = sim.World(scenario, o.seed) if self.observer is None else self.observer.world
        summary = summarize_processes(
            truth,
            events,
            {**self.bus_reports, **self.finals},
            self.transport_latency_ms,
            scenario,
            o.seed,
            world=world,
            formation=o.formation,
            link=o.link,
            beacon_hz=o.beacon_hz,
            guidance_hz=o.guidance_hz,
            pids=self.pids(),
            clean_exit=self.clean_exit(),
            kill=self.killed,
            observer=self.observer,
        )
        write_outputs(self.out_dir, summary, events, truth, world)
        rewrite_jsonl(self.truth_log.path, truth)
        return summary
