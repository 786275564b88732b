"""``emberline perceive`` on a bad bag: one line naming the topic or time, and what was perceived
before the fault still written.

Small synthetic frames (the ``tests.pipeline.synthetic`` ellipse at a quarter of its size:
160x128 thermal, 320x180 RGB; 3 frames) keep these fast; the equality with a folder is
``test_perceive_bag.py``'s.
"""

from __future__ import annotations

import json
from types import SimpleNamespace

import cv2
import numpy as np
import pytest

from emberline.cli import main

from .synthetic import make_frame

THERMAL, RGB = "/thermal/image_raw", "/rgb/image_raw"


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    root = tmp_path_factory.mktemp("bagerr")
    full = make_frame()

    def scale(s):  # pixel-centre scaling by s
        return np.array([[s, 0, (s - 1) / 2], [0, s, (s - 1) / 2], [0, 0, 1.0]])

    frame = SimpleNamespace(
        thermal_counts=cv2.resize(full.thermal_counts, (160, 128), interpolation=cv2.INTER_AREA),
        rgb=cv2.resize(full.rgb, (320, 180), interpolation=cv2.INTER_AREA),
        thermal_to_rgb=scale(0.25) @ full.thermal_to_rgb @ np.linalg.inv(scale(0.25)),
    )
    cal = {
        "gsd_m": 2.0,
        "thermal_to_rgb": frame.thermal_to_rgb.tolist(),
        "counts_to_kelvin": [0.01, 0.0],
    }
    (root / "cal.json").write_text(json.dumps(cal))
    return root, frame


def _write(path, frame, n=3, *, drop_rgb=(), **options):
    from pipeline.bag_write import BagFrame, write_bag

    frames = [
        BagFrame(0.1 * k, frame.thermal_counts, None if k in drop_rgb else frame.rgb)
        for k in range(n)
    ]
    write_bag(str(path), frames, thermal_topic=THERMAL, rgb_topic=RGB, **options)
    return path


def _run(bag, out, cal, *extra, thermal=THERMAL, rgb=RGB):
    argv = ["perceive", str(bag), "--out", str(out), "--calibration", str(cal)]
    argv += ["--thermal-topic", thermal] if thermal else []
    argv += ["--rgb-topic", rgb] if rgb else []
    return main([*argv, *extra])


