"""The flight recording's layout (``mission.mcap``), shared by the recorder and its readers.

``swarm.recorder`` writes a mission as MCAP; ``emberline report`` and ``emberline ground
--replay`` read it back. What both need lives here, below ``swarm`` (the ground bridge must not
import it): the topic names, how the raw radio frames are stored, the clock, and a reader that
survives a torn file.

Raw radio frames are stored exactly as they went on the air, one channel per sender and key:
``/radio/<sender>/guidance`` and ``/radio/<sender>/state``, message encoding ``emberline-wire``,
schema named after the wire format's spec (``codec/SPEC.md``) and version, so that
``codec.decode`` reads a recording again. A mission on simulated time also keeps what its ground
station heard over its own (impaired) link under ``/ground/heard/<sender>/<key>`` (the fire
map's figures are computed from those).

Time: every message's ``log_time`` is ``base_ns + round(t_s * 1e9)`` for mission time ``t_s``;
``base_ns`` (the Unix time of mission t = 0 in ns; on simulated time, the wall-clock time the
mission started, so that a viewer shows a real date) is in the ``emberline.mission`` metadata.
:func:`mission_s` inverts it.

Reading (:func:`read_recording`) goes record by record through the file with the ``mcap``
library's stream reader, so a file whose writer was killed (no summary, a torn last chunk)
gives everything up to its last whole chunk; ``complete`` says whether the footer was reached.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from codec.layout import VERSION as WIRE_VERSION

__all__ = [
    "FILE_NAME",
    "RADIO_ENCODING",
    "RADIO_SCHEMA",
    "RADIO_SCHEMA_ENCODING",
    "TOPICS",
    "Recording",
    "RecordingError",
    "heard_topic",
    "mission_s",
    "parse_radio_topic",
    "radio_topic",
    "read_recording",
    "s_to_ns",
]

#: The recording's name beside a mission's other files.
FILE_NAME = "mission.mcap"
#: The raw frames' message encoding and schema: the wire format's spec, name and version.
RADIO_ENCODING = "emberline-wire"
RADIO_SCHEMA = f"Emberline wire format, version {WIRE_VERSION} (codec/SPEC.md)"
RADIO_SCHEMA_ENCODING = "emberline-wire-spec"

#: The fixed topics (per-agent ones are built by the functions below).
TOPICS = {
    "truth": "/emberline/truth",  # the truth records as the runtimes sent them (JSON)
    "events": "/emberline/events",  # events.jsonl's objects (JSON)
    "reports": "/emberline/reports",  # the agents' transport reports (JSON)
    "log": "/events",  # mode/role/handover and chaos events (foxglove.Log)
    "tf": "/tf",  # foxglove.FrameTransforms: enu -> agent<i>
    "leader_geojson": "/leader/perimeter/geojson",  # the perimeter the leader sent
    "leader_scene": "/leader/perimeter/scene",
    "truth_geojson": "/truth/perimeter/geojson",  # the sim's true perimeter
    "truth_scene": "/truth/perimeter/scene",
    "thermal": "/leader/thermal",  # foxglove.CompressedImage, with --record-frames
    "rgb": "/leader/rgb",
}
#: The local ENU frame's id (FrameTransforms' parent, PoseInFrame's frame).
ENU_FRAME = "enu"


#: Every MCAP file's first (and last) 8 bytes.
_MAGIC = b"\x89MCAP0\r\n"


class RecordingError(ValueError):
    """A file is not a readable mission recording (the message names the file and why)."""


def s_to_ns(t_s: float) -> int:
    """Mission seconds → integer ns (the recording's resolution)."""
    return round(t_s * 1e9)


def mission_s(log_time_ns: int, base_ns: int) -> float:
    """A message's mission time from its ``log_time`` (exactly what the recorder was given,
    to the ns: the live mission is fed the same rounded time)."""
    return (log_time_ns - base_ns) / 1e9


def radio_topic(key: str, sender: int) -> str:
    """``/radio/<sender>/guidance`` or ``/radio/<sender>/state`` for a Zenoh key."""
    return f"/radio/{int(sender)}/{'guidance' if key == 'guidance' else 'state'}"


def heard_topic(key: str, sender: int) -> str:
    """What a mission's ground station heard on its own link (simulated time only)."""
    return f"/ground/heard/{int(sender)}/{'guidance' if key == 'guidance' else 'state'}"


def parse_radio_topic(topic: str) -> tuple[str, int] | None:
    """``(zenoh key, sender)`` of a raw radio or heard topic, else None."""
    parts = topic.strip("/").split("/")
    if len(parts) == 3 and parts[0] == "radio":
        sender, kind = parts[1], parts[2]
    elif len(parts) == 4 and parts[:2] == ["ground", "heard"]:
        sender, kind = parts[2], parts[3]
    else:
        return None
    if not sender.isdigit() or kind not in ("guidance", "state"):
        return None
    return ("guidance" if kind == "guidance" else f"state/{sender}"), int(sender)


@dataclass
class Recording:
    """A recording read back: its metadata and the messages of the topics asked for, in the
    order they were written (``(topic, log_time_ns, data)``)."""

    path: Path
    metadata: dict[str, dict] = field(default_factory=dict)
    messages: list[tuple[str, int, bytes]] = field(default_factory=list)
    complete: bool = False
    #: why reading stopped early (a torn tail), or None
    stopped: str | None = None

    @property
    def base_ns(self) -> int:
        return int(self.mission.get("base_ns", 0))

    @property
    def mission(self) -> dict:
        """The ``emberline.mission`` metadata, its values decoded from JSON."""
        return self.metadata.get("emberline.mission", {})

    def require_mission(self) -> dict:
        """The ``emberline.mission`` metadata; RecordingError naming the file when there is
        none (cut short before it, or not a mission recording)."""
        if not self.mission:
            why = (
                f"cut short before its emberline.mission metadata ({self.stopped})"
                if self.stopped
                else "no emberline.mission metadata (not a mission recording)"
            )
            raise RecordingError(f"{self.path}: {why}")
        return self.mission

    @property
    def outcome(self) -> dict:
        """The ``emberline.outcome`` metadata (written when the file was finalised)."""
        return self.metadata.get("emberline.outcome", {})

    def json_messages(self, topic: str) -> list[dict]:
        out = []
        for t, _, data in self.messages:
            if t == topic:
                obj = json.loads(data)
                out.extend(obj if isinstance(obj, list) else [obj])
        return out


def read_recording(path, topics=None) -> Recording:
    """Read ``path`` record by record (tolerating a torn tail); keep the messages of
    ``topics`` (a set of names, or a callable on the topic; None: all).

    Raises RecordingError (one line naming the file) when it is missing, empty, not MCAP,
    or cut short before its first record.
    """
    from mcap.records import Channel, Footer, Message, Metadata
    from mcap.stream_reader import StreamReader

    path = Path(path)
    rec = Recording(path)
    want = topics if callable(topics) or topics is None else topics.__contains__
    try:
        f = path.open("rb")
    except OSError as exc:
        raise RecordingError(f"{path}: cannot read it ({exc.strerror})") from None
    channels: dict[int, str] = {}
    with f:
        head = f.read(len(_MAGIC))
        if head != _MAGIC:
            what = "an empty file" if not head else "no MCAP magic at its start"
            raise RecordingError(f"{path}: not an MCAP file ({what})")
        f.seek(0)
        records: Iterator = StreamReader(f, skip_magic=False).records
        n = 0
        while True:
            try:
                record = next(records)
            except StopIteration:
                break
            # a torn tail fails in the reader, the decompressor or struct, whichever it hits
            except Exception as exc:
                if rec.complete:
                    break  # the footer was read: only the closing magic is missing
                size = path.stat().st_size
                why = f"{type(exc).__name__}{f': {exc}' if str(exc) else ''}"
                if n == 0:
                    raise RecordingError(
                        f"{path}: cut short before its first record ({size} bytes)"
                    ) from None
                rec.stopped = f"torn after {n} whole records of its {size} bytes: {why}"
                break
            n += 1
            if isinstance(record, Channel):
                channels[record.id] = record.topic
            elif isinstance(record, Message):
                topic = channels.get(record.channel_id)
                if topic is not None and (want is None or want(topic)):
                    rec.messages.append((topic, record.log_time, record.data))
            elif isinstance(record, Metadata):
                rec.metadata[record.name] = {k: json.loads(v) for k, v in record.metadata.items()}
            elif isinstance(record, Footer):
                rec.complete = True
    return rec
