"""``emberline perceive`` on rosbag2 directories written by an independent writer, ``rosbags``.

Our other bag tests write with our own writer (:mod:`pipeline.bag_write`), which cannot catch a
reader that only understands what that writer does. Here the bags come from ``rosbags``, laid
out as ROS tools lay them out (``metadata.yaml`` beside ``<name>.mcap``; ros2msg schemas that
``rosbags``' type store generates; CDR serialised by ``rosbags``), with what real recorders do
that our writer does not: log times later than the header stamps (a receive latency), RGB stamps
offset from the thermal ones, a first stamp of zero (a clock that starts at zero, as simulation
time does), big-endian ``mono16`` and padded rows (``step`` beyond the pixels), zstd per message
(``--compression-mode message``), zstd per file (``--compression-mode file``:
``<name>.mcap.zstd``) and ros2idl schemas (what rosbag2 stores for a type it has only as IDL).
Each must give the results of the same 2 sim frames perceived from their folder. (zstd chunks
and plain files are our own writer's, in ``test_perceive_bag.py``.)
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import yaml

pytest.importorskip("rosbags", reason="rosbags (a test extra) is not installed")

from rosbags.interfaces import MessageDefinitionFormat
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from emberline.cli import main

THERMAL, RGB, POSE = "/boson/image_raw", "/camera/color/image_raw", "/camera/pose"
N_FRAMES = 2
LATENCY_NS = 40_000_000  # a message is logged 40 ms after its header stamp
RGB_OFFSET_NS = 7_000_000  # the RGB camera's stamps are 7 ms after the thermal camera's


@pytest.fixture(scope="module")
def rec(tmp_path_factory):
    """2 sim frames as a folder, the folder's result, the decoded frames, a calibration file."""
    from pipeline.frames import load_frame_dir, read_frame

    root = tmp_path_factory.mktemp("rosbags")
    folder = root / "frames"
    argv = ["sim", "frames", "--scenario", "calm", "--count", str(N_FRAMES), "--out", str(folder)]
    assert main(argv) == 0
    assert main(["perceive", str(folder), "--out", str(root / "folder-out")]) == 0
    meta = json.loads((folder / "frames.json").read_text())
    cal = {k: meta[k] for k in ("gsd_m", "thermal_to_rgb", "counts_to_kelvin", "origin")}
    (root / "cal.yaml").write_text(yaml.safe_dump(cal))
    fd = load_frame_dir(str(folder))
    frames = [(e, *read_frame(e, expect_thermal=None, expect_rgb=None)) for e in fd.frames]
    assert all(t.dtype == np.uint16 for _, t, _ in frames)  # mono16 is what is exercised
    return {"root": root, "frames": frames}


def _rows(img: np.ndarray, *, big: bool, pad: int) -> tuple[np.ndarray, int]:
    """``img``'s rows as bytes in the byte order asked for, each padded with ``pad`` bytes."""
    arr = img.astype(img.dtype.newbyteorder(">" if big else "<"))
    rows = arr.reshape(arr.shape[0], -1).view(np.uint8)
    rows = np.hstack([rows, np.full((rows.shape[0], pad), 0xAB, np.uint8)])
    return rows.reshape(-1), rows.shape[1]


def _stamp(types, ns: int):
    sec, nanosec = divmod(ns, 1_000_000_000)
    return types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)


def _image(ts, img, encoding, stamp_ns, frame_id, *, big=False, pad=0):
    types = ts.types
    data, step = _rows(img, big=big, pad=pad)
    h, w = img.shape[:2]
    header = types["std_msgs/msg/Header"](stamp=_stamp(types, stamp_ns), frame_id=frame_id)
    return types["sensor_msgs/msg/Image"](
        header=header,
        height=h,
        width=w,
        encoding=encoding,
        is_bigendian=int(big),
        step=step,
        data=data,
    )


