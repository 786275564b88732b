"""One agent as an operating-system process on a Zenoh bus: ``emberline agent``.

The loop is the whole adapter: receive → ``runtime.step(now, perceive=False)`` → publish →
``runtime.perceive(now')`` → publish, on wall-clock
mission time (seconds since a shared Unix-time epoch, so that processes on one host, or on
NTP-synchronised hosts, agree on ``ts_ms``). The process sleeps until the runtime's next wake
time or the next due message of an impaired link, whichever comes first. No arrival wakes it:
every delivery waits for the next scheduled step, which handles it before the control tick,
and each delivery keeps the time its pump thread stamped on arrival (the clock offset and the
guidance receive time come from it). A follower acts on guidance at its control tick in any
case, so stepping each guidance at once only moved the step's work (about 1 ms of CPU) to the
instant the whole team receives the same guidance, where it delayed the other followers'
arrivals (N = 16 on a quiet 2-core host: median publish → arrival 6.3-7.6 ms against 2.7-3.1 ms
without).
The leader's camera frame runs after the step's output is published, so the guidance leaves
with the previous frame's perimeter and its timestamp is not held back by the frame's render
and pipeline time (``guidance_latency_ms`` then measures the link).

Besides the runtime's own ``truth/<id>`` records, the process publishes on the truth channel
(out of band, never impaired, never read by agents): ``truth/<id>/events`` (the runtime's
events, as they happen), ``truth/<id>/bus`` (about 1 Hz: transport counters and the
publish→arrival latencies of the guidance it received) and, on a clean exit (SIGTERM or
SIGINT), ``truth/<id>/final`` with its final counters.

A person sees a status line (role/mode, heading, guidance age, formation error, peers:
``swarm.status.format_agent_status``) through ``transport.console.StatusPrinter``, and a
closing line. The exit status follows ``transport.console.signal_exit_code``: 130 on Ctrl-C,
143 on SIGTERM, 0 at ``duration_s`` or when the launcher (``parent_pid``) stops it.
"""

from __future__ import annotations

import contextlib
import ctypes
import json
import os
import select
import signal
import sys
import threading
import time
import traceback
from dataclasses import dataclass, field

__all__ = ["AgentProcessOptions", "mission_now_s", "run_agent", "wake_phase_s"]

_BUS_REPORT_PERIOD_S = 1.0
#: How often the status line is offered to the printer, s (off a terminal it prints fewer).
_STATUS_PERIOD_S = 0.5
_PR_SET_PDEATHSIG = 1


@dataclass(frozen=True)
class AgentProcessOptions:
    """How to run one agent process (``emberline agent`` flags, one for one)."""

    agent_id: int
    n_agents: int
    swarm: str
    connect: tuple[str, ...]
    scenario: str = "wind-driven"
    seed: int = 0
    #: Unix time of mission t = 0; None: print ``ready`` once built, then read it from stdin.
    epoch_unix_s: float | None = None
    listen: tuple[str, ...] = ()
    mode: str = "client"
    link: str | None = None
    guidance_hz: float = 2.0
    beacon_hz: float = 5.0
    formation: str = "offset"
    duration_s: float | None = None
    parent_pid: int | None = None
    #: OpenCV threads in this process (None: OpenCV's default, one per core).
    cv_threads: int | None = 1
    #: Build perception before t = 0: "all" agents, only the starting "leader", or "none".
    warm_perception: str = "leader"
    #: The swarm's authentication secret (``codec`` key; None: frames are not authenticated).
    key: bytes | None = None
    #: Mutual TLS identity (``transport.tls.TlsIdentity``; None: plain TCP).
    tls: object | None = None
    #: Chaos: this agent's mission clock runs this far ahead of the true one, s (negative:
    #: behind). Everything it decides and stamps uses it; its truth records' ``t_s`` and its
    #: events are put back on the true clock, so the evaluation compares like with like.
    clock_skew_s: float = 0.0
    #: Scenario knobs (``--set``) this agent's world is built with.
    scenario_overrides: tuple[tuple[str, object], ...] = ()
    #: Where the airframe is at start (``AgentConfig.start_pose``; None: the start layout).
    start_pose: tuple[float, float, float, float] | None = None
    #: Peers' clock offsets are estimated over this window, s (0: stamps taken as they are).
    clock_window_s: float = 20.0
    #: No status line (``--quiet``); the start and closing lines are printed still.
    quiet: bool = False
    agent_overrides: tuple[tuple[str, object], ...] = field(default_factory=tuple)

    def agent_config(self):
        """The runtime's ``AgentConfig``: the fields both share, then ``agent_overrides``."""
        from dataclasses import replace

        from swarm.config import AgentConfig

        config = AgentConfig(**{name: getattr(self, name) for name in _AGENT_CONFIG_FIELDS})
        return replace(config, **dict(self.agent_overrides)) if self.agent_overrides else config


