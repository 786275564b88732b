"""The ground-station bridge: one Zenoh subscription set, every output a crew's tools read.

``run_bridge(BridgeOptions(...))`` subscribes to ``guidance`` and ``state/*`` (it never
publishes on a radio key), feeds the sans-I/O :class:`~ground.picture.TeamPicture`, and
drives any combination of outputs from it:

* ``--mavlink`` links (``ground.mavlink`` over ``ground.links.UdpLink``): QGroundControl,
  MAVProxy, Mission Planner;
* ``--tak`` links: Cursor on Target over UDP or a TCP stream (``ground.cot``);
* ``--geojson`` / ``--kml`` files, rewritten atomically when the picture changed, at most once
  a second (``ground.gis``);
* ``--http``: the live web map (``ground.web``).

Each output is isolated: an error in one is counted (``counts[<output>]["errors"]``) and the
others go on; TCP outputs reconnect with backoff. A router that is not there yet is retried
with backoff (said once); any other Zenoh failure (a bad endpoint, a TLS file) is raised at
once. While it runs it offers ``status`` a line every ``STATUS_PERIOD_S`` (on a terminal the
line is rewritten, off one printed every few seconds: ``transport.console.StatusPrinter``)
and it ends with one closing line. It stops at ``duration_s``, when ``stop`` is set, when its
parent process dies, or on SIGTERM/SIGINT (``transport.console.signal_exit_code``: 130 and
143, as ``swarm``; 0 when the launcher that started it stops it).
"""

from __future__ import annotations

import contextlib
import json
import os
import select
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from ground.cot import picture_events
from ground.gis import geojson_text, picture_geojson, picture_kml, write_atomic
from ground.links import TcpOutput, UdpLink, parse_mavlink_spec, parse_tak_spec
from ground.mavlink import MavlinkGateway
from ground.picture import TeamPicture
from ground.web import WebMap
from pipeline.geodesy import GeoOrigin
from transport.console import signal_exit_code

__all__ = [
    "GROUND_ID",
    "BridgeOptions",
    "Outputs",
    "run_bridge",
    "say",
    "status_line",
    "stop_on_signals",
    "summary_line",
]

#: Id the bridge uses on the bus (it never publishes radio keys).
GROUND_ID = 254
#: The loop's period, s: MAVLink telemetry and answers go out at this granularity.
TICK_S = 0.05
#: How often the status line is offered to ``BridgeOptions.status``, s.
STATUS_PERIOD_S = 0.5


@dataclass
class BridgeOptions:
    """What ``emberline ground`` was asked to do (see ``ground.cli``)."""

    connect: Sequence[str]
    origin: GeoOrigin
    swarm: str = "emberline"
    key: bytes | None = None
    #: Mutual TLS identity (``transport.tls.TlsIdentity``, CN ``ground``; None: plain TCP).
    tls: object | None = None
    mavlink: Sequence[str] = ()
    mavlink_key: bytes | None = None
    tak: Sequence[str] = ()
    geojson: str | None = None
    kml: str | None = None
    incident: str = "Emberline incident"
    http: str | None = None
    duration_s: float | None = None
    parent_pid: int | None = None
    map_cell_m: float = 1.0
    #: receives the status line every ``STATUS_PERIOD_S`` (a ``transport.console``
    #: ``StatusPrinter``, whose ``end()`` is called before the closing line; None: quiet)
    status: Callable[[str], None] | None = None
    counts: dict = field(default_factory=dict)


