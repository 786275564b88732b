"""Run a whole mission in one process on simulated time, faster than real time.

``run_mission(MissionConfig(...))`` builds N ``AgentRuntime`` objects on one ``MemoryNetwork``
and steps them on a fixed simulated-time grid (the physics rate). Within one instant the
runner delivers what was just published and lets the receivers react at the same instant
(a few passes at most), so the in-memory bus adds no latency of its own: latency, loss and
jitter come only from the ``netem`` link spec. Truth telemetry is collected directly from
every runtime's output (it is out-of-band and never impaired).

Killing the leader at ``kill_leader_at_s`` stops stepping the agent that leads at that time
and closes its endpoint, which (with ``liveliness=True``) the others see as a liveliness loss,
as Zenoh would report it.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

from ground.bridge import GROUND_ID
from ground.recording import mission_s, s_to_ns
from swarm.config import AgentConfig
from swarm.firemap_figures import FireMapObserver, leader_path_m
from swarm.report import summarize, write_outputs
from swarm.runtime import AgentRuntime
from transport.memory import MemoryNetwork

__all__ = ["MissionConfig", "MissionError", "run_mission"]


class MissionError(ValueError):
    """A MissionConfig field is out of range (the message names it)."""


@dataclass(frozen=True)
class MissionConfig:
    """One mission: team, scenario, radio, timing. Every agent gets the same AgentConfig
    except its id (plus ``per_agent`` overrides, e.g. a battery drop for one agent)."""

    n_agents: int = 4
    scenario: str = "wind-driven"
    seed: int = 0
    duration_s: float = 60.0
    kill_leader_at_s: float | None = None
    link_spec: object | None = None  # netem.LinkSpec, a spec string, or None (perfect)
    guidance_hz: float = 2.0
    beacon_hz: float = 5.0
    formation: str = "offset"
    out_dir: str | None = None
    camera_hz: float = 9.0
    byte_budget: int = 250
    key: object | None = None
    swarm: str = "inproc"
    liveliness: bool = True
    physics_hz: float = 25.0
    tau_max_s: float = 30.0
    pipeline_mode: str = "fusion"
    scenario_overrides: tuple[tuple[str, object], ...] = ()
    agent_overrides: tuple[tuple[str, object], ...] = ()
    per_agent: tuple[tuple[int, tuple[tuple[str, object], ...]], ...] = ()
    progress_every_s: float = 1.0
    #: write ``out_dir/mission.mcap`` (``swarm.recorder``) when there is an ``out_dir``
    record: bool = True
    #: the leader's thermal and RGB frames in the recording, Hz (0: none)
    record_frames_hz: float = 0.0

    def __post_init__(self) -> None:
        if not 1 <= self.n_agents <= 254:
            raise MissionError(f"MissionConfig.n_agents={self.n_agents} must be in 1..254")
        if not self.duration_s > 0:
            raise MissionError(f"MissionConfig.duration_s={self.duration_s} must be > 0")
        if self.kill_leader_at_s is not None and not 0 <= self.kill_leader_at_s <= self.duration_s:
            raise MissionError(
                f"MissionConfig.kill_leader_at_s={self.kill_leader_at_s} must be in "
                f"[0, duration_s={self.duration_s}]"
            )

    def agent_config(self, agent_id: int) -> AgentConfig:
        base = AgentConfig(
            agent_id=agent_id,
            n_agents=self.n_agents,
            swarm=self.swarm,
            scenario=self.scenario,
            seed=self.seed,
            guidance_hz=self.guidance_hz,
            beacon_hz=self.beacon_hz,
            formation=self.formation,
            byte_budget=self.byte_budget,
            key=self.key,
            camera_hz=self.camera_hz,
            physics_hz=self.physics_hz,
            tau_max_s=self.tau_max_s,
            pipeline_mode=self.pipeline_mode,
            scenario_overrides=self.scenario_overrides,
        )
        over = dict(self.agent_overrides)
        over.update(dict(dict(self.per_agent).get(agent_id, ())))
        return replace(base, **over) if over else base


@dataclass
class MissionResult:
    """Everything a mission produced (``run_mission`` returns ``summary``; tests use this)."""

    summary: dict
    truth: list[dict] = field(default_factory=list)
    events: list[dict] = field(default_factory=list)
    runtimes: dict[int, AgentRuntime] = field(default_factory=dict)
    #: the ground station's picture of the mission (None without the real sim)
    observer: FireMapObserver | None = None


def run_mission(
    config: MissionConfig,
    *,
    progress: Callable[[dict], None] | None = None,
    sim_api=None,
    perception_factory=None,
    return_result: bool = False,
):
    """Run ``config`` to the end; return the summary dict (or a ``MissionResult``).

    Parameters
    ----------
    progress : callable, optional
        Called about every ``config.progress_every_s`` simulated seconds with a status dict
        ``{"t_s", "duration_s", "agents": [{"id", "role", "mode", "term", "leader",
        "guidance_age_s", "alive", "x", "y", "target"}]}`` (``x``, ``y``, ``target`` from the
        agent's latest truth record, None before its first).
    sim_api, perception_factory :
        Stand-ins for tests (see ``AgentRuntime``); missions use the real sim and pipeline.
    """
    net = MemoryNetwork(config.link_spec, seed=config.seed)
    runtimes: dict[int, AgentRuntime] = {}
    buses = {}
    world = None
    for i in range(config.n_agents):
        runtimes[i] = AgentRuntime(
            config.agent_config(i),
            0.0,
            sim_api=sim_api,
            perception_factory=perception_factory,
            world=world,
        )
        world = runtimes[i].world
        buses[i] = net.attach(i, receive_truth=False)
    # A ground station on the radio (impaired like every receiver) merges the views into a
    # fire map: the mission's coverage figures (only with the real sim, which has truth).
    observer = None
    if hasattr(world, "truth_mask_world"):
        observer = FireMapObserver(world, key=config.key)
        ground_bus = net.attach(GROUND_ID, receive_truth=False)
    for b in buses.values():
        b.peer_events()  # everyone was there from the start: no "found" events at t = 0
    recorder = None
    if config.record and config.out_dir is not None and observer is not None:
        recorder = open_inproc_recorder(config, world)
    elif config.out_dir is not None:  # not another mission's recording beside this summary
        from swarm.recorder import remove_recording

        remove_recording(config.out_dir)
    truth: list[dict] = []
    events: list[dict] = []
    dt = 1.0 / config.physics_hz
    n_steps = round(config.duration_s / dt)
    killed: dict | None = None
    next_progress = 0.0
    latest_truth: dict[int, dict] = {}
    n_seen = 0
    # Ctrl-C or SIGTERM (raised as KeyboardInterrupt by the CLI) ends the loop early: the
    # summary then covers what was recorded, with ``interrupted_at_s``.
    interrupted_at_s = None
    t = 0.0
    try:
        for k in range(n_steps + 1):
            t = k * dt
            net.set_time(t)
            if (
                config.kill_leader_at_s is not None
                and killed is None
                and t >= config.kill_leader_at_s - 1e-9
            ):
                leaders = sorted(i for i, rt in runtimes.items() if rt.agent.is_leader)
                if leaders:
                    victim = leaders[0]
                    killed = {"t_s": t, "agent": victim}
                    events.append({"t_s": round(t, 3), "agent": victim, "kind": "killed"})
                    if recorder is not None:
                        recorder.event(events[-1])
                    rt = runtimes.pop(victim)
                    bus = buses.pop(victim)
                    if config.liveliness:
                        bus.close()
                    else:
                        bus.close_silently()
                    del rt
            # Step everyone at t, then let receivers react at the same t until quiet.
            for _pass in range(4):
                published = False
                for i, rt in runtimes.items():
                    bus = buses[i]
                    deliveries = bus.receive(t)
                    pe = bus.peer_events()
                    if _pass > 0 and not deliveries and not pe:
                        continue
                    # Publish the step's messages before the camera frame runs (as the agent
                    # process does), then perceive at the same simulated instant.
                    out = rt.step(t, deliveries, pe, perceive=False)
                    published |= _emit(out, bus, t, truth, events, recorder, i)
                    published |= _emit(rt.perceive(t), bus, t, truth, events, recorder, i)
                if not published:
                    break
            if observer is not None:
                # the time as the recording holds it (to the ns), so a report rebuilds it
                t_heard = mission_s(s_to_ns(t), 0)
                for key, sender, payload in ground_bus.receive(t):
                    observer.offer(key, sender, payload, t_heard)
                    if recorder is not None:
                        recorder.radio(key, sender, payload, t_heard, heard=True)
            if recorder is not None:
                recorder.tick(t)
            if progress is not None and t >= next_progress:
                next_progress += config.progress_every_s
                for rec in truth[n_seen:]:
                    latest_truth[int(rec["id"])] = rec
                n_seen = len(truth)
                progress(_status(t, config, runtimes, killed, latest_truth))
    except KeyboardInterrupt:
        interrupted_at_s = round(t, 3)
    except BaseException:
        if recorder is not None:  # what was recorded stays readable
            recorder.finish({"error": True})
        raise
    if recorder is not None:
        recorder.finish(
            {
                "t_end_s": t,
                "kill": killed,
                "interrupted_at_s": interrupted_at_s,
                "link_stats": net.link_stats() if config.link_spec is not None else None,
            }
        )
    world = None
    scenario = None
    any_rt = next(iter(runtimes.values()), None)
    if any_rt is not None:
        world, scenario = any_rt.world, any_rt.scenario
    summary = summarize_inproc(
        truth,
        events,
        scenario if scenario is not None else config.scenario,
        config.seed,
        world=world if sim_api is None or hasattr(world, "truth_mask_world") else None,
        formation=config.formation,
        link=_link_text(config.link_spec),
        beacon_hz=config.beacon_hz,
        guidance_hz=config.guidance_hz,
        link_stats=net.link_stats() if config.link_spec is not None else None,
        kill=killed,
        interrupted_at_s=interrupted_at_s,
        observer=observer,
        t_end_s=t,
    )
    if config.out_dir is not None and world is not None:
        write_outputs(config.out_dir, summary, events, truth, world)
    if return_result:
        return MissionResult(summary, truth, events, dict(runtimes), observer)
    return summary


def summarize_inproc(
    truth: list[dict],
    events: list[dict],
    scenario,
    seed: int,
    *,
    world,
    formation: str,
    link: str,
    beacon_hz: float,
    guidance_hz: float,
    link_stats: dict | None,
    kill: dict | None,
    interrupted_at_s: float | None,
    observer: FireMapObserver | None,
    t_end_s: float,
) -> dict:
    """An in-process mission's summary.json (``run_mission`` and ``emberline report`` both
    call it, the second with what the recording holds)."""
    summary = summarize(
        truth,
        events,
        scenario,
        seed,
        world=world,
        formation=formation,
        link_stats=link_stats,
        kill=kill,
        extra={
            "transport": "inproc",
            "link": link,
            "beacon_hz": beacon_hz,
            "guidance_hz": guidance_hz,
            **_transport_figures(truth),
            **({} if interrupted_at_s is None else {"interrupted_at_s": interrupted_at_s}),
        },
    )
    # On simulated time a frame is handled at the step it falls due in: receive − stamp is
    # the step, not a latency. The figure is not measured here (the link's delay is its spec).
    summary["guidance_latency_ms"] = None
    if observer is not None:
        summary["fire_map"] = observer.figures(t_end_s, leader_path_m(summary))
    return summary


def _transport_figures(truth: list[dict]) -> dict:
    """The process mode's transport figures, as far as they exist on one simulated bus: each
    follower's guidance loss; no Zenoh, so no Zenoh latency, bus counters or processes."""
    from swarm.status import guidance_loss

    losses = guidance_loss(truth)
    return {
        "transport_latency_ms": None,
        "guidance_loss": {str(k): round(v, 5) for k, v in sorted(losses.items())},
        "guidance_loss_max": max(losses.values()) if losses else None,
        "bus": {},
        "transport_lost": 0,
        "pids": {},
        "clean_exit": {},
    }