#: The AgentProcessOptions fields that are AgentConfig fields of the same name and meaning.
_AGENT_CONFIG_FIELDS = (
    "agent_id",
    "n_agents",
    "swarm",
    "scenario",
    "seed",
    "guidance_hz",
    "beacon_hz",
    "formation",
    "key",
    "scenario_overrides",
    "start_pose",
    "clock_window_s",
)


def mission_now_s(epoch_unix_s: float) -> float:
    """Mission time: seconds since the shared epoch on this host's wall clock."""
    return time.time() - epoch_unix_s


#: After publishing guidance the loop sleeps this long before its truth record and its camera
#: frame, s. On 2 cores the frame right after the guidance (one core, tens of ms) left the
#: router and four processes' receive threads one core to share: N = 4, 30 s, quiet host,
#: two alternating pairs, publish → receive p95 / p99 3.9 / 5.5 and 3.5 / 5.0 ms after 20 ms
#: against 5.9 / 7.7 and 6.1 / 8.4 ms after 0.5 ms (the router's own in → out p99 0.6-1.7 ms
#: against 3.7-5.0 ms, from a packet capture). Twice a second it delays one frame by as much.
_GUIDANCE_HANDOFF_S = 0.02
#: Golden-ratio fraction: successive agent ids land far apart in the control period.
_PHASE_STEP = 0.6180339887498949


def wake_phase_s(agent_id: int, control_hz: float) -> float:
    """How far after the mission grid this agent process's schedule runs, s
    (``AgentConfig.tick_phase_s``).

    Every agent schedules on the same mission grid (the shared epoch, the same rates), so
    without an offset a whole team wakes, ticks and sends its beacons at the same instant:
    N processes contend for the cores at once and a guidance arriving then waits behind all of
    them. Agent ``i`` runs ``frac(i · φ)`` of a control period late instead, which spreads the
    team's work over the period. The offset is in the runtime's schedule, not only in the
    loop's wake-up: the loop steps only at the runtime's ``next_wake_s``, so the schedule
    itself has to carry the phase.
    """
    return ((int(agent_id) * _PHASE_STEP) % 1.0) / float(control_hz)


def _limit_threads(n_threads: int | None) -> None:
    # Many agent processes share a few cores: OpenCV's own thread pool in each would only
    # oversubscribe them and delay everybody's receive thread.
    if n_threads is None:
        return
    with contextlib.suppress(ImportError):
        import cv2

        cv2.setNumThreads(int(n_threads))


def _die_with_parent(parent_pid: int | None) -> None:
    # If the launcher is killed outright, the kernel sends us SIGTERM (Linux only).
    if parent_pid is None or not sys.platform.startswith("linux"):
        return
    with contextlib.suppress(OSError, AttributeError):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    if os.getppid() != parent_pid:  # it died before prctl took effect
        raise SystemExit(1)


class _Stop:
    """Set by SIGTERM/SIGINT (``signum`` keeps the first); wakes the loop through the bus."""

    def __init__(self) -> None:
        self.flag = threading.Event()
        self.wake = None
        self.signum: int | None = None

    def __call__(self, signum, frame) -> None:
        if self.signum is None:
            self.signum = signum
        self.flag.set()
        if self.wake is not None:
            self.wake()


def _runtime_for(opts: AgentProcessOptions, start_s: float):
    from dataclasses import replace

    from swarm.runtime import AgentRuntime

    config = opts.agent_config()
    config = replace(config, tick_phase_s=wake_phase_s(opts.agent_id, config.tick_hz))
    return AgentRuntime(config, start_s)