class Outputs:
    """The outputs of one bridge, each behind its own error counter.

    ``wall_clock`` is the time the MAVLink responders answer a GCS at (Unix seconds): the
    live bridge's ``time.time``, a replay's clock of the sortie it replays.
    """

    def __init__(
        self,
        opts: BridgeOptions,
        picture: TeamPicture,
        lock: threading.Lock,
        wall_clock: Callable[[], float] = time.time,
    ) -> None:
        self.opts, self.pic, self.lock = opts, picture, lock
        self.wall_clock = wall_clock
        self.mavlink, self.tak, self.web, self._responders = [], [], None, []
        self._stop = threading.Event()
        self.errors: dict[str, int] = {}
        self._files_rev = self._web_rev = -1
        self._next_files_s = self._next_web_s = self._next_tak_s = 0.0
        self.files_written = 0
        try:
            self._open()
        except BaseException:
            self.close()  # what was already bound is released: a port in use leaks nothing
            raise

    def _open(self) -> None:
        opts = self.opts
        for spec in opts.mavlink:
            kind, address = parse_mavlink_spec(spec)
            link = UdpLink(address, "out" if kind == "udpout" else "in")
            gw = MavlinkGateway(opts.origin, signing_key=opts.mavlink_key)
            self.mavlink.append((spec, link, gw))
        for spec in opts.tak:
            kind, address = parse_tak_spec(spec)
            self.tak.append(
                (spec, UdpLink(address, "out") if kind == "udp" else TcpOutput(address))
            )
        if opts.http:
            host, _, port = opts.http.rpartition(":")
            self.web = WebMap(host or "127.0.0.1", int(port)).start()
        # a GCS's requests are answered at once, by a thread per link that waits on its socket
        # (the main loop's tick would add up to TICK_S to each of a fence download's ~70 trips)
        self._responders = [
            threading.Thread(
                target=self._respond, args=(spec, link, gw), daemon=True, name=f"ground-mavlink-{k}"
            )
            for k, (spec, link, gw) in enumerate(self.mavlink)
        ]
        for t in self._responders:
            t.start()

    def guarded(self, name: str, fn, *args) -> None:
        try:
            fn(*args)
        except Exception:  # an output's fault never stops the others
            self.errors[name] = self.errors.get(name, 0) + 1

    def step(self, wall_s: float, mono_s: float) -> None:
        now = self.pic.now_s(wall_s)
        for spec, link, gw in self.mavlink:
            self.guarded(spec, self._mavlink, link, gw, now)
        if now is None:
            return
        if self.tak and mono_s >= self._next_tak_s:
            self._next_tak_s = mono_s + 1.0
            for spec, link in self.tak:
                self.guarded(spec, self._tak, link, now, mono_s)
        if self.pic.revision != self._files_rev and mono_s >= self._next_files_s:
            self._files_rev, self._next_files_s = self.pic.revision, mono_s + 1.0
            self.guarded("files", self._files, now)
        if (
            self.web is not None
            and self.pic.revision != self._web_rev
            and mono_s >= self._next_web_s
        ):
            self._web_rev, self._next_web_s = self.pic.revision, mono_s + 0.2
            self.guarded("http", self._publish_web, now)

    def _mavlink(self, link: UdpLink, gw: MavlinkGateway, now: float | None) -> None:
        if now is not None:
            link.send(gw.tick(self.pic, now))

    def _respond(self, spec: str, link: UdpLink, gw: MavlinkGateway) -> None:
        while not self._stop.is_set():
            try:
                readable, _, _ = select.select([link], [], [], 0.2)
            except (OSError, ValueError):
                return  # the socket closed
            if not readable:
                continue
            with self.lock:
                now = self.pic.now_s(self.wall_clock())
                self.guarded(spec, self._answer, link, gw, now)

    def _answer(self, link: UdpLink, gw: MavlinkGateway, now: float | None) -> None:
        for data in link.poll():  # each datagram on its own: one bad one loses no other
            if now is not None:
                self.guarded(
                    f"{link.address[0]}:{link.address[1]}", self._reply, link, gw, data, now
                )

    def _reply(self, link: UdpLink, gw: MavlinkGateway, data: bytes, now: float) -> None:
        link.send(gw.receive(data, self.pic, now))

    def _tak(self, link, now: float, mono_s: float) -> None:
        events = picture_events(
            self.pic, self.opts.origin, now, swarm=self.opts.swarm, epoch_unix_s=self._epoch()
        )
        link.send(events)

    def _epoch(self) -> float | None:
        """Unix time of mission t = 0 (the picture's clock runs on time.time())."""
        return self.pic.clock.offset_s

    def _files(self, now: float) -> None:
        if not (self.opts.geojson or self.opts.kml):
            return
        fc = picture_geojson(
            self.pic, self.opts.origin, now, incident=self.opts.incident, epoch_unix_s=self._epoch()
        )
        if self.opts.geojson:
            write_atomic(self.opts.geojson, geojson_text(fc))
        if self.opts.kml:
            write_atomic(self.opts.kml, picture_kml(fc, name=self.opts.incident))
        self.files_written += 1

    def _publish_web(self, now: float) -> None:
        snap = self.pic.snapshot(now)
        snap["origin"] = vars(self.opts.origin)
        self.web.publish(json.dumps(snap, separators=(",", ":")).encode())

    def publish_empty(self) -> None:
        if self.web is not None:
            empty = TeamPicture().snapshot(0.0)
            empty["origin"] = vars(self.opts.origin)
            self.web.publish(json.dumps(empty).encode())

    def counts(self) -> dict:
        out = {"errors": dict(self.errors), "files_written": self.files_written}
        for spec, link, gw in self.mavlink:
            out[spec] = {**{f"udp_{k}": v for k, v in link.counts.items()}, **gw.counts}
        for spec, link in self.tak:
            out[spec] = dict(link.counts)
        if self.web is not None:
            out["http"] = dict(self.web.counts)
        return out

    def close(self) -> None:
        self._stop.set()
        for t in self._responders:
            t.join(2.0)
        for _, link, _ in self.mavlink:
            link.close()
        for _, link in self.tak:
            link.close()
        if self.web is not None:
            self.web.close()


