"""The launcher streams what it records to disk as it arrives: truth records and events are in
truth.jsonl / events.jsonl before the mission ends (a launcher crash loses nothing recorded),
only the latest record per agent stays in memory, and the clean-exit counters land on each
agent's last record. No process is started: a fake bus feeds the launcher."""

from __future__ import annotations

import json

from swarm.launcher import SwarmLauncher, SwarmOptions
from swarm.records import apply_final_counters, read_jsonl


class _FakeBus:
    closed = False

    def __init__(self) -> None:
        self.queue: list[tuple[str, int, bytes]] = []

    def wait(self, timeout_s: float) -> bool:
        return bool(self.queue)

    def receive(self, now_s: float):
        out, self.queue = self.queue, []
        return out

    def close(self) -> None:
        self.closed = True


def _record(agent_id: int, t_s: float) -> dict:
    return {"id": agent_id, "t_s": t_s, "role": "follower", "counters": {"sent": int(t_s)}}


def _feed(launcher: SwarmLauncher, bus: _FakeBus, n_steps: int) -> None:
    for step in range(n_steps):
        for i in range(3):
            bus.queue.append((f"truth/{i}", i, json.dumps(_record(i, step * 0.1)).encode()))
        if step % 10 == 0:
            events = [{"t_s": step * 0.1, "agent": 0, "kind": "mode", "new": "NOMINAL"}]
            bus.queue.append(("truth/0/events", 0, json.dumps(events).encode()))
        launcher._drain(0.0)


def _launcher(tmp_path) -> tuple[SwarmLauncher, _FakeBus]:
    launcher = SwarmLauncher(SwarmOptions(n_agents=3, out_dir=str(tmp_path)))
    bus = _FakeBus()
    launcher.bus = bus
    return launcher, bus


def test_records_and_events_are_on_disk_as_they_arrive(tmp_path):
    launcher, bus = _launcher(tmp_path)
    _feed(launcher, bus, 50)
    # the launcher is abandoned here (as if it crashed): no stop(), no finish()
    truth = read_jsonl(tmp_path / "truth.jsonl")
    events = read_jsonl(tmp_path / "events.jsonl")
    assert len(truth) == 150
    assert truth[-1] == _record(2, 4.9)
    assert [e["t_s"] for e in events] == [0.0, 1.0, 2.0, 3.0, 4.0]


def test_only_the_latest_record_per_agent_is_kept_in_memory(tmp_path):
    launcher, bus = _launcher(tmp_path)
    _feed(launcher, bus, 200)
    assert launcher.latest == {i: _record(i, 199 * 0.1) for i in range(3)}
    sizes = [len(v) for v in vars(launcher).values() if isinstance(v, list | dict | set)]
    assert max(sizes) < 200
    assert len(launcher.truth_records()) == 600


def test_a_torn_last_line_is_skipped_when_reading_back(tmp_path):
    path = tmp_path / "truth.jsonl"
    path.write_text('{"id": 0, "t_s": 0.0}\n{"id": 1, "t_')
    assert read_jsonl(path) == [{"id": 0, "t_s": 0.0}]
    assert read_jsonl(tmp_path / "missing.jsonl") == []


def test_final_counters_go_on_each_agents_last_record_only(tmp_path):
    truth = [_record(i, t) for t in (0.0, 1.0, 2.0) for i in range(3)]
    finals = {0: {"counters": {"sent": 99}}, 2: {"counters": {"sent": 77}}, 5: {"counters": {}}}
    apply_final_counters(truth, finals)
    assert [r["counters"]["sent"] for r in truth] == [0, 0, 0, 1, 1, 1, 99, 2, 77]
