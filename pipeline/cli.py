"""``emberline perceive SOURCE [--mode NAME] --out OUT``: perimeters of a recorded flight.

SOURCE is a frame directory (``frames.json`` and its images, format in :mod:`pipeline.frames`)
or a ROS 2 bag in MCAP, a ``.mcap`` file or a rosbag2 directory (:mod:`pipeline.bag`), read
with ``--thermal-topic``, ``--rgb-topic``, optionally ``--pose-topic``, and a calibration file
(:mod:`pipeline.calibration`). Both give the same output: OUT receives ``perimeters.json``
(thermal-pixel polylines of every frame) and, when the frames carry camera poses, the world
perimeters: ``perimeters.geojson`` (RFC 7946: WGS84 longitude, latitude) when the calibration
has an ``origin``, else ``perimeters_enu.json`` (local ENU metres, x east, y north; not GeoJSON,
since GeoJSON coordinates are WGS84 by definition). When a frame or the bag fails part-way,
what was perceived before it is written, with ``"incomplete"`` saying why; on Ctrl-C and
SIGTERM (exit 143) too.

Registration is cheap (no numpy/OpenCV/mcap import); the handler imports the pipeline.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import sys

__all__ = ["perceive_bag", "perceive_dir", "register"]

_COMMAND = "perceive"
_BAG_OPTIONS = ("thermal_topic", "rgb_topic", "pose_topic", "calibration")


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``perceive`` subcommand to the ``emberline`` parser."""
    from .config import MODES

    p = subparsers.add_parser(
        _COMMAND,
        help="run the perception pipeline over a recorded frame directory or a ROS 2 bag",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description=(
            "Run the perception pipeline on every frame of a recorded flight and write\n"
            "OUT/perimeters.json (thermal-pixel polylines). With camera poses the world\n"
            "perimeters too: OUT/perimeters.geojson (WGS84 lon/lat, RFC 7946) when an origin\n"
            "{lat_deg, lon_deg, alt_m} is given, else OUT/perimeters_enu.json (local ENU m).\n"
            "\n"
            "SOURCE is either\n"
            "  a frame directory: frames.json {gsd_m, thermal_to_rgb (3x3), counts_to_kelvin?,\n"
            "    thermal_intrinsics?, origin?, frames: [{t_s, thermal, rgb, pose?: {x_m, y_m,\n"
            "    alt_m, yaw_rad, pitch_rad}}]} and its images (paths inside DIR), as\n"
            "    `emberline sim frames` writes it; or\n"
            "  a ROS 2 bag in MCAP (a .mcap file or a rosbag2 directory; zstd-compressed\n"
            "    chunks, messages or files are read):\n"
            "    --thermal-topic and --rgb-topic carry sensor_msgs/Image (thermal mono16,\n"
            "    16UC1, mono8; RGB rgb8, bgr8, rgba8, bgra8, mono8) or CompressedImage (PNG,\n"
            "    JPEG), paired by header stamp within --pair-tolerance-ms; --pose-topic is\n"
            "    optional (PoseStamped, PoseWithCovarianceStamped, Odometry or NavSatFix);\n"
            "    --calibration FILE (YAML or JSON) gives gsd_m or thermal_intrinsics,\n"
            "    thermal_to_rgb, counts_to_kelvin, origin and the pose convention (a commented\n"
            "    sample: pipeline/calibration.example.yaml).\n"
            "\n"
            "A frame's t_s is frames.json's, or a bag's thermal header stamp in seconds.\n"
            "On a fault (missing topic, unknown encoding, unpaired frame, truncated bag,\n"
            "unreadable image) the error is one line naming the frame, topic or time, and\n"
            "what was perceived before it is written.\n"
            "\n"
            "examples:\n"
            "  emberline perceive /tmp/wd --out /tmp/wd-out\n"
            "  emberline perceive flight.mcap --thermal-topic /boson/image_raw \\\n"
            "      --rgb-topic /camera/image_raw/compressed \\\n"
            "      --pose-topic /mavros/local_position/pose --pose-tolerance-ms 50 \\\n"
            "      --calibration calib.yaml --out /tmp/flight-out\n"
            "  (MAVROS's pose is the vehicle body's: calib.yaml has pose: {convention: body_flu})"
        ),
    )
    p.add_argument(
        "source",
        metavar="SOURCE",
        help="a frame directory (frames.json and images) or a ROS 2 bag (.mcap file or rosbag2 "
        "directory)",
    )
    p.add_argument(
        "--mode",
        default="fusion",
        choices=MODES,
        help="pipeline variant: the fusion method, an ablation or a baseline (default: fusion)",
    )
    p.add_argument("--out", required=True, metavar="OUT", help="output directory (created)")
    bag = p.add_argument_group("ROS 2 bag input (only with a bag)")
    bag.add_argument(
        "--thermal-topic",
        metavar="TOPIC",
        help="topic of the thermal images (sensor_msgs/Image mono16/16UC1/mono8 or "
        "CompressedImage PNG); required with a bag",
    )
    bag.add_argument(
        "--rgb-topic",
        metavar="TOPIC",
        help="topic of the RGB images (sensor_msgs/Image rgb8/bgr8/rgba8/bgra8/mono8 or "
        "CompressedImage JPEG/PNG); required with a bag",
    )
    bag.add_argument(
        "--pose-topic",
        metavar="TOPIC",
        help="optional camera pose topic: geometry_msgs/PoseStamped (the thermal camera's "
        "optical frame in local ENU, or the vehicle body with pose.convention: body_flu in the "
        "calibration), PoseWithCovarianceStamped, nav_msgs/Odometry, or sensor_msgs/NavSatFix "
        "(needs the calibration's origin); interpolated to each thermal stamp",
    )
    bag.add_argument(
        "--calibration",
        metavar="FILE",
        help="calibration file, YAML (.yaml/.yml) or JSON: gsd_m or thermal_intrinsics, "
        "thermal_to_rgb, counts_to_kelvin, origin, pose; required with a bag",
    )
    bag.add_argument(
        "--pair-tolerance-ms",
        type=float,
        default=20.0,
        metavar="MS",
        help="largest stamp difference between a thermal frame and its RGB frame, ms (default "
        "20: the nearest frame of an unsynchronised 30 Hz RGB camera is within 17 ms)",
    )
    bag.add_argument(
        "--pose-tolerance-ms",
        type=float,
        default=100.0,
        metavar="MS",
        help="poses are interpolated across gaps up to twice this, else the nearest pose within "
        "it is used, ms (default 100)",
    )
    bag.add_argument(
        "--skip-unpaired",
        action="store_true",
        help="leave out (and count) thermal frames with no RGB frame or pose in tolerance, "
        "instead of stopping at the first with an error (frames before the RGB or pose stream "
        "starts, or after it ends, are always left out and counted)",
    )
    p.set_defaults(func=_handler)


