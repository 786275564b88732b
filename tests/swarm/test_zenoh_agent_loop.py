"""The agent process loop (``swarm.process``) on a fake bus and a fake runtime: each
wake-up steps without the camera, publishes that output, then runs the camera frame and
publishes its output, so a guidance timestamp is never taken behind the frame's processing."""

from __future__ import annotations

import itertools
import json
import time

import pytest

import swarm.process as ap
from swarm.runtime import StepOutput


class _Bus:
    def __init__(self) -> None:
        self.stats: dict = {}
        self.published: list[tuple[str, bytes]] = []

    def receive(self, now_s):
        return []

    def peer_events(self):
        return []

    def publish(self, key, payload):
        self.published.append((key, payload))

    def next_due_s(self):
        return None

    def wait(self, timeout_s):
        return False

    def link_stats(self):
        return {}

    def take_guidance_latencies_ms(self):
        return []


class _Runtime:
    def __init__(self, bus: _Bus, stop, n_wakes: int) -> None:
        self.counters: dict = {}
        self.bus, self.stop, self.n_wakes = bus, stop, n_wakes
        self.calls: list[tuple] = []

    def step(self, now_s, deliveries=(), peer_events=(), *, perceive=True, receive_times_s=None):
        self.calls.append(("step", now_s, perceive, len(self.bus.published)))
        if sum(c[0] == "step" for c in self.calls) > self.n_wakes:
            self.stop.flag.set()  # a loop that never calls perceive() still ends
        out = StepOutput()
        out.publish.append(("guidance", b"step"))
        out.next_wake_s = now_s
        return out

    def perceive(self, now_s):
        self.calls.append(("perceive", now_s, None, len(self.bus.published)))
        out = StepOutput()
        out.events.append({"kind": "frame"})
        out.next_wake_s = now_s
        if sum(c[0] == "perceive" for c in self.calls) == self.n_wakes:
            self.stop.flag.set()
        return out


def test_each_wake_publishes_the_step_then_runs_the_frame_and_publishes_it(monkeypatch):
    bus, stop = _Bus(), ap._Stop()
    runtime = _Runtime(bus, stop, n_wakes=3)
    monkeypatch.setattr(ap, "_runtime_for", lambda opts, start_s: runtime)
    opts = ap.AgentProcessOptions(
        agent_id=0, n_agents=2, swarm="t", connect=(), epoch_unix_s=time.time() - 5.0
    )
    assert ap._loop(opts, bus, stop, log=lambda msg: None) == 0
    kinds = [c[0] for c in runtime.calls]
    assert kinds == ["step", "perceive"] * 3
    steps, frames = runtime.calls[0::2], runtime.calls[1::2]
    assert all(perceive is False for _, _, perceive, _ in steps)
    for (_, t_step, _, _), (_, t_frame, _, n_before) in zip(steps, frames, strict=True):
        assert t_frame >= t_step  # the frame's own, later, mission time
        # the step's guidance was already published when the frame started
        assert ("guidance", b"step") in bus.published[:n_before]
    keys = [k for k, _ in bus.published]
    assert keys.count("truth/0/events") == 3  # the frame's events are published too
    assert keys[-1] == "truth/0/final"


def test_wake_phases_spread_a_team_over_the_control_period():
    period_s = 0.1
    phases = [ap.wake_phase_s(i, 10.0) for i in range(16)]
    assert all(0.0 <= p < period_s for p in phases)
    assert phases[0] == 0.0
    # no two agents of a 16-agent team wake within 2 ms of each other
    gaps = sorted(phases)
    assert min(b - a for a, b in itertools.pairwise(gaps)) > 0.002
    # a faster tick has a proportionally shorter offset
    assert ap.wake_phase_s(5, 20.0) == ap.wake_phase_s(5, 10.0) / 2