def _emit(out, bus, t: float, truth: list[dict], events: list[dict], recorder, sender) -> bool:
    """Publish one StepOutput's messages at ``t``, collect its truth and events (and record
    them); True when anything went on the bus."""
    published = False
    for key, payload in out.publish:
        if key.startswith("truth/"):
            truth.append(json.loads(payload))
            if recorder is not None:
                recorder.truth(payload, truth[-1])
        else:
            bus.publish(key, payload, t)
            published = True
            if recorder is not None:
                recorder.radio(key, sender, payload, t)
    events.extend(out.events)
    if recorder is not None:
        for e in out.events:
            recorder.event(e)
    return published


def open_inproc_recorder(config: MissionConfig, world):
    """The recorder of an in-process mission: ``out_dir/mission.mcap``, on simulated time."""
    from swarm.recorder import open_mission_recorder

    return open_mission_recorder(
        config.out_dir,
        "inproc",
        config,
        world,
        # simulated t = 0 stamped at the run's wall-clock start: a viewer shows a real date
        base_ns=time.time_ns(),
        frames_hz=config.record_frames_hz,
        link=_link_text(config.link_spec),
        swarm=config.swarm,
        signed=config.key is not None,
    )


def _link_text(spec) -> str:
    if spec is None:
        return "none"
    if isinstance(spec, str):
        return spec
    to_text = getattr(spec, "to_text", None)
    return to_text() if to_text else str(spec)


def _status(t: float, config: MissionConfig, runtimes, killed, latest_truth=None) -> dict:
    """The progress dict; each live agent carries its latest truth position and formation
    target (``x``, ``y``, ``target``) so the status line can show the formation error."""
    latest_truth = latest_truth or {}
    agents = []
    for i in range(config.n_agents):
        rt = runtimes.get(i)
        if rt is None:
            agents.append({"id": i, "alive": False})
            continue
        a = rt.agent
        age = None if a.last_valid_guidance_ts_s is None else t - a.last_valid_guidance_ts_s
        agents.append(
            {
                "id": i,
                "alive": True,
                "role": {0: "follower", 1: "leader", 2: "candidate"}.get(a.role, str(a.role)),
                "mode": a.mode.name,
                "term": a.lead.term,
                "leader": a.lead.leader,
                "guidance_age_s": age,
                **{k: latest_truth.get(i, {}).get(k) for k in ("x", "y", "target")},
            }
        )
    return {"t_s": t, "duration_s": config.duration_s, "agents": agents, "killed": killed}
