"""`emberline sim snapshot | frames | scenarios`: files written, errors reported in one line."""

from __future__ import annotations

import json

import cv2
import numpy as np

from emberline.cli import main


def test_snapshot_writes_four_pictures(tmp_path, capsys):
    rc = main(
        [
            "sim",
            "snapshot",
            "--scenario",
            "calm",
            "--t",
            "5",
            "--out",
            str(tmp_path),
            "--set",
            "wind_mps=2",
        ]
    )
    assert rc == 0
    for name in ("thermal.png", "rgb.png", "truth.png", "world.png"):
        img = cv2.imread(str(tmp_path / name))
        assert img is not None and img.size > 0, name
    assert cv2.imread(str(tmp_path / "rgb.png")).shape == (720, 1280, 3)
    assert "wrote" in capsys.readouterr().out


def test_frames_writes_the_perceive_directory_format(tmp_path):
    rc = main(
        ["sim", "frames", "--scenario", "wind-driven", "--out", str(tmp_path), "--count", "3"]
    )
    assert rc == 0
    meta = json.loads((tmp_path / "frames.json").read_text())
    assert meta["gsd_m"] > 0 and np.array(meta["thermal_to_rgb"]).shape == (3, 3)
    gain, offset = meta["counts_to_kelvin"]
    assert len(meta["frames"]) == 3
    import sim

    scn = sim.scenario("wind-driven")
    assert meta["origin"] == {
        "lat_deg": scn.origin_lat_deg,
        "lon_deg": scn.origin_lon_deg,
        "alt_m": scn.origin_alt_m,
    }
    fr = meta["frames"][1]
    assert fr["t_s"] > meta["frames"][0]["t_s"]
    assert set(fr["pose"]) == {"x_m", "y_m", "alt_m", "yaw_rad", "pitch_rad"}
    th = cv2.imread(str(tmp_path / fr["thermal"]), cv2.IMREAD_UNCHANGED)
    assert th.dtype == np.uint16 and th.shape == (512, 640)
    assert 250 < gain * float(np.median(th)) + offset < 1200
    assert cv2.imread(str(tmp_path / fr["rgb"])).shape == (720, 1280, 3)
    assert cv2.imread(str(tmp_path / fr["truth"]), cv2.IMREAD_GRAYSCALE).max() == 255


def test_bad_input_gets_one_line_error_and_exit_2(tmp_path, capsys):
    assert main(["sim", "snapshot", "--scenario", "nope", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert (
        err.startswith("emberline sim: error: unknown scenario 'nope'") and "Traceback" not in err
    )
    assert (
        main(["sim", "frames", "--scenario", "calm", "--out", str(tmp_path), "--set", "wind=3"])
        == 2
    )
    assert "unknown knob 'wind'" in capsys.readouterr().err
    assert (
        main(["sim", "frames", "--scenario", "calm", "--out", str(tmp_path), "--count", "0"]) == 2
    )


def test_scenarios_lists_presets_and_knobs(capsys):
    assert main(["sim", "scenarios"]) == 0
    out = capsys.readouterr().out
    assert "spot-fires" in out and "wind_mps = " in out


def test_snapshot_rejects_a_camera_outside_the_world(tmp_path, capsys):
    out = tmp_path / "o"
    rc = main(["sim", "snapshot", "--scenario", "calm", "--x", "99999", "--out", str(out)])
    assert rc == 2
    err = capsys.readouterr().err
    assert err.startswith(
        "emberline sim: error: --x 99999: the camera must be over the world, "
        "x and y in [-1024, 1024] m"
    )
    assert not out.exists()


def test_snapshot_rejects_a_footprint_that_leaves_the_world(capsys, tmp_path):
    # the centre is inside, the footprint is not
    rc = main(["sim", "snapshot", "--scenario", "calm", "--y", "1000", "--out", str(tmp_path)])
    assert rc == 2
    err = capsys.readouterr().err
    assert "footprint" in err and "leaves the world, x and y in [-1024, 1024] m" in err


def test_frames_rejects_a_path_that_flies_off_the_world(tmp_path, capsys):
    args = ["sim", "frames", "--scenario", "calm", "--out", str(tmp_path / "o")]
    assert main([*args, "--count", "3", "--hz", "1", "--speed-mps", "2000"]) == 2
    err = capsys.readouterr().err
    assert "the camera must be over the world" in err and "last frame" in err
    assert main([*args, "--x", "-5000", "--count", "1"]) == 2
    assert "--x -5000: the camera must be over the world" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def _help(capsys, *cmd):
    import pytest

    with pytest.raises(SystemExit):
        main(["sim", *cmd, "--help"])
    return capsys.readouterr().out


def test_each_sim_subcommand_help_says_what_it_writes_with_an_example(capsys):
    snap = _help(capsys, "snapshot")
    assert "world.png" in snap and "example:" in snap and "emberline sim snapshot --" in snap
    frames = _help(capsys, "frames")
    for name in ("thermal_NNNN.png", "rgb_NNNN.png", "truth_NNNN.png", "frames.json"):
        assert name in frames
    assert "emberline sim frames --" in frames
    scen = _help(capsys, "scenarios")
    assert "overrides" in scen and "emberline sim scenarios" in scen


def test_scenarios_lists_what_each_preset_overrides(capsys):
    assert main(["sim", "scenarios"]) == 0
    lines = capsys.readouterr().out.splitlines()
    smoke = lines.index(next(ln for ln in lines if ln.startswith("smoke ")))
    assert "smoke_density=0.8" in lines[smoke + 1] and "overrides:" in lines[smoke + 1]
    assert any(ln.strip() == "domain_m = 2048.0" for ln in lines)


def test_smoke_preset_plume_is_densest_over_the_head_as_documented():
    import math

    import sim

    scn = sim.scenario("smoke")
    assert "head" in sim.SCENARIO_DOCS["smoke"] and "flank" in sim.SCENARIO_DOCS["smoke"]
    depth, raster_to_world = sim.World(scn, 0).smoke_field(0.0)
    inv = np.linalg.inv(raster_to_world)

    def depth_at(x_m, y_m):
        col, row, _ = inv @ [x_m, y_m, 1.0]
        return float(depth[round(row), round(col)])

    cx, cy, a, b, th = scn.ellipse_m(scn.preburn_s)
    head = depth_at(cx + a * math.cos(th), cy + a * math.sin(th))
    flank = depth_at(cx - b * math.sin(th), cy + b * math.cos(th))
    assert head > 1.3 * flank > 0


def test_frames_of_a_randomised_uncalibrated_rig_carry_no_kelvin_map(tmp_path):
    import sim

    scn = sim.scenario("randomised", seed=0)
    assert not scn.radiometric and scn.rgb_scale == 0.75  # what seed 0 draws
    rc = main(["sim", "frames", "--scenario", "randomised", "--seed", "0", "--count", "2",
               "--out", str(tmp_path)])  # fmt: skip
    assert rc == 0
    meta = json.loads((tmp_path / "frames.json").read_text())
    assert "counts_to_kelvin" not in meta and meta["source"]["seed"] == 0
    assert cv2.imread(str(tmp_path / meta["frames"][0]["rgb"])).shape == (540, 960, 3)
    # The recorded homography is the calibrated one, at the drawn RGB resolution.
    h = np.array(meta["thermal_to_rgb"])
    centre = h @ np.array([319.5, 255.5, 1.0])
    np.testing.assert_allclose(centre[:2] / centre[2], (479.5, 269.5), atol=1e-6)