def _open_bus(opts: BridgeOptions, stop: threading.Event, t0: float, say):
    """The Zenoh bus, retrying with backoff while no router answers (said once)."""
    from transport.zenoh_bus import ZenohBus
    from transport.zenoh_config import ZenohBusError

    backoff, told = 0.5, False
    while not stop.is_set():
        try:
            return ZenohBus(
                GROUND_ID, opts.swarm, connect=opts.connect, mode="client",
                subscriptions=("guidance", "state/*"), liveliness=False, tls=opts.tls,
            )  # fmt: skip
        except ZenohBusError as exc:
            if exc.kind != "unreachable":
                raise
            if not told:
                say(f"no router at {', '.join(opts.connect)} yet; retrying (Ctrl-C to stop)")
                told = True
        if opts.duration_s is not None and time.monotonic() - t0 >= opts.duration_s:
            return None
        stop.wait(backoff)
        backoff = min(10.0, 2 * backoff)
    return None


def run_bridge(opts: BridgeOptions, stop: threading.Event | None = None) -> int:
    """Bridge until the duration, ``stop``, the parent's death or a signal; the exit status.

    Raises
    ------
    ground.links.LinkError
        An output cannot be set up (a port in use, a bad spec): nothing started.
    transport.zenoh_config.ZenohBusError
        The bus cannot be opened for another reason than a router not there yet.
    """
    stop = stop or threading.Event()
    with stop_on_signals(stop) as signalled:
        return _bridge(opts, stop, signalled)


def _bridge(opts: BridgeOptions, stop: threading.Event, signalled: list[int]) -> int:
    picture = TeamPicture(opts.key, map_cell_m=opts.map_cell_m)
    lock = threading.Lock()  # the picture, between this loop and the MAVLink responders
    outputs = Outputs(opts, picture, lock)  # may raise LinkError: nothing is running yet
    outputs.publish_empty()
    if outputs.web is not None:
        say(f"live map at {outputs.web.url}")
    t0 = time.monotonic()
    bus = None
    next_status = time.monotonic()
    try:
        bus = _open_bus(opts, stop, t0, say)
        if bus is not None:
            say(f"connected to {', '.join(opts.connect)}; listening to swarm {opts.swarm!r}")
        while bus is not None and not stop.is_set():
            mono = time.monotonic()
            if opts.duration_s is not None and mono - t0 >= opts.duration_s:
                break
            if opts.parent_pid is not None and os.getppid() != opts.parent_pid:
                break
            bus.wait(TICK_S)
            wall = time.time()
            with lock:
                for key, sender, payload in bus.receive(mono - t0):
                    outputs.guarded("picture", picture.offer, key, sender, payload, wall)
                outputs.step(wall, time.monotonic())
                if opts.status is not None and mono >= next_status:
                    next_status = mono + STATUS_PERIOD_S
                    opts.status(status_line(picture, wall))
    finally:
        end = getattr(opts.status, "end", None)
        if end is not None:
            end()
        if bus is not None:
            bus.close()
        outputs.close()
    opts.counts.update(picture=dict(picture.counts), outputs=outputs.counts())
    say(summary_line(picture, outputs, opts))
    signum = signalled[0] if signalled else None
    return signal_exit_code(signum, launched=opts.parent_pid is not None)


def say(text: str) -> None:
    """One line of the bridge's own on stderr."""
    print(f"emberline ground: {text}", file=sys.stderr, flush=True)


@contextlib.contextmanager
def stop_on_signals(stop: threading.Event):
    """SIGTERM and SIGINT set ``stop`` while inside (main thread only); yields the list the
    signals received are appended to, and restores the previous handlers on the way out."""
    signalled: list[int] = []
    previous = {}
    if threading.current_thread() is threading.main_thread():

        def on_signal(signum, _frame):
            signalled.append(signum)
            stop.set()

        for signum in (signal.SIGTERM, signal.SIGINT):
            previous[signum] = signal.signal(signum, on_signal)
    try:
        yield signalled
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


def status_line(picture: TeamPicture, wall_s: float) -> str:
    now = picture.now_s(wall_s)
    c = picture.counts
    age = None if now is None else picture.guidance_age_s(now)
    leader = "-" if picture.leader is None else picture.leader
    clock = "t=     -" if now is None else f"t={now:6.1f}s"
    return (
        f"{clock}  {len(picture.uavs)} UAVs, leader {leader}, "
        f"guidance age {'-' if age is None else f'{age:.1f} s'}, {c['guidance']} guidance / "
        f"{c['state']} beacons / {c['malformed'] + c['unauthenticated']} dropped, "
        f"map {picture.firemap.burned_area_m2() / 1e4:.2f} ha from {picture.firemap.views} views"
    )


def summary_line(picture: TeamPicture, outputs: Outputs, opts: BridgeOptions) -> str:
    c = picture.counts
    files = [f for f in (opts.geojson, opts.kml) if f]
    if files and outputs.files_written:
        wrote = f"wrote {', '.join(files)}"
    elif files:
        wrote = f"no file written ({', '.join(files)}): no guidance arrived"
    else:
        wrote = "no files asked for"
    errors = sum(outputs.errors.values())
    return (
        f"{c['guidance']} guidance, {c['state']} beacons, {c['malformed']} malformed, "
        f"{c['unauthenticated']} unauthenticated; {wrote}; {errors} output errors"
    )