class _Console:
    """What the agent process shows a person: its status line, offered to ``status`` (a
    ``transport.console.StatusPrinter``, or None) every ``_STATUS_PERIOD_S``, and its closing
    line; it follows the agent's own truth record and the peers' liveliness."""

    def __init__(self, opts: AgentProcessOptions, status) -> None:
        self.opts, self.status = opts, status
        self.peers: set[int] = set()
        self._truth: bytes | None = None
        self._next_s = 0.0

    def peer_events(self, events: list[tuple[int, bool]]) -> list[tuple[int, bool]]:
        for peer, alive in events:
            (self.peers.add if alive else self.peers.discard)(peer)
        return events

    def seen(self, out) -> None:
        own = f"truth/{self.opts.agent_id}"
        for key, payload in out.publish:
            if key == own:
                self._truth = payload

    def tick(self, now_s: float) -> None:
        if self.status is None or now_s < self._next_s:
            return
        from swarm.status import format_agent_status

        self._next_s = now_s + _STATUS_PERIOD_S
        o, peers = self.opts, sorted(self.peers)
        rec = self._record()
        self.status(format_agent_status(now_s, o.duration_s, o.agent_id, rec, peers, o.n_agents))

    def summary(self, now_s: float, counters: dict) -> str:
        from swarm.status import format_agent_summary

        if self.status is not None:
            self.status.end()
        rec = self._record()
        if rec is not None:
            rec["counters"] = counters
        o = self.opts
        return format_agent_summary(now_s, o.agent_id, rec, sorted(self.peers), o.n_agents)

    def _record(self) -> dict | None:
        return None if self._truth is None else json.loads(self._truth)


def run_agent(opts: AgentProcessOptions, *, log=None) -> int:
    """Run one agent until SIGTERM/SIGINT, ``duration_s``, or the parent's death, with a
    status line on stderr unless ``opts.quiet``.

    Returns the process exit code (``transport.console.signal_exit_code``).
    """
    from transport.zenoh_bus import ZenohBus
    from transport.zenoh_config import RADIO_SUBSCRIPTIONS

    log = log or (lambda msg: print(f"agent {opts.agent_id}: {msg}", file=sys.stderr, flush=True))
    _die_with_parent(opts.parent_pid)
    # The pump thread stamps arrivals; a short GIL switch interval keeps a busy step (the
    # leader's perception) from delaying that stamp by the default 5 ms.
    sys.setswitchinterval(0.0005)
    _limit_threads(opts.cv_threads)
    stop = _Stop()
    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    bus = ZenohBus(
        opts.agent_id,
        opts.swarm,
        connect=opts.connect,
        listen=opts.listen,
        link_spec=opts.link,
        seed=opts.seed,
        mode=opts.mode,
        subscriptions=RADIO_SUBSCRIPTIONS,
        wake_on=(),  # no arrival wakes the loop: deliveries wait for the scheduled step
        tls=opts.tls,
    )
    stop.wake = bus.interrupt
    try:
        return _loop(opts, bus, stop, log)
    except Exception as exc:
        # A crash is reported on the truth channel, so the launcher's record says why.
        traceback.print_exc()
        with contextlib.suppress(Exception):
            report = _bus_report(opts, bus, 0.0)
            report["t_s"] = None
            report["error"] = f"{type(exc).__name__}: {exc}"
            bus.publish(f"truth/{opts.agent_id}/final", _json(report))
        return 1
    finally:
        bus.close()


def _status_printer(opts: AgentProcessOptions):
    from transport.console import StatusPrinter

    return None if opts.quiet else StatusPrinter(prefix=f"agent {opts.agent_id}: ")


def _warm_up(runtime, opts: AgentProcessOptions, log) -> None:
    """Pay perception's one-off costs (imports, sensor rig, first frame) before t = 0.

    Otherwise the starting leader's first camera step takes a second or more on a loaded
    machine and the followers' guidance lease runs out before the first guidance (a spurious
    handover), and a new leader's first frame after a handover delays its first guidance by
    as much. The frame is thrown away; ``start()`` again gives a fresh pipeline (no perception
    state survives the warm-up) and a follower stops it again, keeping only the built rig
    (about 140 MB per agent, hence ``warm_perception="leader"`` for large teams).
    """
    _warm_codec(opts.key)
    is_leader = opts.agent_id == runtime.config.start_leader
    if opts.warm_perception == "none" or (opts.warm_perception == "leader" and not is_leader):
        return
    perception = getattr(runtime, "perception", None)
    truth = getattr(runtime, "truth", None)
    if perception is None or truth is None:
        return
    t0 = time.perf_counter()
    try:
        perception.start()
        pose = (truth.x_m, truth.y_m, truth.z_m, truth.yaw_rad)
        perception.process(0.0, pose, pose)
        perception.start()
        if not is_leader:
            perception.stop()
    except Exception as exc:  # a warm-up failure must not stop the agent; step will retry
        log(f"perception warm-up failed: {type(exc).__name__}: {exc}")
        return
    log(f"perception warmed up in {time.perf_counter() - t0:.2f} s")