def test_an_agent_process_runs_its_schedule_its_phase_after_the_grid():
    opts = ap.AgentProcessOptions(agent_id=3, n_agents=4, swarm="t", connect=(), scenario="calm")
    runtime = ap._runtime_for(opts, 0.0)
    phase_s = runtime.config.tick_phase_s
    assert phase_s == ap.wake_phase_s(3, 10.0) > 0.02

    def beacons(out):
        return [k for k, _ in out.publish if k.startswith("state/")]

    # the first tick (and its beacon) is at the phase, not at t = 0; a step in between (an
    # in-process driver's) finds nothing due
    assert beacons(runtime.step(0.0)) == []
    assert beacons(runtime.step(phase_s - 0.005)) == []
    assert beacons(runtime.step(phase_s)) == ["state/3"]
    out = runtime.step(phase_s + 0.05)
    assert out.next_wake_s == pytest.approx(phase_s + 0.1)


class _RuntimeWithTruth(_Runtime):
    def step(self, now_s, deliveries=(), peer_events=(), *, perceive=True, receive_times_s=None):
        out = super().step(
            now_s, deliveries, peer_events, perceive=perceive, receive_times_s=receive_times_s
        )
        out.publish.insert(0, ("truth/0", b"{}"))  # the truth record comes first in the step
        return out


def test_after_publishing_guidance_the_loop_hands_the_core_over_before_its_frame(monkeypatch):
    bus, stop = _Bus(), ap._Stop()
    runtime = _RuntimeWithTruth(bus, stop, n_wakes=2)
    monkeypatch.setattr(ap, "_runtime_for", lambda opts, start_s: runtime)
    real_sleep = time.sleep

    def sleep(s):
        runtime.calls.append(("sleep", s, None, len(bus.published)))
        real_sleep(s)

    monkeypatch.setattr(ap.time, "sleep", sleep)
    opts = ap.AgentProcessOptions(
        agent_id=0, n_agents=2, swarm="t", connect=(), epoch_unix_s=time.time() - 5.0
    )
    assert ap._loop(opts, bus, stop, log=lambda msg: None) == 0
    kinds = [c[0] for c in runtime.calls]
    assert kinds == ["step", "sleep", "perceive"] * 2
    for _, s, _, n_published in (c for c in runtime.calls if c[0] == "sleep"):
        assert 0 < s <= 0.05
        # the radio went out before the pause, the truth record after it
        assert bus.published[n_published - 1] == ("guidance", b"step")
        assert bus.published[n_published] == ("truth/0", b"{}")
    assert [k for k, _ in bus.published].count("truth/0") == 2


class _ScriptedBus(_Bus):
    """Delivers a guidance and a beacon on its second receive, nothing otherwise."""

    def __init__(self) -> None:
        super().__init__()
        self.calls = 0

    def receive(self, now_s):
        self.calls += 1
        return [("guidance", 0, b"g"), ("state/1", 1, b"s")] if self.calls == 2 else []


class _RecordingRuntime:
    def __init__(self, stop) -> None:
        self.counters: dict = {}
        self.stop = stop
        self.handled: list[tuple[float, list]] = []

    def step(self, now_s, deliveries=(), peer_events=(), *, perceive=True, receive_times_s=None):
        self.handled.append((now_s, [key for key, _, _ in deliveries]))
        if len(self.handled) == 3:
            self.stop.flag.set()
        return StepOutput(next_wake_s=now_s + 0.05)

    def perceive(self, now_s):
        return StepOutput(next_wake_s=now_s + 0.05)


def test_every_delivery_guidance_too_waits_for_the_scheduled_step(monkeypatch):
    bus, stop = _ScriptedBus(), ap._Stop()
    runtime = _RecordingRuntime(stop)
    monkeypatch.setattr(ap, "_runtime_for", lambda opts, start_s: runtime)
    opts = ap.AgentProcessOptions(
        agent_id=1, n_agents=2, swarm="t", connect=(), epoch_unix_s=time.time() - 5.0
    )
    assert ap._loop(opts, bus, stop, log=lambda msg: None) == 0
    # the guidance and the beacon arrived just after the first step: both were handled at
    # the next scheduled one, 50 ms later, and no step ran in between
    assert [keys for _, keys in runtime.handled] == [[], ["guidance", "state/1"], []]
    first_s, second_s = runtime.handled[0][0], runtime.handled[1][0]
    assert second_s - first_s >= 0.05