def _error(message: str) -> int:
    print(
        f"emberline {_COMMAND}: error: {message} (see emberline {_COMMAND} --help)",
        file=sys.stderr,
    )
    return 2


def _handler(args: argparse.Namespace) -> int:
    skipped: list[str] = []
    progress = _progress(sys.stderr)
    try:
        with _sigterm_interrupts():
            return _run(args, skipped, progress)
    except _Terminated:
        progress(-1, 0.0)
        print(
            f"emberline {_COMMAND}: terminated (SIGTERM); what was perceived is in {args.out}",
            file=sys.stderr,
        )
        return 143


class _Terminated(KeyboardInterrupt):
    """SIGTERM during a run: perceive writes what it has, as on Ctrl-C."""


@contextlib.contextmanager
def _sigterm_interrupts():
    """SIGTERM raises :class:`_Terminated` while the run goes (in the main thread only)."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def on_term(_signum, _frame):
        raise _Terminated("interrupted (SIGTERM)")

    previous = signal.signal(signal.SIGTERM, on_term)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _run(args: argparse.Namespace, skipped: list[str], progress) -> int:
    from .bag import BagError, is_bag
    from .calibration import CalibrationError
    from .config import ConfigError
    from .frames import FrameDirError
    from .perceive import PerceiveError
    from .perimeter import PipelineInputError

    if not os.path.exists(args.source):
        return _error(f"{args.source}: not found (a frame directory or a ROS 2 bag)")
    try:
        if is_bag(args.source):
            summary = perceive_bag(
                args.source,
                args.out,
                mode=args.mode,
                thermal_topic=args.thermal_topic,
                rgb_topic=args.rgb_topic,
                pose_topic=args.pose_topic,
                calibration=args.calibration,
                pair_tolerance_ms=args.pair_tolerance_ms,
                pose_tolerance_ms=args.pose_tolerance_ms,
                skip_unpaired=args.skip_unpaired,
                on_skip=skipped.append,
                on_frame=progress,
            )
        else:
            given = [f"--{o.replace('_', '-')}" for o in _BAG_OPTIONS if getattr(args, o)]
            if given:
                return _error(
                    f"{given[0]} is for a ROS 2 bag; {args.source} is a frame directory "
                    "(it carries its calibration in frames.json)"
                )
            summary = perceive_dir(args.source, args.out, mode=args.mode, on_frame=progress)
    except PerceiveError as exc:
        progress(-1, 0.0)
        n = exc.summary["frames"]
        done = f"{n} frame{'' if n == 1 else 's'} perceived before it written to {args.out}"
        return _error(f"{exc} [{done}]")
    except (FrameDirError, BagError, CalibrationError, PipelineInputError, ConfigError) as exc:
        return _error(str(exc))
    except OSError as exc:
        return _error(f"cannot write output: {exc}")
    progress(-1, 0.0)
    skip = f", {len(skipped)} unpaired left out (first: {skipped[0]})" if skipped else ""
    print(
        f"{summary['frames']} frames, {summary['with_fire']} with fire, "
        f"median {summary['median_ms']:.1f} ms/frame{skip} -> {summary['written']}"
    )
    return 0


def _progress(stream, every_s: float = 0.5):
    """A progress line on a terminal (rewritten in place, at most every ``every_s``); nothing
    off a terminal, where the closing summary line is all. ``(-1, _)`` clears the line."""
    import time

    if not stream.isatty():
        return lambda _count, _t_s: None
    last = [0.0]

    def show(count: int, t_s: float) -> None:
        if count < 0:
            if last[0]:
                print("\r\033[K", end="", file=stream, flush=True)
            return
        now = time.monotonic()
        if now - last[0] >= every_s:
            last[0] = now
            print(f"\rperceive: {count} frames, t={t_s:.3f} s", end="", file=stream, flush=True)

    return show


def perceive_dir(root: str, out: str, *, mode: str = "fusion", on_frame=None) -> dict:
    """Run the pipeline over a frame directory and write the results (see module docstring).

    Raises
    ------
    FrameDirError
        Malformed ``frames.json`` (nothing is written).
    PerceiveError
        A frame failed; the frames before it are written.
    """
    from .frames import dir_calibration, iter_frames, load_frame_dir
    from .perceive import perceive_frames

    fd = load_frame_dir(root)
    return perceive_frames(iter_frames(fd), dir_calibration(fd), out, mode=mode, on_frame=on_frame)


def _ms_to_ns(value: float, option: str) -> int:
    from .bag import BagError

    if not (math.isfinite(value) and value >= 0):
        raise BagError(f"{option} must be a finite number of ms >= 0, got {value:g}")
    return round(value * 1e6)


def perceive_bag(
    path: str,
    out: str,
    *,
    thermal_topic: str | None,
    rgb_topic: str | None,
    calibration: str | None,
    pose_topic: str | None = None,
    mode: str = "fusion",
    pair_tolerance_ms: float = 20.0,
    pose_tolerance_ms: float = 100.0,
    skip_unpaired: bool = False,
    on_skip=None,
    on_frame=None,
) -> dict:
    """Run the pipeline over a ROS 2 bag and write the results (same files as a directory).

    Raises
    ------
    BagError, CalibrationError
        Bad options, calibration, or a bag that cannot be read at all (nothing is written).
    PerceiveError
        The bag or a frame failed part-way; the frames before it are written.
    """
    from .bag import BagError, BagTopics, read_bag_frames, topic_listing
    from .calibration import load_calibration
    from .perceive import perceive_frames

    name = os.path.basename(os.path.normpath(path))
    if thermal_topic and thermal_topic == rgb_topic:
        raise BagError(f"{name}: --thermal-topic and --rgb-topic are both {thermal_topic}")
    if not thermal_topic or not rgb_topic:
        missing = "--thermal-topic" if not thermal_topic else "--rgb-topic"
        raise BagError(f"{name}: a bag needs {missing}; {topic_listing(path)}")
    if not calibration:
        raise BagError(
            f"{name}: a bag needs --calibration FILE (gsd_m or thermal_intrinsics, "
            "thermal_to_rgb, ...; a sample: pipeline/calibration.example.yaml)"
        )
    topics = BagTopics(
        thermal_topic,
        rgb_topic,
        pose_topic or None,
        _ms_to_ns(pair_tolerance_ms, "--pair-tolerance-ms"),
        _ms_to_ns(pose_tolerance_ms, "--pose-tolerance-ms"),
    )
    cal = load_calibration(calibration)
    # the topic checks happen here: a bag that cannot be read at all writes nothing
    frames = read_bag_frames(path, topics, cal, skip_unpaired=skip_unpaired, on_skip=on_skip)
    return perceive_frames(frames, cal, out, mode=mode, on_frame=on_frame)