def _one_line_error(capsys, *patterns):
    err = capsys.readouterr().err
    assert err.startswith("emberline perceive: error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err
    for p in patterns:
        assert p in err, err
    return err


def test_missing_topic_lists_the_topics_there(base, tmp_path, capsys):
    root, frame = base
    bag = _write(tmp_path / "b.mcap", frame, n=1)
    assert _run(bag, tmp_path / "out", root / "cal.json", thermal="/flir/image") == 2
    _one_line_error(
        capsys, "no thermal topic '/flir/image'", f"{RGB} (sensor_msgs/msg/Image, 1)", THERMAL
    )
    assert not (tmp_path / "out").exists()  # nothing perceived, nothing written
    assert _run(bag, tmp_path / "out", root / "cal.json", rgb=None) == 2
    _one_line_error(capsys, "needs --rgb-topic", THERMAL)


def test_unknown_encoding_names_the_topic_and_time(base, tmp_path, capsys):
    root, frame = base
    bag = _write(tmp_path / "b.mcap", frame, n=2, thermal_encoding="yuv422")
    assert _run(bag, tmp_path / "out", root / "cal.json") == 2
    _one_line_error(capsys, f"{THERMAL} at t=0.000 s", "unknown encoding 'yuv422'", "mono16")


def test_unpaired_frame_stops_after_writing_the_frames_before_it(base, tmp_path, capsys):
    root, frame = base
    bag = _write(tmp_path / "b.mcap", frame, drop_rgb={1})
    out = tmp_path / "out"
    assert _run(bag, out, root / "cal.json") == 2
    _one_line_error(
        capsys,
        f"unpaired frame: {THERMAL} at t=0.100 s has no RGB frame on {RGB} within 20 ms",
        "(nearest at t=",
        "1 frame perceived before it",
    )
    doc = json.loads((out / "perimeters.json").read_text())
    assert [f["t_s"] for f in doc["frames"]] == [0.0]
    assert doc["frames"][0]["polylines"]
    assert "unpaired frame" in doc["incomplete"]
    # skipped on request: the others are perceived and the skip is said
    assert _run(bag, out, root / "cal.json", "--skip-unpaired") == 0
    assert "1 unpaired left out" in capsys.readouterr().out
    doc = json.loads((out / "perimeters.json").read_text())
    assert [f["t_s"] for f in doc["frames"]] == [0.0, 0.2] and "incomplete" not in doc
    # a wider tolerance pairs frame 1 with a neighbour's RGB frame (100 ms away)
    assert _run(bag, out, root / "cal.json", "--pair-tolerance-ms", "100") == 0
    capsys.readouterr()
    assert _run(bag, out, root / "cal.json", "--pair-tolerance-ms", "-1") == 2
    _one_line_error(capsys, "--pair-tolerance-ms must be")


def test_frames_before_the_rgb_camera_starts_are_left_out_not_an_error(base, tmp_path, capsys):
    root, frame = base
    bag = _write(tmp_path / "b.mcap", frame, drop_rgb={0})  # the RGB camera starts late
    out = tmp_path / "out"
    assert _run(bag, out, root / "cal.json") == 0
    said = capsys.readouterr().out
    assert "2 frames" in said and "1 unpaired left out" in said and "outside that stream" in said
    doc = json.loads((out / "perimeters.json").read_text())
    assert [f["t_s"] for f in doc["frames"]] == [0.1, 0.2]


def test_truncated_bag_keeps_the_frames_before_the_cut(base, tmp_path, capsys):
    root, frame = base
    # small chunks, as frames of a real camera each fill one or more
    whole = _write(tmp_path / "whole.mcap", frame, n=3, chunk_compression="none", chunk_size=50_000)
    data = whole.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.75)])  # a recorder killed during frame 2
    out = tmp_path / "out"
    assert _run(cut, out, root / "cal.json") == 2
    err = _one_line_error(capsys, "cut.mcap: truncated or damaged after", "log t=")
    doc = json.loads((out / "perimeters.json").read_text())
    assert len(doc["frames"]) >= 1 and all(f["polylines"] for f in doc["frames"])
    assert f"{len(doc['frames'])} frame" in err
    assert "truncated" in doc["incomplete"]
    # a cut bag has no summary: a wrong topic is found by reading it, and named with the rest
    assert _run(cut, tmp_path / "out2", root / "cal.json", thermal="/flir") == 2
    _one_line_error(
        capsys, "no thermal topic '/flir'", f"{THERMAL} (sensor_msgs/msg/Image", "cut short"
    )


def test_bad_inputs_are_named(base, tmp_path, capsys):
    root, frame = base
    bag = _write(tmp_path / "b.mcap", frame, n=1)
    out = tmp_path / "out"
    # a NavSatFix pose topic needs the calibration's origin
    fix = _write(tmp_path / "fix.mcap", frame, n=1)
    from pipeline.bag_write import BagFrame, write_bag

    pose = {"x_m": 0.0, "y_m": 0.0, "alt_m": 100.0, "yaw_rad": 0.0}
    write_bag(
        str(fix),
        [BagFrame(0.0, frame.thermal_counts, frame.rgb, pose)],
        thermal_topic=THERMAL,
        rgb_topic=RGB,
        pose_topic="/fix",
        pose_type="fix",
        origin={"lat_deg": 38.0, "lon_deg": 27.0, "alt_m": 0.0},
    )
    assert _run(fix, out, root / "cal.json", "--pose-topic", "/fix") == 2
    _one_line_error(capsys, "pose topic /fix is NavSatFix", "needs an origin")
    # a calibration error names the file and the field
    bad = tmp_path / "bad.yaml"
    bad.write_text("gsd_m: 0.5\nthermal_to_rgb: [[0, 0, 0], [0, 0, 0], [0, 0, 0]]\n")
    assert _run(bag, out, bad) == 2
    _one_line_error(capsys, "bad.yaml: thermal_to_rgb is singular")
    bad.write_text("thermal_to_rgb: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\n")
    assert _run(bag, out, bad) == 2
    _one_line_error(capsys, "bad.yaml: needs gsd_m")
    bad.write_text("gsd_m: [0.5\n")
    assert _run(bag, out, bad) == 2
    _one_line_error(capsys, "bad.yaml: not valid YAML at line")
    assert _run(bag, out, tmp_path / "nope.yaml") == 2
    _one_line_error(capsys, "nope.yaml: calibration file not found")
    # not MCAP: a rosbag2 SQLite file
    db3 = tmp_path / "flight.db3"
    db3.write_bytes(b"SQLite format 3\x00" + bytes(100))
    assert _run(db3, out, root / "cal.json") == 2
    _one_line_error(capsys, "flight.db3 is a SQLite (.db3) rosbag2 file", "ros2 bag convert")
    # bag options with a frame directory
    folder = tmp_path / "dir"
    folder.mkdir()
    cv2.imwrite(str(folder / "t.png"), frame.thermal_counts)
    assert main(["perceive", str(folder), "--out", str(out), "--thermal-topic", "/t"]) == 2
    _one_line_error(capsys, "--thermal-topic is for a ROS 2 bag")


