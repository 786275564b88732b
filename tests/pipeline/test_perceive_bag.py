"""``emberline perceive`` on ROS 2 bags in MCAP: the same results as the same frames in a folder.

One recording of the simulator (2 frames of ``calm``) is perceived from its folder once; each
bag built from those frames (``sensor_msgs/Image`` or ``CompressedImage``, with PoseStamped or
NavSatFix poses, one file or a split rosbag2 directory) must give the same ``perimeters.json``
(all but the per-frame ``ms``) and the same world perimeters.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import yaml

from emberline.cli import main

THERMAL, RGB, POSE = "/boson/image_raw", "/camera/image_raw", "/camera/pose"
N_FRAMES = 2


@pytest.fixture(scope="module")
def rec(tmp_path_factory):
    """The sim recording, its folder result, its frames and a calibration file (JSON, YAML)."""
    from pipeline.frames import load_frame_dir, read_frame

    root = tmp_path_factory.mktemp("rec")
    folder = root / "frames"
    argv = ["sim", "frames", "--scenario", "calm", "--count", str(N_FRAMES), "--out", str(folder)]
    assert main(argv) == 0
    assert main(["perceive", str(folder), "--out", str(root / "folder-out")]) == 0
    meta = json.loads((folder / "frames.json").read_text())
    cal = {k: meta[k] for k in ("gsd_m", "thermal_to_rgb", "counts_to_kelvin", "origin")}
    (root / "cal.json").write_text(json.dumps(cal))
    (root / "cal.yaml").write_text(yaml.safe_dump(cal))
    fd = load_frame_dir(str(folder))
    frames = [(e, *read_frame(e, expect_thermal=None, expect_rgb=None)) for e in fd.frames]
    return {"root": root, "folder": folder, "meta": meta, "frames": frames}


def _bag_frames(rec, *, poses=True, drop_rgb=()):
    from pipeline.bag_write import BagFrame

    return [
        BagFrame(e.t_s, t, None if i in drop_rgb else c, e.pose if poses else None)
        for i, (e, t, c) in enumerate(rec["frames"])
    ]


def _perceive_bag(bag, out, cal, *extra, pose=True):
    argv = ["perceive", str(bag), "--thermal-topic", THERMAL, "--rgb-topic", RGB]
    argv += ["--pose-topic", POSE] if pose else []
    return main([*argv, "--calibration", str(cal), "--out", str(out), *extra])


def _without_ms(doc):
    for f in doc["frames"]:
        f.pop("ms")
    return doc


def _load(out, name):
    return json.loads((out / name).read_text())


def _coords(geo):
    return np.array(
        [
            pt
            for f in geo["features"]
            for poly in f["geometry"]["coordinates"]
            for r in poly
            for pt in r
        ]
    )


@pytest.mark.parametrize(
    ("variant", "options"),
    [
        ("raw-pose-split", {"rgb_encoding": "bgr8"}),
        ("compressed-offset", {"compressed": True, "rgb_offset_ns": 5_000_000}),
        ("rgb8-navsatfix", {"rgb_encoding": "rgb8", "pose_type": "fix"}),
    ],
)
def test_bag_gives_the_folders_results(rec, tmp_path, capsys, variant, options):
    from pipeline.bag_write import write_bag

    frames = _bag_frames(rec)
    common = {"thermal_topic": THERMAL, "rgb_topic": RGB, "pose_topic": POSE, **options}
    common["origin"] = rec["meta"]["origin"]
    if variant == "raw-pose-split":
        # a rosbag2 directory split in two files, in the order metadata.yaml lists them
        bag = tmp_path / "flight"
        bag.mkdir()
        write_bag(str(bag / "flight_1.mcap"), frames[1:], **common)
        write_bag(str(bag / "flight_0.mcap"), frames[:1], **common)
        info = {
            "relative_file_paths": ["flight_0.mcap", "flight_1.mcap"],
            "storage_identifier": "mcap",
        }
        (bag / "metadata.yaml").write_text(yaml.safe_dump({"rosbag2_bagfile_information": info}))
        cal = rec["root"] / "cal.json"
    else:
        bag = tmp_path / "flight.mcap"
        assert write_bag(str(bag), frames, **common) == N_FRAMES
        cal = rec["root"] / "cal.yaml"
    if variant == "rgb8-navsatfix":
        # a fix has no attitude: the camera's heading (constant on this straight line) is the
        # calibration's mount_yaw_rad
        doc = yaml.safe_load(cal.read_text())
        doc["pose"] = {"mount_yaw_rad": rec["frames"][0][0].pose["yaw_rad"]}
        cal = tmp_path / "cal-fix.yaml"
        cal.write_text(yaml.safe_dump(doc))
    out = tmp_path / "out"
    assert _perceive_bag(bag, out, cal) == 0, capsys.readouterr().err
    assert f"{N_FRAMES} frames" in capsys.readouterr().out
    folder_out = rec["root"] / "folder-out"
    got = _without_ms(_load(out, "perimeters.json"))
    want = _without_ms(_load(folder_out, "perimeters.json"))
    assert got == want
    assert all(f["polylines"] for f in got["frames"])  # the fire is seen: not equal by emptiness
    geo, ref = _load(out, "perimeters.geojson"), _load(folder_out, "perimeters.geojson")
    assert [f["properties"] for f in geo["features"]] == [f["properties"] for f in ref["features"]]
    if variant != "rgb8-navsatfix":
        assert geo == ref  # PoseStamped: the optical frame's quaternion round-trips exactly
    else:
        # NavSatFix: through WGS84 and back, nanometres; 1e-8 deg is the file's last digit
        assert np.abs(_coords(geo) - _coords(ref)).max() <= 1.5e-8


def test_sample_calibration_file_is_valid_and_documented():
    from pathlib import Path

    import pipeline
    from pipeline.calibration import load_calibration

    path = Path(pipeline.__file__).parent / "calibration.example.yaml"
    cal = load_calibration(str(path))
    assert cal.gsd_m == pytest.approx(0.1749)
    # the lens and the GSD it states agree (Boson 640, 50 deg, 120 m)
    lens = cal.thermal_intrinsics
    assert 2 * 120 * math.tan(lens["hfov_rad"] / 2) / lens["width_px"] == pytest.approx(
        cal.gsd_m, rel=1e-3
    )
    assert cal.origin == {"lat_deg": 38.7012, "lon_deg": 27.9104, "alt_m": 240.0}
    text = path.read_text()
    for field in ("gsd_m", "thermal_to_rgb", "counts_to_kelvin", "origin", "convention"):
        assert f"{field}:" in text
