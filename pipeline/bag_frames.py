"""A bag's messages as perceive's frames: stamps, pairing, images and poses (:mod:`pipeline.bag`).

:func:`synced_frames` takes the decoded messages of the thermal, RGB and pose topics in log-time
order and yields :class:`pipeline.perceive.SourceFrame` in thermal-stamp order: header stamps
resolved (:class:`pipeline.bag_sync.HeaderStamps`), paired (:class:`pipeline.bag_sync.FrameSync`),
images decoded (:mod:`pipeline.image_decode`) and poses turned into camera poses
(:mod:`pipeline.ros_pose`). Every problem is a :class:`pipeline.bag.BagError` naming the topic
and the time. On a fault in a message (a bad pose, a topic of the wrong type, a cut bag) the
frames that pair completely before it are yielded first: what was recorded before the fault is
perceived.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator

from .bag import IMAGE_TYPES, POSE_TYPES, BagError, BagTopics, Truncated, t_text
from .calibration import Calibration
from .image_decode import ImageDecodeError, check_sizes, from_ros_compressed, from_ros_image

__all__ = ["need_origin", "synced_frames"]


def _header_ns(msg) -> int:
    st = msg.header.stamp
    return int(st.sec) * 1_000_000_000 + int(st.nanosec)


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
        raise BagError(f"{topic} at {t_text(stamp_ns)}: {exc}") from None


def _pose(topic: str, kind: str, msg, stamp_ns: int, cal: Calibration) -> dict | None:
    """A pose message as a camera pose (None: a NavSatFix with no fix, skipped)."""
    from . import ros_pose

    try:
        if kind == "sensor_msgs/msg/NavSatFix":
            if int(msg.status.status) < 0:
                return None
            need_origin(topic, cal)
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
        if isinstance(exc, BagError):
            raise
        raise BagError(f"{topic} at {t_text(stamp_ns)}: {exc}") from None


def need_origin(topic: str, cal: Calibration) -> None:
    """A NavSatFix pose topic needs the calibration's WGS84 origin."""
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
    near = "it has none" if d.nearest_ns is None else f"nearest at {t_text(d.nearest_ns)}"
    return (
        f"unpaired frame: {topics.thermal} at {t_text(d.stamp_ns)} has no {what} on {topic} "
        f"within {tol / 1e6:g} ms ({near})"
    )


def synced_frames(
    bag,
    topics: BagTopics,
    cal: Calibration,
    skip_unpaired: bool,
    on_skip: Callable[[str], None] | None,
) -> Iterator:
    """``bag`` (a :class:`pipeline.bag._Bag`, surveyed)'s frames; see the module docstring."""
    from .bag_sync import FrameSync, HeaderStamps, Synced
    from .perceive import SourceFrame

    sync = FrameSync(
        topics.tolerance_ns,
        pose_tolerance_ns=topics.pose_tolerance_ns if topics.pose else None,
    )
    stamps = HeaderStamps()
    shapes: list = [None, None]

    def emit(decided, *, cut: bool, before_ns: int | None = None) -> Iterator:
        for d in decided:
            if before_ns is not None and d.stamp_ns >= before_ns:
                continue  # at or after a faulty message: the fault is the news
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
            name = f"{topics.thermal} at {t_text(d.stamp_ns)}"
            try:
                check_sizes(thermal, rgb, shapes[0], shapes[1])
            except ImageDecodeError as exc:
                at = name  # an RGB size is the RGB message's: named, with its thermal frame
                if str(exc).startswith("RGB"):
                    at = f"{topics.rgb} at {t_text(d.rgb_stamp_ns)} (paired with {name})"
                raise BagError(f"{at}: {exc}") from None
            shapes[:] = [thermal.shape[:2], rgb.shape[:2]]
            yield SourceFrame(d.stamp_ns / 1e9, name, thermal, rgb, d.pose)

    def feed(topic: str, stamp: int, kind: str, msg) -> list:
        if topic == topics.pose:
            pose = _pose(topic, kind, msg, stamp, cal)
            return [] if pose is None else sync.add("pose", stamp, pose)
        return sync.add("thermal" if topic == topics.thermal else "rgb", stamp, (kind, msg))

    def check(topic: str, kind: str) -> None:
        if topic == topics.pose:
            if kind not in POSE_TYPES:
                raise BagError(f"{bag.name}: pose topic {topic} is {kind}, not a pose")
        elif kind not in IMAGE_TYPES:
            role = "thermal" if topic == topics.thermal else "RGB"
            raise BagError(f"{bag.name}: {role} topic {topic} is {kind}, not an image")

    def drain(before_ns: int) -> Iterator:
        """A faulty message at ``before_ns``: the frames paired before it go first."""
        yield from emit(sync.finish(), cut=True, before_ns=before_ns)

    def resolved(pairs) -> Iterator:
        for topic, stamp, (kind, msg) in pairs:
            try:
                decided = feed(topic, stamp, kind, msg)
            except BagError:
                yield from drain(stamp)
                raise
            yield from emit(decided, cut=False)

    try:
        for topic, kind, log_ns, msg in bag.messages():
            try:
                check(topic, kind)
                pairs = stamps.add(topic, _header_ns(msg), log_ns, (kind, msg))
            except BagError:
                yield from drain(log_ns)
                raise
            yield from resolved((topic, stamp, item) for stamp, item in pairs)
        yield from resolved(stamps.finish())
    except Truncated as cut:
        for topic, stamp, (kind, msg) in stamps.finish():
            with contextlib.suppress(BagError):  # the cut is the news
                feed(topic, stamp, kind, msg)
        yield from emit(sync.finish(), cut=True)
        try:
            bag.check_topics()  # a cut bag with no summary: a wrong topic is the first news
        except BagError as missing:
            raise BagError(f"{missing} (and the bag is cut short: {cut})") from cut
        raise
    if not bag.complete:
        bag.check_topics()  # a bag without a summary: the topics are known only now
    yield from emit(sync.finish(), cut=False)