def test_ctrl_c_keeps_what_was_perceived(base, tmp_path):
    from pipeline.calibration import load_calibration
    from pipeline.perceive import SourceFrame, perceive_frames

    root, frame = base

    def frames():
        yield SourceFrame(0.0, "frame 0", frame.thermal_counts, frame.rgb)
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        perceive_frames(frames(), load_calibration(str(root / "cal.json")), str(tmp_path))
    doc = json.loads((tmp_path / "perimeters.json").read_text())
    assert len(doc["frames"]) == 1 and doc["frames"][0]["polylines"]
    assert doc["incomplete"] == "interrupted (Ctrl-C)"


def test_a_folder_keeps_the_frames_before_a_bad_one_too(base, tmp_path, capsys):
    root, frame = base
    entries = []
    for k in range(2):
        cv2.imwrite(str(tmp_path / f"t{k}.png"), frame.thermal_counts)
        entries.append({"t_s": 0.1 * k, "thermal": f"t{k}.png", "rgb": f"c{k}.png"})
    cv2.imwrite(str(tmp_path / "c0.png"), frame.rgb)  # c1.png is missing
    cal = json.loads((root / "cal.json").read_text())
    (tmp_path / "frames.json").write_text(json.dumps({**cal, "frames": entries}))
    out = tmp_path / "out"
    assert main(["perceive", str(tmp_path), "--out", str(out)]) == 2
    _one_line_error(capsys, "frame 1 (t_s=0.1): RGB file 'c1.png' not found", "1 frame perceived")
    doc = json.loads((out / "perimeters.json").read_text())
    assert [f["t_s"] for f in doc["frames"]] == [0.0] and "not found" in doc["incomplete"]


def test_a_bad_pose_keeps_the_frames_paired_before_it(base, tmp_path, capsys):
    from pipeline.bag_write import BagFrame, write_bag

    root, frame = base
    poses = [{"x_m": 0.0, "y_m": 0.0, "alt_m": alt, "yaw_rad": 0.0} for alt in (300, 300, -5)]
    bag = tmp_path / "b.mcap"
    frames = [BagFrame(0.1 * k, frame.thermal_counts, frame.rgb, p) for k, p in enumerate(poses)]
    write_bag(str(bag), frames, thermal_topic=THERMAL, rgb_topic=RGB, pose_topic="/pose")
    out = tmp_path / "out"
    assert _run(bag, out, root / "cal.json", "--pose-topic", "/pose") == 2
    # frame 1's RGB message comes after frame 2's pose: it was still waiting when the pose failed
    _one_line_error(capsys, "/pose at t=0.200 s", "must be > 0", "2 frames perceived")
    doc = json.loads((out / "perimeters.json").read_text())
    assert [f["t_s"] for f in doc["frames"]] == [0.0, 0.1] and "-5.00 m" in doc["incomplete"]


def test_a_rosbag2_directory_without_metadata_yaml_is_read_in_split_order(base, tmp_path, capsys):
    from pipeline.bag import bag_files, is_bag

    root, frame = base
    # a recorder killed before writing metadata.yaml leaves only its split files
    folder = tmp_path / "killed"
    folder.mkdir()
    _write(folder / "killed_0.mcap", frame, n=2)
    assert is_bag(str(folder))
    out = tmp_path / "out"
    assert _run(folder, out, root / "cal.json") == 0, capsys.readouterr().err
    assert json.loads((out / "perimeters.json").read_text())["frames"][1]["t_s"] == 0.1
    for k in (1, 10, 2):
        (folder / f"killed_{k}.mcap").write_bytes(b"")
    names = [p.rsplit("/", 1)[-1] for p in bag_files(str(folder))]
    assert names == [f"killed_{k}.mcap" for k in (0, 1, 2, 10)]


