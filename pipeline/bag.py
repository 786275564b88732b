"""Reading a ROS 2 bag in MCAP as perceive's frames (``mcap`` + ``mcap-ros2-support``; no ROS).

A bag is one ``.mcap`` file or a rosbag2 directory (``metadata.yaml`` beside ``*_0.mcap``,
``*_1.mcap``…, read in the order ``metadata.yaml`` lists them). rosbag2's compression is read
too: zstd chunks (``--storage-preset-profile zstd_fast``), zstd per message
(``--compression-mode message``) and zstd per file (``--compression-mode file``:
``*_0.mcap.zstd``, read as a stream, so its topics are checked as it is read). The thermal and
RGB topics carry ``sensor_msgs/msg/Image`` or ``sensor_msgs/msg/CompressedImage`` (encodings in
:mod:`pipeline.image_decode`); the optional pose topic ``geometry_msgs/msg/PoseStamped``,
``PoseWithCovarianceStamped``, ``nav_msgs/msg/Odometry`` or ``sensor_msgs/msg/NavSatFix``
(read as :mod:`pipeline.ros_pose` says). Frames are paired by header stamp
(:mod:`pipeline.bag_frames`, :mod:`pipeline.bag_sync`); a topic whose stamps are unset (zero)
is paired by log time, while a clock that starts at zero (simulation time) keeps its zero. A
frame's ``t_s`` is its thermal stamp in seconds.

Every problem is a :class:`BagError` naming the bag, the topic and the time: a missing topic
(the message lists the topics that are there), a topic of the wrong type, an unknown encoding,
an unpaired frame inside the streams' spans (unless skipped; thermal frames before the RGB or
pose stream starts or after it ends are always left out, and counted), a truncated or damaged
file. A truncated file (a recorder killed before writing its summary) is read up to the cut:
the frames complete before it are yielded first, then the error says where the bag ends.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass

from .calibration import Calibration

__all__ = ["BagError", "BagTopics", "bag_files", "is_bag", "read_bag_frames", "topic_listing"]

IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")
POSE_TYPES = (
    "geometry_msgs/msg/PoseStamped",
    "geometry_msgs/msg/PoseWithCovarianceStamped",
    "nav_msgs/msg/Odometry",
    "sensor_msgs/msg/NavSatFix",
)


class BagError(ValueError):
    """A bag cannot be read as frames; the message names the bag, topic and time at fault."""


@dataclass(frozen=True)
class BagTopics:
    """The topics perceive reads, and the pairing tolerances in nanoseconds."""

    thermal: str
    rgb: str
    pose: str | None = None
    tolerance_ns: int = 20_000_000
    pose_tolerance_ns: int = 100_000_000


def is_bag(path: str) -> bool:
    """A ``.mcap`` file, or a rosbag2 directory: no ``frames.json``, and ``metadata.yaml`` or,
    from a recorder killed before it wrote ``metadata.yaml``, MCAP files."""
    if os.path.isfile(path):
        return True
    if not os.path.isdir(path) or os.path.isfile(os.path.join(path, "frames.json")):
        return False
    if os.path.isfile(os.path.join(path, "metadata.yaml")):
        return True
    try:
        return any(n.endswith(_SUFFIXES) for n in os.listdir(path))
    except OSError:
        return False


def _split_index(name: str) -> tuple:
    """``flight_10.mcap`` after ``flight_9.mcap``: rosbag2 numbers its split files."""
    stem = name.split(".", 1)[0]
    head, _, tail = stem.rpartition("_")
    return (head, int(tail), name) if tail.isdigit() else (stem, -1, name)


def bag_files(path: str) -> list[str]:
    """The MCAP files of a bag, in recording order."""
    if os.path.isfile(path):
        return [path]
    names: list[str] = []
    try:
        import yaml

        with open(os.path.join(path, "metadata.yaml"), encoding="utf-8") as fh:
            meta = yaml.safe_load(fh) or {}
        names = list(meta.get("rosbag2_bagfile_information", {}).get("relative_file_paths", []))
    except (OSError, ValueError, AttributeError, yaml.YAMLError):
        names = []
    if not names:  # no metadata.yaml (a recorder killed before writing it): the split order
        names = sorted((n for n in os.listdir(path) if n.endswith(_SUFFIXES)), key=_split_index)
    files = [os.path.join(path, n) for n in names if n.endswith(_SUFFIXES)]
    missing = [f for f in files if not os.path.isfile(f)]
    if missing:
        raise BagError(f"{path}: metadata.yaml lists {os.path.basename(missing[0])}, not found")
    if not files:
        raise BagError(
            f"{path}: a rosbag2 directory with no .mcap file (only MCAP is read; "
            "`ros2 bag convert` turns a .db3 bag into MCAP)"
        )
    return files


_SUFFIXES = (".mcap", ".mcap.zstd")
_MAGIC = b"\x89MCAP0\r\n"
_ZSTD_MAGIC = b"\x28\xb5\x2f\xfd"


def _zstd_file(path: str) -> bool:
    """A file compressed whole with zstd (rosbag2's ``--compression-mode file``)."""
    with open(path, "rb") as fh:
        return fh.read(len(_ZSTD_MAGIC)) == _ZSTD_MAGIC


def _open(path: str):
    """``path`` as a binary stream of MCAP (a zstd file decompressed as it is read)."""
    fh = open(path, "rb")  # noqa: SIM115 - the caller closes it
    if fh.read(len(_ZSTD_MAGIC)) != _ZSTD_MAGIC:
        fh.seek(0)
        return fh
    import io

    import zstandard

    fh.seek(0)
    return io.BufferedReader(zstandard.ZstdDecompressor().stream_reader(fh, closefd=True))


def _message_data(data: bytes) -> bytes:
    """A message's CDR bytes (rosbag2's ``--compression-mode message`` zstd-compresses each;
    CDR starts with its encapsulation header, never with zstd's magic)."""
    if data[:4] != _ZSTD_MAGIC:
        return data
    import zstandard

    return zstandard.ZstdDecompressor().decompressobj().decompress(data)


def _check_magic(path: str, name: str) -> None:
    try:
        with _open(path) as fh:
            head = fh.read(len(_MAGIC))
    except OSError as exc:
        raise BagError(f"{name}: cannot read {path} ({exc.strerror})") from exc
    except Exception as exc:  # zstandard.ZstdError: a damaged compressed file
        raise BagError(f"{name}: {os.path.basename(path)} does not decompress ({exc})") from exc
    if head != _MAGIC:
        what = "a SQLite (.db3) rosbag2 file" if head.startswith(b"SQLite f") else "not MCAP"
        raise BagError(
            f"{name}: {os.path.basename(path)} is {what}; perceive reads ROS 2 bags in MCAP "
            "(`ros2 bag convert` turns a .db3 bag into MCAP) or a frame directory"
        )


def t_text(ns: int) -> str:
    return f"t={ns / 1e9:.3f} s"


class _Bag:
    """One pass over a bag's files: topic checks, then messages in order."""

    def __init__(self, path: str, topics: BagTopics) -> None:
        self.path = path
        self.name = os.path.basename(os.path.normpath(path))
        self.topics = topics
        self.files = bag_files(path)
        for f in self.files:
            _check_magic(f, self.name)
        #: topic -> (type, messages; None: unknown, a summary without statistics), as far as known
        self.seen: dict[str, tuple[str, int | None]] = {}
        self.summarised: set[str] = set()  # the files whose summary was read (counted there)
        self.complete = True

    def survey_only(self) -> None:
        """Read each file's summary: the topics there; a missing or mistyped topic is an error
        here, before anything is perceived (a file with no summary is checked as it is read)."""
        from mcap.exceptions import McapError
        from mcap.reader import make_reader

        for f in self.files:
            if _zstd_file(f):  # a stream: its topics are checked as it is read
                self.complete = False
                continue
            try:
                with open(f, "rb") as fh:
                    summary = make_reader(fh).get_summary()
            except OSError as exc:
                raise BagError(f"{self.name}: cannot read {f} ({exc.strerror})") from exc
            except (McapError, ValueError, EOFError):
                summary = None
            if summary is None:
                self.complete = False
                continue
            stats = summary.statistics  # optional in MCAP: without it, counts are unknown
            for ch in summary.channels.values():
                schema = summary.schemas.get(ch.schema_id)
                kind = _kind(schema.name if schema else "")
                n = None if stats is None else int(stats.channel_message_counts.get(ch.id, 0))
                self._count(ch.topic, kind, n)
            self.summarised.add(f)

    def _count(self, topic: str, kind: str, n: int | None) -> None:
        old = self.seen.get(topic, (kind, 0))[1]
        self.seen[topic] = (kind, None if old is None or n is None else old + n)

    def survey(self) -> None:
        """:meth:`survey_only`, then the topic checks when every file had its summary."""
        self.survey_only()
        if self.complete:
            self.check_topics()

    def check_topics(self) -> None:
        t = self.topics
        for role, topic, allowed in (
            ("thermal", t.thermal, IMAGE_TYPES),
            ("RGB", t.rgb, IMAGE_TYPES),
            ("pose", t.pose, POSE_TYPES),
        ):
            if topic is None:
                continue
            if topic not in self.seen or self.seen[topic][1] == 0:
                raise BagError(f"{self.name}: no {role} topic {topic!r}; {self.listing()}")
            kind = self.seen[topic][0]
            if kind not in allowed:
                raise BagError(
                    f"{self.name}: {role} topic {topic} is {kind}, not "
                    f"{' or '.join(a.split('/')[-1] for a in allowed)}"
                )

    def listing(self) -> str:
        if not self.seen and not self.complete:
            return "its topics are known only as it is read (no summary: cut short, or zstd whole)"
        if not self.seen:
            return "the bag has no topics"
        items = ", ".join(
            f"{k} ({v[0]}, {'?' if v[1] is None else v[1]})" for k, v in sorted(self.seen.items())
        )
        return f"its topics (type, messages): {items}"

    def messages(self) -> Iterator[tuple[str, str, int, object]]:
        """``(topic, type, log_time_ns, decoded message)`` of the wanted topics, in order;
        a truncated or damaged file raises :class:`BagError` after its readable messages."""
        import zstandard
        from mcap.exceptions import McapError
        from mcap.reader import NonSeekingReader, SeekingReader
        from mcap_ros2.decoder import DecoderFactory

        wanted = [x for x in (self.topics.thermal, self.topics.rgb, self.topics.pose) if x]
        for f in self.files:
            factory = DecoderFactory()  # per file: schema ids are a file's own
            last = None
            try:
                fh = _open(f)
            except OSError as exc:  # gone or unreadable since the survey
                raise Truncated(
                    f"{self.name}: cannot read {os.path.basename(f)} ({exc.strerror}); "
                    "the frames before it are perceived"
                ) from exc
            with fh:
                it = None
                if fh.seekable():  # not a zstd file, read as a stream
                    try:
                        reader = SeekingReader(fh)
                        reader.get_summary()
                        it = reader.iter_messages(topics=wanted, log_time_order=True)
                    except (McapError, ValueError, EOFError):
                        fh.seek(0)  # no summary: every record in file order, every topic seen
                if it is None:
                    it = NonSeekingReader(fh).iter_messages(log_time_order=False)
                try:
                    for schema, channel, message in it:
                        kind = _kind(schema.name if schema else "")
                        if f not in self.summarised:
                            self._count(channel.topic, kind, 1)
                        last = (channel.topic, message.log_time)
                        if channel.topic in wanted:
                            yield (
                                channel.topic,
                                kind,
                                message.log_time,
                                self._decode(factory, schema, channel, message),
                            )
                except (McapError, EOFError, ValueError, zstandard.ZstdError) as exc:
                    if isinstance(exc, BagError):
                        raise
                    part = "" if len(self.files) == 1 else f" ({os.path.basename(f)})"
                    where = (
                        "before its first message"
                        if last is None
                        else f"after {last[0]} at log {t_text(last[1])}"
                    )
                    raise Truncated(
                        f"{self.name}{part}: truncated or damaged {where} "
                        f"({type(exc).__name__}); the frames before it are perceived"
                    ) from exc

    def _decode(self, factory, schema, channel, message):
        at = f"{self.name}: topic {channel.topic} at log {t_text(message.log_time)}"
        decode = factory.decoder_for(channel.message_encoding, _ros2msg(schema))
        if decode is None:
            enc = schema.encoding if schema else "no"
            raise BagError(
                f"{at}: cannot decode {channel.message_encoding!r} messages with {enc!r} "
                "schema (ROS 2 CDR with ros2msg schemas, or ros2idl ones of "
                f"{', '.join(t.split('/')[-1] for t in _builtin_msgdefs())})"
            )
        try:
            return decode(_message_data(message.data))
        except Exception as exc:  # any decoder failure is a damaged message
            raise BagError(
                f"{at}: the message does not decode as {schema.name} ({type(exc).__name__}: {exc})"
            ) from exc


def _builtin_msgdefs() -> dict[str, str]:
    from .bag_write import MSGDEFS

    return MSGDEFS


def _ros2msg(schema):
    """``schema``, or for a standard type stored as ``ros2idl`` (rosbag2 stores IDL for types
    it has no .msg file of) the same type's .msg definition: both give the same CDR layout."""
    if schema is None or schema.encoding != "ros2idl":
        return schema
    msgdef = _builtin_msgdefs().get(_kind(schema.name))
    if msgdef is None:
        return schema
    from mcap.records import Schema

    return Schema(id=schema.id, name=schema.name, encoding="ros2msg", data=msgdef.encode())


class Truncated(BagError):
    """The bag ends or breaks part-way (raised after the frames complete before it)."""


def _kind(name: str) -> str:
    """A type name as ROS 2 spells it (``sensor_msgs/Image`` -> ``sensor_msgs/msg/Image``)."""
    parts = name.split("/")
    return f"{parts[0]}/msg/{parts[1]}" if len(parts) == 2 else name


def read_bag_frames(
    path: str,
    topics: BagTopics,
    cal: Calibration,
    *,
    skip_unpaired: bool = False,
    on_skip: Callable[[str], None] | None = None,
) -> Iterator:
    """The bag's synchronised frames as :class:`pipeline.perceive.SourceFrame`, in order.

    The topics are checked now (a missing or mistyped topic raises :class:`BagError` before
    any frame); the rest as the frames are read. An unpaired thermal frame raises
    :class:`BagError`, or with ``skip_unpaired`` is passed to ``on_skip`` as a message and left
    out.
    """
    from .bag_frames import need_origin, synced_frames

    bag = _Bag(path, topics)
    bag.survey()
    if topics.pose and bag.seen.get(topics.pose, ("",))[0] == "sensor_msgs/msg/NavSatFix":
        need_origin(topics.pose, cal)
    return synced_frames(bag, topics, cal, skip_unpaired, on_skip)


def topic_listing(path: str) -> str:
    """What topics a bag has, with their types and message counts (for error messages)."""
    bag = _Bag(path, BagTopics("", ""))
    bag.survey_only()
    return bag.listing()
