"""``emberline report mission.mcap``: a mission's summary rebuilt from its recording alone.

The recording (``swarm.recorder``) holds the truth records as the runtimes sent them, every
event, the agents' transport reports, the radio as the mission's ground station heard it, the
mission's settings and (once finalised) its outcome. From those this module computes the
summary with the very functions the mission used (``swarm.inproc.summarize_inproc``,
``swarm.records.summarize_processes``), so the two summaries are equal; the world is built
again from scenario, seed and knobs (it is a pure function of them).

A recording whose writer was killed has no outcome: the summary then covers what was recorded
up to the last whole chunk, and ``RebuiltMission.complete`` is False.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from ground.recording import (
    TOPICS,
    RecordingError,
    mission_s,
    parse_radio_topic,
    read_recording,
)

__all__ = ["RebuiltMission", "rebuild", "write_report"]


@dataclass
class RebuiltMission:
    summary: dict
    truth: list[dict]
    events: list[dict]
    world: object
    complete: bool
    stopped: str | None = None
    counts: dict = field(default_factory=dict)


def rebuild(path, *, key=None) -> RebuiltMission:
    """The summary, truth records, events and world of the recording at ``path``.

    ``key``: the swarm's codec key, to check frames as the mission's ground station did (None:
    signed frames are read without checking, as a trusted record).

    Raises RecordingError when the file is not a mission recording.
    """
    import sim
    from swarm.firemap_figures import FireMapObserver
    from swarm.records import apply_final_counters

    rec = read_recording(path)
    m = rec.require_mission()
    inproc = m.get("mode") == "inproc"
    truth = [json.loads(d) for t, _, d in rec.messages if t == TOPICS["truth"]]
    events = rec.json_messages(TOPICS["events"])
    overrides = tuple(tuple(kv) for kv in m.get("scenario_overrides", []))
    try:
        scenario = sim.scenario(m["scenario"], seed=m["seed"], **dict(overrides))
    except sim.ScenarioError as exc:  # e.g. a scenario or knob this version does not know
        raise RecordingError(f"{path}: its mission's {exc}") from None
    world = sim.World(scenario, m["seed"])
    observer = FireMapObserver(world, key=key)
    # what the mission's ground station heard: its own link on simulated time, else the radio
    prefix = "/ground/heard/" if inproc else "/radio/"
    n_heard = 0
    for topic, ns, data in rec.messages:
        if topic.startswith(prefix):
            parsed = parse_radio_topic(topic)
            if parsed is not None:
                observer.offer(parsed[0], parsed[1], data, mission_s(ns, rec.base_ns))
                n_heard += 1
    out = rec.outcome
    if inproc:
        from swarm.inproc import summarize_inproc

        t_end = out.get("t_end_s")
        if t_end is None:
            t_end = max((r.get("t_s", 0.0) for r in truth), default=0.0)
        summary = summarize_inproc(
            truth,
            events,
            scenario,
            m["seed"],
            world=world,
            formation=m["formation"],
            link=m.get("link") or "none",
            beacon_hz=m["beacon_hz"],
            guidance_hz=m["guidance_hz"],
            link_stats=out.get("link_stats"),
            kill=out.get("kill"),
            interrupted_at_s=out.get("interrupted_at_s"),
            observer=observer,
            t_end_s=t_end,
        )
    else:
        from swarm.records import summarize_processes

        reports: dict[int, dict] = {}
        finals: dict[int, dict] = {}
        latency_ms: list[float] = []
        for r in rec.json_messages(TOPICS["reports"]):
            agent, report = int(r["agent"]), r["report"]
            (finals if r["kind"] == "final" else reports)[agent] = report
            latency_ms.extend(report.get("guidance_latency_ms", []))
        apply_final_counters(truth, finals)
        summary = summarize_processes(
            truth,
            events,
            {**reports, **finals},
            latency_ms,
            scenario,
            m["seed"],
            world=world,
            formation=m["formation"],
            link=m.get("link"),
            beacon_hz=m["beacon_hz"],
            guidance_hz=m["guidance_hz"],
            pids=out.get("pids", {}),
            clean_exit=out.get("clean_exit", {}),
            kill=out.get("kill"),
            observer=observer,
        )
    counts = {"truth": len(truth), "events": len(events), "radio_heard": n_heard}
    return RebuiltMission(summary, truth, events, world, rec.complete, rec.stopped, counts)


def write_report(path, out_dir=None, *, key=None) -> tuple[RebuiltMission, Path]:
    """Rebuild ``path`` and write summary.json, events.jsonl, tracks.png (and coverage.png)
    into ``out_dir`` (default: a ``report/`` folder beside the recording)."""
    from swarm.report import write_outputs

    mission = rebuild(path, key=key)
    out = Path(out_dir) if out_dir is not None else Path(path).parent / "report"
    write_outputs(out, mission.summary, mission.events, mission.truth, mission.world)
    return mission, out