def test_the_phase_is_checked_against_the_runtimes_tick_period():
    from dataclasses import replace

    opts = ap.AgentProcessOptions(agent_id=3, n_agents=4, swarm="t", connect=(), scenario="calm")
    config = replace(opts.agent_config(), control_hz=10.0, guidance_hz=20.0)
    # the runtime ticks at the fastest of the three rates (20 Hz here): a phase is within it
    assert replace(config, tick_phase_s=0.049).tick_phase_s == 0.049
    with pytest.raises(ValueError, match="tick_phase_s"):
        replace(config, tick_phase_s=0.07)


def test_a_late_step_does_not_leave_the_leader_due_for_its_perimeter_record():
    opts = ap.AgentProcessOptions(agent_id=0, n_agents=2, swarm="t", connect=(), scenario="calm")
    runtime = ap._runtime_for(opts, 0.0)
    runtime.perception.process = lambda *args, **kwargs: None  # the schedule only

    def step(now_s):
        runtime.step(now_s, perceive=False)
        return runtime.perceive(now_s).next_wake_s

    step(0.0)
    # more than one truth period (0.2 s) late: the truth grid moves to 0.65 + k 0.2, while the
    # perimeter's (1 Hz, carried by the truth record) stays at 1.0 + k
    wake_s = step(0.45)
    while wake_s < 1.5:  # the loop wakes 0.1 ms after each wake time
        now_s = wake_s + 1e-4
        wake_s = step(now_s)
        assert wake_s > now_s  # at 1.0 the loop would otherwise spin until 1.05


def test_a_beacon_handled_a_tick_late_dates_its_sender_by_its_arrival():
    import codec

    opts = ap.AgentProcessOptions(agent_id=0, n_agents=2, swarm="t", connect=(), scenario="calm")
    runtime = ap._runtime_for(opts, 0.0)
    runtime.step(0.0)
    beacon = codec.State(
        sender=1,
        seq=1,
        ts_ms=1000,  # sent at t = 1.000 s on its clock, which is ours
        term=0,
        leader=0,
        role=codec.Role.FOLLOWER,
        mode=codec.Mode.NOMINAL,
        pose=codec.Pose(0.0, 0.0, 80.0, 0.0),
        vx_mps=0.0,
        vy_mps=0.0,
        vz_mps=0.0,
        health=1.0,
        gnss=codec.GnssStatus.NOMINAL,
        battery_frac=1.0,
        pos_sigma_m=1.0,
    )
    delivery = ("state/1", 1, codec.encode(beacon))
    # it arrived 3 ms after it was sent, and was handled 80 ms later, at the next tick
    runtime.step(1.083, [delivery], receive_times_s=[1.003])
    assert runtime.agent.clocks.offset_s(1) == pytest.approx(0.003, abs=1e-6)


def test_a_guidance_handled_at_the_next_tick_is_received_at_its_arrival():
    import dataclasses

    import codec
    from codec.golden import GOLDEN_VECTORS

    opts = ap.AgentProcessOptions(agent_id=1, n_agents=2, swarm="t", connect=(), scenario="calm")
    runtime = ap._runtime_for(opts, 0.0)
    runtime.step(0.0)
    sent = next(v.message for v in GOLDEN_VECTORS if isinstance(v.message, codec.Guidance))
    sent = dataclasses.replace(sent, sender=0, ts_ms=1000)  # sent at t = 1.000 s
    delivery = ("guidance", 0, codec.encode(sent))
    # it arrived 4 ms after it was sent, and was handled at the next tick, 80 ms later
    out = runtime.step(1.084, [delivery], receive_times_s=[1.004])
    records = [json.loads(payload) for key, payload in out.publish if key == "truth/1"]
    assert records, "the truth record (due at 1.0 s) carries the receipt"
    recv_s, stamp_s, sender, _term, _seq = records[-1]["guidance_rx"][-1]
    assert (sender, stamp_s) == (0, pytest.approx(1.0))
    assert recv_s == pytest.approx(1.004)  # the link's latency figure is 4 ms, not 84
    assert runtime.agent.lead.last_guidance_s == pytest.approx(1.004)  # the lease too
