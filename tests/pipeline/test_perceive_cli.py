"""``emberline perceive``: the frame-directory reader, its outputs and its error cases."""

from __future__ import annotations

import json
import math

import cv2
import numpy as np
import pytest

from agents.cli import main

from .synthetic import make_frame


def _write_dir(tmp_path, n=2, *, pose=True, fire=True, **extra):
    frame = make_frame(fire=fire)
    frames = []
    for k in range(n):
        cv2.imwrite(str(tmp_path / f"t{k}.png"), frame.thermal_counts)
        cv2.imwrite(str(tmp_path / f"c{k}.png"), frame.rgb)
        entry = {"t_s": 0.5 * k, "thermal": f"t{k}.png", "rgb": f"c{k}.png"}
        if pose:
            entry["pose"] = {"x_m": 10.0, "y_m": 20.0, "alt_m": 171.5, "yaw_rad": math.pi / 2}
        frames.append(entry)
    meta = {
        "gsd_m": 0.5,
        "thermal_to_rgb": frame.thermal_to_rgb.tolist(),
        "counts_to_kelvin": [0.01, 0.0],
        "frames": frames,
    }
    meta.update(extra)
    (tmp_path / "frames.json").write_text(json.dumps(meta))
    return frame


def _perceive(tmp_path, *args):
    return main(["perceive", str(tmp_path), "--out", str(tmp_path / "out"), *args])


def test_perceive_writes_perimeters_json_and_geojson(tmp_path, capsys):
    frame = _write_dir(tmp_path)
    assert _perceive(tmp_path) == 0
    out = json.loads((tmp_path / "out" / "perimeters.json").read_text())
    assert [f["t_s"] for f in out["frames"]] == [0.0, 0.5]
    first = out["frames"][0]
    assert set(first) >= {"t_s", "polylines", "confidence", "ms"}
    poly = first["polylines"][0]
    assert poly["closed"] is True
    pts = np.array(poly["points"])
    from pipeline import metrics

    mask = metrics.fill_polylines([pts], [True], frame.truth_thermal.shape)
    assert metrics.iou(mask, frame.truth_thermal) > 0.95
    geo = json.loads((tmp_path / "out" / "perimeters.geojson").read_text())
    assert geo["type"] == "FeatureCollection" and len(geo["features"]) == 2
    ring = geo["features"][0]["geometry"]["coordinates"][0][0]
    assert ring[0] == ring[-1]
    assert "2 frames" in capsys.readouterr().out


def test_perceive_without_poses_writes_no_geojson_and_accepts_8_bit_thermal(tmp_path):
    frame = _write_dir(tmp_path, n=1, pose=False)
    t8 = cv2.normalize(frame.thermal_counts, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)
    cv2.imwrite(str(tmp_path / "t0.png"), t8)
    meta = json.loads((tmp_path / "frames.json").read_text())
    del meta["counts_to_kelvin"]
    (tmp_path / "frames.json").write_text(json.dumps(meta))
    assert _perceive(tmp_path, "--mode", "thermal-only") == 0
    out = json.loads((tmp_path / "out" / "perimeters.json").read_text())
    assert len(out["frames"][0]["polylines"]) == 1
    assert not (tmp_path / "out" / "perimeters.geojson").exists()


def test_frame_with_no_fire_gives_an_empty_result(tmp_path):
    _write_dir(tmp_path, n=1, fire=False)
    assert _perceive(tmp_path) == 0
    out = json.loads((tmp_path / "out" / "perimeters.json").read_text())
    assert out["frames"][0]["polylines"] == []


def _expect_error(tmp_path, capsys, pattern):
    assert _perceive(tmp_path) == 2
    err = capsys.readouterr().err
    assert err.startswith("emberline perceive: error: ")
    assert "Traceback" not in err
    assert pattern in err, err
    return err


def test_missing_image_names_the_frame(tmp_path, capsys):
    _write_dir(tmp_path)
    (tmp_path / "c1.png").unlink()
    _expect_error(tmp_path, capsys, "frame 1 (t_s=0.5): RGB file 'c1.png' not found")


def test_size_mismatch_names_the_frame(tmp_path, capsys):
    frame = _write_dir(tmp_path)
    cv2.imwrite(str(tmp_path / "t1.png"), frame.thermal_counts[:500])
    _expect_error(tmp_path, capsys, "frame 1 (t_s=0.5): thermal size 640x500 differs")


def test_empty_image_file_names_the_frame(tmp_path, capsys):
    _write_dir(tmp_path)
    (tmp_path / "t0.png").write_bytes(b"")
    _expect_error(tmp_path, capsys, "frame 0 (t_s=0): thermal file 't0.png' is empty")


def test_unreadable_image_names_the_frame(tmp_path, capsys):
    _write_dir(tmp_path)
    (tmp_path / "c0.png").write_bytes(b"not a png")
    _expect_error(tmp_path, capsys, "frame 0 (t_s=0): RGB file 'c0.png' is empty or not")


@pytest.mark.parametrize(
    ("homography", "pattern"),
    [
        ([[1, 0], [0, 1]], "finite 3x3"),
        ([[0, 0, 0], [0, 0, 0], [0, 0, 0]], "singular"),
        ([[1, 0, 9000], [0, 1, 0], [0, 0, 1]], "outside"),
    ],
)
def test_bad_homography_is_reported(tmp_path, capsys, homography, pattern):
    _write_dir(tmp_path, thermal_to_rgb=homography)
    err = _expect_error(tmp_path, capsys, pattern)
    if pattern == "outside":
        assert "frame 0" in err


def test_missing_frames_json_and_bad_json(tmp_path, capsys):
    _expect_error(tmp_path, capsys, "frames.json: not found")
    (tmp_path / "frames.json").write_text("{nope")
    _expect_error(tmp_path, capsys, "not valid JSON")
    (tmp_path / "frames.json").write_text(json.dumps({"gsd_m": 0.5, "frames": []}))
    _expect_error(tmp_path, capsys, "missing key 'thermal_to_rgb'")


def test_colour_thermal_image_is_rejected(tmp_path, capsys):
    frame = _write_dir(tmp_path, n=1)
    cv2.imwrite(str(tmp_path / "t0.png"), frame.rgb[:512, :640])
    _expect_error(tmp_path, capsys, "must be single-channel")