def _pose(ts, pose, stamp_ns):
    """A PoseStamped of the thermal camera's optical frame (REP 103), worked out here rather
    than with our own writer's helper: looking straight down with the image top at heading
    theta (CCW from east), x (image right) is (sin, -cos, 0), y (image down) is -(cos, sin, 0)
    and z is down, a half turn about the level axis at theta/2 - pi/4."""
    assert pose["pitch_rad"] == pytest.approx(-math.pi / 2)  # the sim's camera is nadir
    half = pose["yaw_rad"] / 2 - math.pi / 4
    x, y, z, w = math.cos(half), math.sin(half), 0.0, 0.0
    types = ts.types
    return types["geometry_msgs/msg/PoseStamped"](
        header=types["std_msgs/msg/Header"](stamp=_stamp(types, stamp_ns), frame_id="map"),
        pose=types["geometry_msgs/msg/Pose"](
            position=types["geometry_msgs/msg/Point"](
                x=pose["x_m"], y=pose["y_m"], z=pose["alt_m"]
            ),
            orientation=types["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w),
        ),
    )


_SEP = "=" * 80
#: sensor_msgs/msg/Image as rosbag2 stores a type it has only as IDL (schema encoding ros2idl)
IMAGE_IDL = f"""{_SEP}
IDL: sensor_msgs/msg/Image
#include "std_msgs/msg/Header.idl"
module sensor_msgs {{ module msg {{
  struct Image {{
    std_msgs::msg::Header header;
    uint32 height;
    uint32 width;
    string encoding;
    uint8 is_bigendian;
    uint32 step;
    sequence<uint8> data;
  }};
}}; }};
{_SEP}
IDL: std_msgs/msg/Header
#include "builtin_interfaces/msg/Time.idl"
module std_msgs {{ module msg {{
  struct Header {{ builtin_interfaces::msg::Time stamp; string frame_id; }};
}}; }};
{_SEP}
IDL: builtin_interfaces/msg/Time
module builtin_interfaces {{ module msg {{
  struct Time {{ int32 sec; uint32 nanosec; }};
}}; }};
"""


def _write_rosbags(path, frames, *, rgb_encoding, big, pad, compression, idl):
    ts = get_typestore(Stores.ROS2_HUMBLE)
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    if compression != CompressionMode.NONE:
        writer.set_compression(compression, CompressionFormat.ZSTD)
    with writer:
        conns = {}
        for topic, kind in (
            (THERMAL, "sensor_msgs/msg/Image"),
            (RGB, "sensor_msgs/msg/Image"),
            (POSE, "geometry_msgs/msg/PoseStamped"),
        ):
            extra = {}
            if idl and kind == "sensor_msgs/msg/Image":
                extra = {"msgdef": IMAGE_IDL, "rihs01": ts.hash_rihs01(kind)}
            conns[topic] = writer.add_connection(topic, kind, typestore=ts, **extra)
        fmt = conns[THERMAL].msgdef.format
        assert fmt == (MessageDefinitionFormat.IDL if idl else MessageDefinitionFormat.MSG)
        for entry, thermal, bgr in frames:
            t_ns = round(entry.t_s * 1e9)
            rgb = bgr[..., ::-1] if rgb_encoding == "rgb8" else bgr
            msgs = (
                (THERMAL, t_ns, _image(ts, thermal, "mono16", t_ns, "boson", big=big, pad=pad)),
                (POSE, t_ns, _pose(ts, entry.pose, t_ns)),
                (
                    RGB,
                    t_ns + RGB_OFFSET_NS,
                    _image(ts, rgb, rgb_encoding, t_ns + RGB_OFFSET_NS, "color", pad=pad),
                ),
            )
            for topic, stamp_ns, msg in msgs:
                kind = conns[topic].msgtype
                writer.write(conns[topic], stamp_ns + LATENCY_NS, ts.serialize_cdr(msg, kind))


def _without_ms(doc):
    for f in doc["frames"]:
        f.pop("ms")
    return doc


@pytest.mark.parametrize(
    ("rgb_encoding", "big", "pad", "compression", "idl"),
    [
        ("rgb8", True, 16, CompressionMode.MESSAGE, False),
        ("bgr8", False, 0, CompressionMode.FILE, True),
    ],
    ids=["rgb8-bigendian-padded-zstd-messages", "bgr8-zstd-file-ros2idl"],
)
def test_rosbags_bag_gives_the_folders_results(
    rec, tmp_path, capsys, rgb_encoding, big, pad, compression, idl
):
    bag = tmp_path / "flight"
    _write_rosbags(
        bag,
        rec["frames"],
        rgb_encoding=rgb_encoding,
        big=big,
        pad=pad,
        compression=compression,
        idl=idl,
    )
    out = tmp_path / "out"
    argv = ["perceive", str(bag), "--thermal-topic", THERMAL, "--rgb-topic", RGB]
    argv += ["--pose-topic", POSE, "--calibration", str(rec["root"] / "cal.yaml")]
    assert main([*argv, "--out", str(out)]) == 0, capsys.readouterr().err
    assert f"{N_FRAMES} frames" in capsys.readouterr().out
    ref = rec["root"] / "folder-out"
    got = _without_ms(json.loads((out / "perimeters.json").read_text()))
    want = _without_ms(json.loads((ref / "perimeters.json").read_text()))
    assert [f["t_s"] for f in got["frames"]] == [e.t_s for e, _, _ in rec["frames"]]  # stamps
    assert got == want
    assert all(f["polylines"] for f in got["frames"])  # the fire is seen: not equal by emptiness
    geo = json.loads((out / "perimeters.geojson").read_text())
    assert geo == json.loads((ref / "perimeters.geojson").read_text())
