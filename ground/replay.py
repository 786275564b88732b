"""``emberline ground --replay mission.mcap [--speed 4]``: a recorded sortie into the bridge's
outputs (GeoJSON/KML, MAVLink, TAK, the web map) as if it were flying now.

The recording's raw radio frames (``/radio/<sender>/guidance|state``, the bytes that went on
the air; ``ground.recording``) are fed to the same :class:`~ground.picture.TeamPicture` and the
same outputs as the live bridge (``ground.bridge``), each at its recorded mission time divided
by ``speed``. The picture runs on a replay clock: a frame recorded ``dt`` mission seconds after
the first is offered at ``start + dt`` (Unix seconds), so ages, staleness and the fire map's
stretches are those of the sortie, and CoT and GeoJSON carry times from the replay's start.
Output rates (files once a second, TAK once a second, the web map five times) are per real
second. It stops at the recording's end, ``duration_s``, ``stop``, SIGTERM or Ctrl-C.
"""

from __future__ import annotations

import threading
import time

from ground.bridge import (
    STATUS_PERIOD_S,
    TICK_S,
    BridgeOptions,
    Outputs,
    say,
    status_line,
    stop_on_signals,
    summary_line,
)
from ground.picture import TeamPicture
from ground.recording import Recording, mission_s, parse_radio_topic, read_recording
from transport.console import signal_exit_code

__all__ = ["radio_frames", "run_replay"]


def radio_frames(recording: Recording) -> list[tuple[float, str, int, bytes]]:
    """``(mission t_s, zenoh key, sender, payload)`` of every frame on the air, in time order
    (stable: frames of one instant keep their recorded order)."""
    frames = []
    for topic, ns, data in recording.messages:
        if topic.startswith("/radio/"):
            parsed = parse_radio_topic(topic)
            if parsed is not None:
                frames.append((mission_s(ns, recording.base_ns), parsed[0], parsed[1], data))
    frames.sort(key=lambda f: f[0])
    return frames


def load(path) -> Recording:
    """The recording's radio frames and metadata (RecordingError when it is not one)."""
    return read_recording(path, topics=lambda t: t.startswith("/radio/"))


def run_replay(
    opts: BridgeOptions,
    recording: Recording,
    speed: float = 1.0,
    stop: threading.Event | None = None,
) -> int:
    """Replay ``recording`` into ``opts``' outputs at ``speed``; the exit status."""
    stop = stop or threading.Event()
    with stop_on_signals(stop) as signalled:
        return _replay(opts, recording, speed, stop, signalled)


def _replay(
    opts: BridgeOptions,
    recording: Recording,
    speed: float,
    stop: threading.Event,
    signalled: list[int],
) -> int:
    frames = radio_frames(recording)
    picture = TeamPicture(opts.key, map_cell_m=opts.map_cell_m)
    lock = threading.Lock()
    outputs = Outputs(opts, picture, lock)  # may raise LinkError: nothing is running yet
    outputs.publish_empty()
    if outputs.web is not None:
        say(f"live map at {outputs.web.url}")
    span = frames[-1][0] - frames[0][0] if frames else 0.0
    say(
        f"replaying {len(frames)} radio frames ({span:.1f} s of mission) from "
        f"{recording.path} at {speed:g}x"
    )
    if not recording.complete:
        say(f"{recording.path} was not finalised: replaying up to its last whole chunk")
    t0 = frames[0][0] if frames else 0.0
    start_wall, start_mono = time.time(), time.monotonic()
    # a GCS's requests are answered at the sortie's instant being replayed, not at the wall's
    outputs.wall_clock = lambda: start_wall + (time.monotonic() - start_mono) * speed
    virtual_wall = start_wall  # the sortie's instant replayed so far, as a wall time
    next_status = start_mono
    k = 0
    try:
        while not stop.is_set():
            mono = time.monotonic()
            if opts.duration_s is not None and mono - start_mono >= opts.duration_s:
                break
            t_now = t0 + (mono - start_mono) * speed  # the sortie's mission time, replayed
            virtual_wall = start_wall + (t_now - t0)
            with lock:
                while k < len(frames) and frames[k][0] <= t_now:
                    t_s, key, sender, payload = frames[k]
                    wall = start_wall + (t_s - t0)
                    outputs.guarded("picture", picture.offer, key, sender, payload, wall)
                    k += 1
                outputs.step(virtual_wall, mono)
                if opts.status is not None and mono >= next_status:
                    next_status = mono + STATUS_PERIOD_S
                    opts.status(status_line(picture, virtual_wall))
            if k >= len(frames):
                break
            wait = (frames[k][0] - t_now) / speed
            stop.wait(min(TICK_S, max(0.0, wait)))
        # the last state goes out once more, whatever the output's own rate limit, at the
        # instant replayed (the last frame's at the recording's end; earlier when stopped)
        if k >= len(frames) and frames:
            virtual_wall = start_wall + (frames[-1][0] - t0)
        with lock:
            outputs.step(virtual_wall, time.monotonic() + 2)
    finally:
        end = getattr(opts.status, "end", None)
        if end is not None:
            end()
        outputs.close()
    opts.counts.update(picture=dict(picture.counts), outputs=outputs.counts(), replayed=k)
    say(f"replayed {k} of {len(frames)} frames; " + summary_line(picture, outputs, opts))
    return signal_exit_code(signalled[0] if signalled else None, launched=False)
