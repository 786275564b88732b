"""``emberline perceive``: the frame-directory reader, its outputs and its error cases."""

from __future__ import annotations

import json
import math

import cv2
import numpy as np
import pytest

from emberline.cli import main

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
    frame = _write_dir(tmp_path, origin={"lat_deg": 38.7, "lon_deg": 27.9, "alt_m": 240.0})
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


_ORIGIN = {"lat_deg": 38.7012, "lon_deg": 27.9104, "alt_m": 240.0}


def test_enu_to_wgs84_known_points():
    from pipeline.geodesy import GeoOrigin, enu_to_wgs84

    o = GeoOrigin(**_ORIGIN)
    lon_lat_h = enu_to_wgs84(o, np.array([[0.0, 0.0], [0.0, 1000.0], [1000.0, 0.0]]))
    assert lon_lat_h[0] == pytest.approx([27.9104, 38.7012, 240.0], abs=1e-9)
    # 1000 m north: ~0.009 deg of latitude (meridian radius ~6.36e6 m at 38.7 deg), lon unchanged
    dlat = lon_lat_h[1, 1] - 38.7012
    assert dlat == pytest.approx(1000.0 / 6.3603e6 * 180 / math.pi, rel=1e-3)
    assert dlat == pytest.approx(0.008993, abs=3e-5)
    assert lon_lat_h[1, 0] == pytest.approx(27.9104, abs=1e-12)
    # 1000 m east: 1000 / ((N + h) cos lat) rad of longitude
    n_m = 6378137.0 / math.sqrt(1 - 0.00669438 * math.sin(math.radians(38.7012)) ** 2)
    dlon = 1000.0 / ((n_m + 240.0) * math.cos(math.radians(38.7012))) * 180 / math.pi
    assert lon_lat_h[2, 0] - 27.9104 == pytest.approx(dlon, rel=1e-6)
    # at the equator, 1000 m east of lon 0 is ~0.008983 deg
    eq = enu_to_wgs84(GeoOrigin(0.0, 0.0), np.array([[1000.0, 0.0]]))
    assert eq[0, 0] == pytest.approx(0.0089832, abs=1e-6) and abs(eq[0, 1]) < 1e-9


def test_perceive_with_origin_writes_wgs84_geojson(tmp_path):
    _write_dir(tmp_path, origin=_ORIGIN)
    assert _perceive(tmp_path) == 0
    geo = json.loads((tmp_path / "out" / "perimeters.geojson").read_text())
    assert geo["type"] == "FeatureCollection" and len(geo["features"]) == 2
    assert not (tmp_path / "out" / "perimeters_enu.json").exists()
    for feat in geo["features"]:
        assert feat["type"] == "Feature" and feat["geometry"]["type"] == "MultiPolygon"
        assert feat["properties"]["t_s"] in (0.0, 0.5)
        for polygon in feat["geometry"]["coordinates"]:
            for ring in polygon:
                assert len(ring) >= 4 and ring[0] == ring[-1]
                lon, lat = np.array(ring).T
                assert ((lon >= -180) & (lon <= 180)).all() and ((lat >= -90) & (lat <= 90)).all()
                # the camera is at (10, 20) m from the origin at 171.5 m: within ~200 m of it
                assert np.abs(lon - 27.9104).max() < 0.003 and np.abs(lat - 38.7012).max() < 0.003
                # RFC 7946: exterior rings counter-clockwise
                area2 = np.dot(lon[:-1], lat[1:]) - np.dot(lon[1:], lat[:-1])
                assert area2 > 0


def test_perceive_with_poses_but_no_origin_writes_local_metres_not_geojson(tmp_path, capsys):
    _write_dir(tmp_path)
    assert _perceive(tmp_path) == 0
    assert not (tmp_path / "out" / "perimeters.geojson").exists()
    enu = json.loads((tmp_path / "out" / "perimeters_enu.json").read_text())
    assert "ENU metres" in enu["coordinates"] and len(enu["frames"]) == 2
    ring = enu["frames"][0]["geometry"]["coordinates"][0][0]
    assert ring[0] == ring[-1]
    # metres around the camera at (10, 20): not degrees
    xy = np.array(ring)
    assert np.abs(xy - [10.0, 20.0]).max() < 300 and np.abs(xy).max() > 1.0
    assert "perimeters_enu.json" in capsys.readouterr().out


def test_bad_origin_is_reported(tmp_path, capsys):
    _write_dir(tmp_path, origin={"lat_deg": 120.0, "lon_deg": 0.0})
    _expect_error(tmp_path, capsys, "frames.json: origin.lat_deg must be in [-90, 90]")


def test_perceive_help_names_both_world_outputs(capsys):
    with pytest.raises(SystemExit):
        main(["perceive", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "perimeters.geojson" in out and "perimeters_enu.json" in out and "origin" in out


def test_frame_path_outside_the_directory_is_rejected(tmp_path, capsys):
    sub = tmp_path / "d"
    sub.mkdir()
    _write_dir(sub)
    meta = json.loads((sub / "frames.json").read_text())
    meta["frames"][1]["thermal"] = "../../etc/passwd"
    (sub / "frames.json").write_text(json.dumps(meta))
    assert main(["perceive", str(sub), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "frames.json: frame 1 (t_s=0.5): thermal file '../../etc/passwd' is outside" in err


def test_error_messages_name_frames_json_and_the_path_relative_to_dir(tmp_path, capsys):
    (tmp_path / "img").mkdir()
    _write_dir(tmp_path)
    meta = json.loads((tmp_path / "frames.json").read_text())
    meta["frames"][0]["thermal"] = "img/missing.png"
    (tmp_path / "frames.json").write_text(json.dumps(meta))
    _expect_error(
        tmp_path, capsys, "frames.json: frame 0 (t_s=0): thermal file 'img/missing.png' not found"
    )