def _warm_codec(key: bytes | None) -> None:
    """Load the codec (it loads on first use: construct and its tables, ~0.1 s here) before
    t = 0 by encoding and decoding the spec's golden messages (a guidance of each kind and a
    beacon). Otherwise every agent pays it in its first step with a frame on the air, and the
    team's first guidance is handled a few hundred ms late."""
    import codec
    from codec.golden import GOLDEN_VECTORS

    for vector in GOLDEN_VECTORS:
        codec.decode(codec.encode(vector.message, key=key), key=key)


def _read_epoch(stop: _Stop) -> float | None:
    """The launcher's handshake: say ``ready``, then read the epoch line from stdin."""
    print("ready", flush=True)
    line = b""
    while not stop.flag.is_set():
        readable, _, _ = select.select([sys.stdin], [], [], 0.2)
        if readable:
            line = sys.stdin.buffer.readline()
            break
    try:
        return float(line.decode().strip())
    except ValueError:
        return None  # stopped, or the launcher went away (EOF)


def _loop(opts: AgentProcessOptions, bus, stop: _Stop, log) -> int:
    from transport.console import signal_exit_code

    launched = opts.parent_pid is not None
    console = _Console(opts, _status_printer(opts))
    if opts.epoch_unix_s is None:
        runtime = _runtime_for(opts, 0.0)
        _warm_up(runtime, opts, log)
        epoch = _read_epoch(stop)
        if epoch is None:
            return signal_exit_code(stop.signum, launched=launched) if stop.flag.is_set() else 1
    else:
        epoch = opts.epoch_unix_s
        runtime = _runtime_for(opts, max(0.0, mission_now_s(epoch) + opts.clock_skew_s))
    epoch -= opts.clock_skew_s  # a clock ahead reads a later mission time
    # Wait for the mission to start (bounded by the epoch itself, interruptible).
    while not stop.flag.is_set() and mission_now_s(epoch) < 0:
        bus.wait(min(0.2, -mission_now_s(epoch)))
        bus.receive(0.0)  # nothing is due before t = 0; keep the queue short
    links = ", ".join([*opts.connect, *opts.listen])
    log(
        f"running (pid {os.getpid()}): agent {opts.agent_id} of {opts.n_agents} in swarm "
        f"{opts.swarm!r}, Zenoh {opts.mode} on {links}"
    )
    held: list = []
    outbox = _Outbox()  # events kept while no router carries them
    next_report_s = 0.0
    wake_s = 0.0
    while not stop.flag.is_set():
        if opts.parent_pid is not None and os.getppid() != opts.parent_pid:
            log("parent gone; stopping")
            break
        now = mission_now_s(epoch)
        if opts.duration_s is not None and now >= opts.duration_s:
            break
        held.extend(_received(bus, now, epoch))
        if now >= wake_s:
            handled, held = held, []
            peers = console.peer_events(bus.peer_events())
            out = runtime.step(
                now,
                [d for d, _ in handled],
                peers,
                perceive=False,
                receive_times_s=[t for _, t in handled],
            )
            console.seen(out)
            radio, rest = _split_radio(out)
            for key, payload in radio:
                bus.publish(key, payload)
            if any(key == "guidance" for key, _ in radio):
                # Let the team's delivery have the cores: the router's forwarding, every
                # follower's receive threads (the frame below keeps one core busy for tens of
                # ms), before the truth record wakes the launcher too.
                time.sleep(_GUIDANCE_HANDOFF_S)
            _publish(bus, opts, rest, outbox)
            # The frame after the publish, at the time it actually starts.
            seen = runtime.perceive(mission_now_s(epoch))
            console.seen(seen)
            _publish(bus, opts, seen, outbox)
            wake_s = seen.next_wake_s  # step's wake time predates the frame's scheduling
        console.tick(now)
        if now >= next_report_s:
            next_report_s = now + _BUS_REPORT_PERIOD_S
            bus.publish(f"truth/{opts.agent_id}/bus", _json(_bus_report(opts, bus, now)))
        due = bus.next_due_s()
        until = wake_s if due is None else min(wake_s, due)
        bus.wait(max(0.0, min(until - mission_now_s(epoch), 0.5)))
    now = mission_now_s(epoch)
    counters = dict(getattr(runtime, "counters", {}))
    if outbox.events:
        routed = getattr(bus, "routed", None)
        if routed is None or routed():
            bus.publish(f"truth/{opts.agent_id}/events", _json(outbox.events))
        else:
            log(f"{len(outbox.events)} events never reached a router")
    final = _bus_report(opts, bus, now)
    final["counters"] = counters
    final["final"] = True
    bus.publish(f"truth/{opts.agent_id}/final", _json(final))
    log(console.summary(now, counters))
    return signal_exit_code(stop.signum, launched=launched)


