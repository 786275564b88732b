"""Ground-station bridge: the latest perimeter from the swarm's guidance as GeoJSON in WGS84.

``emberline ground --connect ENDPOINT --swarm NAME --origin LAT,LON,ALT --out FILE.geojson``
subscribes to ``guidance`` (never publishing on a radio key), hands each payload to the
sans-I/O :class:`~ground.tracker.GuidanceTracker` and rewrites FILE atomically whenever the
newest guidance changes. Agents work in a local ENU frame in metres; the conversion to WGS84
is ``pipeline.geodesy``'s, from the mission origin.
"""

from __future__ import annotations

import json
import os
import signal
import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path

from ground.tracker import GuidanceTracker
from pipeline.geodesy import GeoOrigin

__all__ = ["GROUND_ID", "run_ground"]

#: Id the bridge uses on the bus (it never publishes radio keys).
GROUND_ID = 254


def _write_atomic(path: Path, obj: dict) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(obj) + "\n")
    os.replace(tmp, path)


def run_ground(
    *,
    connect: Sequence[str],
    swarm: str,
    origin: GeoOrigin,
    out_path: str,
    duration_s: float | None = None,
    parent_pid: int | None = None,
    stop: threading.Event | None = None,
    key=None,
) -> int:
    """Bridge until SIGTERM/SIGINT (or ``duration_s``); returns the exit code.

    ``key`` is the swarm's authentication key (None: frames are not authenticated).
    """
    from transport.zenoh_bus import ZenohBus

    stop = stop or threading.Event()
    if threading.current_thread() is threading.main_thread():
        for signum in (signal.SIGTERM, signal.SIGINT):
            signal.signal(signum, lambda *_: stop.set())
    path = Path(out_path)
    bus = ZenohBus(
        GROUND_ID,
        swarm,
        connect=connect,
        mode="client",
        subscriptions=("guidance",),
        liveliness=False,
    )
    tracker = GuidanceTracker(origin, key)
    t0 = time.monotonic()
    try:
        while not stop.is_set():
            if duration_s is not None and time.monotonic() - t0 >= duration_s:
                break
            if parent_pid is not None and os.getppid() != parent_pid:
                break
            bus.wait(0.5)
            for _key, _sender, payload in bus.receive(time.monotonic() - t0):
                geojson = tracker.offer(payload)
                if geojson is not None:
                    _write_atomic(path, geojson)
    finally:
        bus.close()
    counts = tracker.counts
    print(
        f"emberline ground: {counts['guidance']} guidance, {counts['malformed']} malformed, "
        f"{counts['written']} written to {path}",
        file=sys.stderr,
    )
    return 0
