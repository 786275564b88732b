"""Reading a ROS 2 bag in MCAP as perceive's frames (``mcap`` + ``mcap-ros2-support``; no ROS).

A bag is one ``.mcap`` file or a rosbag2 directory (``metadata.yaml`` beside ``*_0.mcap``,
``*_1.mcap``…, read in the order ``metadata.yaml`` lists them). The thermal and RGB topics
carry ``sensor_msgs/msg/Image`` or ``sensor_msgs/msg/CompressedImage`` (encodings in
:mod:`pipeline.image_decode`); the optional pose topic ``geometry_msgs/msg/PoseStamped``,
``PoseWithCovarianceStamped``, ``nav_msgs/msg/Odometry`` or ``sensor_msgs/msg/NavSatFix``
(read as :mod:`pipeline.ros_pose` says). Frames are paired by header stamp
(:mod:`pipeline.bag_sync`); a zero stamp falls back to the log time. A frame's ``t_s`` is its
thermal header stamp in seconds.

Every problem is a :class:`BagError` naming the bag, the topic and the time: a missing topic
(the message lists the topics that are there), a topic of the wrong type, an unknown encoding,
an unpaired frame inside the streams' spans (unless skipped; thermal frames before the RGB or
pose stream starts or after it ends are always left out, and counted), a truncated or damaged
file. A truncated file (a recorder
killed before writing its summary) is read up to the cut: the frames complete before it are
yielded first, then the error says where the bag ends.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass

from .calibration import Calibration
from .image_decode import ImageDecodeError, check_sizes, from_ros_compressed, from_ros_image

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
    """A ``.mcap`` file, or a rosbag2 directory (``metadata.yaml`` and no ``frames.json``)."""
    if os.path.isfile(path):
        return True
    return (
        os.path.isdir(path)
        and os.path.isfile(os.path.join(path, "metadata.yaml"))
        and not os.path.isfile(os.path.join(path, "frames.json"))
    )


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
    if not names:
        names = sorted(n for n in os.listdir(path) if n.endswith(".mcap"))
    files = [os.path.join(path, n) for n in names if n.endswith(".mcap")]
    missing = [f for f in files if not os.path.isfile(f)]
    if missing:
        raise BagError(f"{path}: metadata.yaml lists {os.path.basename(missing[0])}, not found")
    if not files:
        raise BagError(
            f"{path}: a rosbag2 directory with no .mcap file (only MCAP is read; "
            "`ros2 bag convert` turns a .db3 bag into MCAP)"
        )
    return files


_MAGIC = b"\x89MCAP0\r\n"


def _check_magic(path: str, name: str) -> None:
    try:
        with open(path, "rb") as fh:
            head = fh.read(len(_MAGIC))
    except OSError as exc:
        raise BagError(f"{name}: cannot read {path} ({exc.strerror})") from exc
    if head != _MAGIC:
        what = "a SQLite (.db3) rosbag2 file" if head.startswith(b"SQLite f") else "not MCAP"
        raise BagError(
            f"{name}: {os.path.basename(path)} is {what}; perceive reads ROS 2 bags in MCAP "
            "(`ros2 bag convert` turns a .db3 bag into MCAP) or a frame directory"
        )


def _stamp_ns(msg, log_time_ns: int) -> int:
    st = msg.header.stamp
    ns = int(st.sec) * 1_000_000_000 + int(st.nanosec)
    return ns if ns else int(log_time_ns)


def _t(ns: int) -> str:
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
        self.seen: dict[str, tuple[str, int]] = {}  # topic -> (type, messages), as far as known
        self.complete = True

    def survey_only(self) -> None:
        """Read each file's summary: the topics there; a missing or mistyped topic is an error
        here, before anything is perceived (a file with no summary is checked as it is read)."""
        from mcap.exceptions import McapError
        from mcap.reader import make_reader

        for f in self.files:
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
            counts = summary.statistics.channel_message_counts if summary.statistics else {}
            for ch in summary.channels.values():
                schema = summary.schemas.get(ch.schema_id)
                kind = _kind(schema.name if schema else "")
                old = self.seen.get(ch.topic, (kind, 0))[1]
                self.seen[ch.topic] = (kind, old + int(counts.get(ch.id, 0)))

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
        if not self.seen:
            return "the bag has no topics"
        items = ", ".join(f"{k} ({v[0]}, {v[1]})" for k, v in sorted(self.seen.items()))
        return f"its topics (type, messages): {items}"

    def messages(self) -> Iterator[tuple[str, str, int, object]]:
        """``(topic, type, log_time_ns, decoded message)`` of the wanted topics, in order;
        a truncated or damaged file raises :class:`BagError` after its readable messages."""
        from mcap.exceptions import McapError
        from mcap.reader import NonSeekingReader, SeekingReader
        from mcap_ros2.decoder import DecoderFactory

        wanted = [x for x in (self.topics.thermal, self.topics.rgb, self.topics.pose) if x]
        factory = DecoderFactory()
        for f in self.files:
            last = None
            with open(f, "rb") as fh:
                try:
                    reader = SeekingReader(fh)
                    reader.get_summary()
                    it = reader.iter_messages(topics=wanted, log_time_order=True)
                except (McapError, ValueError, EOFError):
                    fh.seek(0)  # no summary: every record in file order, every topic seen
                    it = NonSeekingReader(fh).iter_messages(log_time_order=False)
                try:
                    for schema, channel, message in it:
                        kind = _kind(schema.name if schema else "")
                        old = self.seen.get(channel.topic, (kind, 0))[1]
                        self.seen[channel.topic] = (kind, old + 1)
                        last = (channel.topic, message.log_time)
                        if channel.topic not in wanted:
                            continue
                        decode = factory.decoder_for(channel.message_encoding, schema)
                        if decode is None:
                            enc = schema.encoding if schema else "no"
                            raise BagError(
                                f"{self.name}: topic {channel.topic} at {_t(message.log_time)}: "
                                f"cannot decode {channel.message_encoding!r} messages with "
                                f"{enc!r} schema (ROS 2 CDR with ros2msg schemas only)"
                            )
                        yield channel.topic, kind, message.log_time, decode(message.data)
                except (McapError, EOFError, ValueError) as exc:
                    if isinstance(exc, BagError):
                        raise
                    part = "" if len(self.files) == 1 else f" ({os.path.basename(f)})"
                    where = (
                        "before its first message"
                        if last is None
                        else f"after {last[0]} at log {_t(last[1])}"
                    )
                    raise _Truncated(
                        f"{self.name}{part}: truncated or damaged {where} "
                        f"({type(exc).__name__}); the frames before it are perceived"
                    ) from exc


class _Truncated(BagError):
    """The bag ends or breaks part-way (raised after the frames complete before it)."""


def _kind(name: str) -> str:
    """A type name as ROS 2 spells it (``sensor_msgs/Image`` -> ``sensor_msgs/msg/Image``)."""
    parts = name.split("/")
    return f"{parts[0]}/msg/{parts[1]}" if len(parts) == 2 else name


def _image(role: str, topic: str, kind: str, msg, stamp_ns: int):
    try:
        if kind == "sensor_msgs/msg/CompressedImage":
            return from_ros_compressed(role, fmt=str(msg.format), data=bytes(msg.data))
        return from_ros_image(
            role,
            encoding=str(msg.encoding),
            height=int(msg.height),
            width=int(msg.width),
            step=int(msg.step),
            is_bigendian=int(msg.is_bigendian),
            data=bytes(msg.data),
        )
    except ImageDecodeError as exc:
        raise BagError(f"{topic} at {_t(stamp_ns)}: {exc}") from None


def _pose(topic: str, kind: str, msg, stamp_ns: int, cal: Calibration) -> dict | None:
    """A pose message as a camera pose (None: a NavSatFix with no fix, skipped)."""
    from . import ros_pose

    try:
        if kind == "sensor_msgs/msg/NavSatFix":
            if int(msg.status.status) < 0:
                return None
            assert cal.origin is not None
            return ros_pose.pose_from_fix(
                float(msg.latitude),
                float(msg.longitude),
                float(msg.altitude),
                cal.origin,
                cal.mount,
            )
        p = msg.pose.pose if kind != "geometry_msgs/msg/PoseStamped" else msg.pose
        pos = (float(p.position.x), float(p.position.y), float(p.position.z))
        q = p.orientation
        quat = (float(q.x), float(q.y), float(q.z), float(q.w))
        if cal.mount.convention == "body_flu":
            return ros_pose.pose_from_body_flu(pos, quat, cal.mount)
        return ros_pose.pose_from_optical(pos, quat)
    except ValueError as exc:
        raise BagError(f"{topic} at {_t(stamp_ns)}: {exc}") from None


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
    bag = _Bag(path, topics)
    bag.survey()
    if topics.pose and bag.seen.get(topics.pose, ("",))[0] == "sensor_msgs/msg/NavSatFix":
        _need_origin(topics.pose, cal)
    return _frames(bag, topics, cal, skip_unpaired, on_skip)


def topic_listing(path: str) -> str:
    """What topics a bag has, with their types and message counts (for error messages)."""
    bag = _Bag(path, BagTopics("", ""))
    bag.survey_only()
    return bag.listing()


def _frames(bag: _Bag, topics: BagTopics, cal: Calibration, skip_unpaired, on_skip) -> Iterator:
    from .bag_sync import FrameSync, Synced
    from .perceive import SourceFrame

    sync = FrameSync(
        topics.tolerance_ns,
        pose_tolerance_ns=topics.pose_tolerance_ns if topics.pose else None,
    )
    shapes: list = [None, None]

    def emit(decided, *, cut: bool) -> Iterator:
        for d in decided:
            if not isinstance(d, Synced):
                if cut:  # its partner was beyond the cut: the truncation is the error
                    continue
                message = _unpaired(d, topics)
                if d.outside:  # a camera started late or stopped early: its span, not a gap
                    message += ", outside that stream's span"
                elif not skip_unpaired:
                    raise BagError(message)
                if on_skip is not None:
                    on_skip(message)
                continue
            thermal = _image("thermal", topics.thermal, d.thermal[0], d.thermal[1], d.stamp_ns)
            rgb = _image("rgb", topics.rgb, d.rgb[0], d.rgb[1], d.rgb_stamp_ns)
            name = f"{topics.thermal} at {_t(d.stamp_ns)}"
            try:
                check_sizes(thermal, rgb, shapes[0], shapes[1])
            except ImageDecodeError as exc:
                raise BagError(f"{name}: {exc}") from None
            shapes[:] = [thermal.shape[:2], rgb.shape[:2]]
            yield SourceFrame(d.stamp_ns / 1e9, name, thermal, rgb, d.pose)

    try:
        for topic, kind, log_ns, msg in bag.messages():
            stamp = _stamp_ns(msg, log_ns)
            if topic == topics.pose:
                if kind not in POSE_TYPES:
                    raise BagError(f"{bag.name}: pose topic {topic} is {kind}, not a pose")
                if kind == "sensor_msgs/msg/NavSatFix":
                    _need_origin(topic, cal)
                pose = _pose(topic, kind, msg, stamp, cal)
                decided = [] if pose is None else sync.add("pose", stamp, pose)
            else:
                role = "thermal" if topic == topics.thermal else "rgb"
                if kind not in IMAGE_TYPES:
                    raise BagError(f"{bag.name}: {role} topic {topic} is {kind}, not an image")
                decided = sync.add(role, stamp, (kind, msg))
            yield from emit(decided, cut=False)
    except _Truncated as cut:
        yield from emit(sync.finish(), cut=True)
        try:
            bag.check_topics()  # a cut bag with no summary: a wrong topic is the first news
        except BagError as missing:
            raise BagError(f"{missing} (and the bag is cut short: {cut})") from cut
        raise
    if not bag.complete:
        bag.check_topics()  # a bag without a summary: the topics are known only now
    yield from emit(sync.finish(), cut=False)


def _need_origin(topic: str, cal: Calibration) -> None:
    if cal.origin is None:
        raise BagError(
            f"pose topic {topic} is NavSatFix (WGS84): the calibration needs an origin "
            "{lat_deg, lon_deg, alt_m} (alt_m: the ground's ellipsoidal height)"
        )


def _unpaired(d, topics: BagTopics) -> str:
    topic, tol = (
        (topics.rgb, topics.tolerance_ns)
        if d.missing == "rgb"
        else (topics.pose, topics.pose_tolerance_ns)
    )
    what = "RGB frame" if d.missing == "rgb" else "pose"
    near = "it has none" if d.nearest_ns is None else f"nearest at {_t(d.nearest_ns)}"
    return (
        f"unpaired frame: {topics.thermal} at {_t(d.stamp_ns)} has no {what} on {topic} "
        f"within {tol / 1e6:g} ms ({near})"
    )