#: Events kept at most while no router carries them (the oldest go first beyond it).
_UNSENT_EVENTS_MAX = 10000
#: After a router comes back, wait this long before sending what was kept: the recorder's
#: subscription has to reach us through the new router first, s.
_REROUTE_GRACE_S = 1.0


class _Outbox:
    """The events not yet sent: the mission's record is kept while no router carries it."""

    def __init__(self) -> None:
        self.events: list = []
        self.lost_route = False  # a router went away, and no new one has carried us yet
        self.rerouted_at: float | None = None  # monotonic time a router came back

    def ready(self, bus) -> bool:
        routed = getattr(bus, "routed", None)
        if routed is None:
            return True
        if not routed():
            self.lost_route, self.rerouted_at = True, None
            return False
        if not self.lost_route:
            return True
        if self.rerouted_at is None:
            self.rerouted_at = time.monotonic()
        if time.monotonic() - self.rerouted_at < _REROUTE_GRACE_S:
            return False
        self.lost_route = False
        return True


def _received(bus, now_s: float, epoch_unix_s: float) -> list[tuple[tuple, float]]:
    """What the bus delivers now, each with the mission time it arrived (through an impaired
    link: when the link let it through; ``now_s`` for a bus that does not say): a delivery held
    for the next step is handed over with its own arrival time, from which its sender's clock
    offset and a guidance's receive time are taken."""
    timed = getattr(bus, "receive_timed", None)
    if timed is None:
        return [(d, now_s) for d in bus.receive(now_s)]
    return [(d, now_s if ns is None else ns / 1e9 - epoch_unix_s) for d, ns in timed(now_s)]


def _split_radio(out):
    """``out``'s radio publications, and ``out`` without them (its truth records and events)."""
    from dataclasses import replace

    from transport.bus import is_radio_key

    radio = [(k, p) for k, p in out.publish if is_radio_key(k)]
    if not radio:
        return radio, out
    return radio, replace(out, publish=[(k, p) for k, p in out.publish if not is_radio_key(k)])


def _publish(bus, opts: AgentProcessOptions, out, outbox: _Outbox) -> None:
    skew = opts.clock_skew_s
    for key, payload in out.publish:
        if skew and key == f"truth/{opts.agent_id}":
            payload = _on_true_clock(payload, skew)
        bus.publish(key, payload)
    events = out.events
    if skew and events:
        events = [{**e, "t_s": round(e["t_s"] - skew, 3)} if "t_s" in e else e for e in events]
    if not events and not outbox.events:
        return
    outbox.events.extend(events)
    if not outbox.ready(bus):
        del outbox.events[:-_UNSENT_EVENTS_MAX]
        return
    bus.publish(f"truth/{opts.agent_id}/events", _json(outbox.events))
    outbox.events.clear()


def _on_true_clock(record: bytes, skew_s: float) -> bytes:
    """A truth record stamped on a skewed clock, stamped on the true one (its ``t_s`` only:
    what the agent perceived, such as the guidance it received and when, stays as it was)."""
    rec = json.loads(record)
    rec["t_s"] = round(rec["t_s"] - skew_s, 4)
    return _json(rec)


def _bus_report(opts: AgentProcessOptions, bus, now_s: float) -> dict:
    return {
        "id": opts.agent_id,
        "pid": os.getpid(),
        "t_s": round(now_s, 4),
        "bus": dict(bus.stats),
        "links": {str(k): v for k, v in bus.link_stats().items()},
        "guidance_latency_ms": [round(v, 4) for v in bus.take_guidance_latencies_ms()],
    }


def _json(obj) -> bytes:
    return json.dumps(obj, separators=(",", ":"), default=_json_default).encode()


def _json_default(o):
    if hasattr(o, "item"):
        return o.item()
    if hasattr(o, "tolist"):
        return o.tolist()
    return str(o)