def test_a_summary_without_statistics_does_not_hide_the_topics(tmp_path):
    from mcap.writer import Writer
    from mcap_ros2._dynamic import serialize_dynamic

    from pipeline.bag import BagError, BagTopics, _Bag
    from pipeline.bag_write import MSGDEFS

    kind = "sensor_msgs/msg/Image"
    encode = serialize_dynamic(kind, MSGDEFS[kind])[kind]
    path = tmp_path / "nostats.mcap"
    with open(path, "wb") as fh:  # statistics are optional in MCAP
        writer = Writer(fh, use_statistics=False)
        writer.start("ros2", "test")
        schema = writer.register_schema(kind, "ros2msg", MSGDEFS[kind].encode())
        channel = writer.register_channel(THERMAL, "cdr", schema)
        header = {"stamp": {"sec": 1, "nanosec": 0}, "frame_id": ""}
        msg = {"header": header, "height": 1, "width": 1, "encoding": "mono16"}
        data = encode({**msg, "is_bigendian": 0, "step": 2, "data": b"\0\0"})
        writer.add_message(channel, log_time=10**9, publish_time=10**9, data=data)
        writer.finish()
    bag = _Bag(str(path), BagTopics(THERMAL, THERMAL))
    bag.survey()  # the topic is there, its count unknown
    assert bag.seen == {THERMAL: (kind, None)}
    with pytest.raises(BagError, match=rf"no RGB topic '/x'; .*{THERMAL} \({kind}, \?\)"):
        _Bag(str(path), BagTopics(THERMAL, "/x")).survey()


def test_a_frame_of_another_size_names_its_topic_and_keeps_the_frames_before_it(
    base, tmp_path, capsys
):
    from pipeline.bag_write import BagFrame, write_bag

    root, frame = base
    small = cv2.resize(frame.rgb, (160, 90))
    frames = [BagFrame(0.1 * k, frame.thermal_counts, c) for k, c in enumerate([frame.rgb, small])]
    bag = tmp_path / "b.mcap"
    write_bag(str(bag), frames, thermal_topic=THERMAL, rgb_topic=RGB)
    out = tmp_path / "out"
    assert _run(bag, out, root / "cal.json") == 2
    _one_line_error(
        capsys,
        f"{RGB} at t=0.100 s (paired with {THERMAL} at t=0.100 s): RGB size 160x90 differs",
        "1 frame perceived",
    )
    assert len(json.loads((out / "perimeters.json").read_text())["frames"]) == 1


def test_sigterm_keeps_what_was_perceived_and_exits_143(base, tmp_path, monkeypatch, capsys):
    import os
    import signal

    import pipeline.bag
    from pipeline.perceive import SourceFrame

    root, frame = base

    def frames(*_args, **_kwargs):
        yield SourceFrame(0.0, "frame 0", frame.thermal_counts, frame.rgb)
        os.kill(os.getpid(), signal.SIGTERM)  # as `kill PID` during the run
        yield SourceFrame(0.1, "frame 1", frame.thermal_counts, frame.rgb)

    monkeypatch.setattr(pipeline.bag, "read_bag_frames", frames)
    bag = _write(tmp_path / "b.mcap", frame, n=1)
    before = signal.getsignal(signal.SIGTERM)
    assert _run(bag, tmp_path / "out", root / "cal.json") == 143
    assert "terminated (SIGTERM)" in capsys.readouterr().err
    assert signal.getsignal(signal.SIGTERM) is before  # put back
    doc = json.loads((tmp_path / "out" / "perimeters.json").read_text())
    assert len(doc["frames"]) == 1 and doc["incomplete"] == "interrupted (SIGTERM)"


def test_a_source_that_is_not_there_is_named(tmp_path, capsys):
    assert main(["perceive", str(tmp_path / "flight.mcap"), "--out", str(tmp_path / "o")]) == 2
    _one_line_error(capsys, "flight.mcap: not found (a frame directory or a ROS 2 bag)")


def test_one_topic_for_both_cameras_is_named(base, tmp_path, capsys):
    root, frame = base
    bag = _write(tmp_path / "b.mcap", frame, n=1)
    assert _run(bag, tmp_path / "out", root / "cal.json", rgb=THERMAL) == 2
    _one_line_error(capsys, f"--thermal-topic and --rgb-topic are both {THERMAL}")
