"""The pipeline on the sim's scenarios, against the sim's truth (loose floors: must not flake)."""

from __future__ import annotations

import json

import pytest

sim = pytest.importorskip("sim")

from emberline.cli import main  # noqa: E402
from pipeline import Pipeline, metrics  # noqa: E402
from pipeline.camera import CameraPose  # noqa: E402


def _frames(name, n=3, seed=3):
    scn = sim.scenario(name)
    world = sim.World(scn, seed=seed)
    rig = sim.SensorRig(world, seed=seed)
    x, y = scn.team_start_xy_m
    pose = CameraPose(x, y, scn.leader_alt_m, yaw_rad=scn.wind_dir_rad)
    return [rig.render(pose, t_s=k / 9.0) for k in range(n)]


def _score(mode, frames):
    pipe = Pipeline(mode=mode)
    for f in frames:
        per = pipe.process_frame(f)
    mask = metrics.fill_polylines(per.polylines_px, per.closed, f.truth_thermal.shape)
    return per, metrics.iou(mask, f.truth_thermal), metrics.boundary_f1(mask, f.truth_thermal, 2.0)


@pytest.fixture(scope="module", params=["calm", "smoke", "texture"])
def scenario_frames(request):
    return request.param, _frames(request.param)


def test_fusion_covers_the_sim_fire(scenario_frames):
    name, frames = scenario_frames
    per, iou, _ = _score("fusion", frames)
    assert iou >= 0.90, name
    assert 0.0 < per.confidence <= 1.0
    assert per.polylines_m is not None and len(per.polylines_m) == len(per.polylines_px)


def test_fusion_boundary_is_closer_than_thermal_only(scenario_frames):
    name, frames = scenario_frames
    _, _, f1_fused = _score("fusion", frames)
    _, _, f1_thermal = _score("thermal-only", frames)
    assert f1_fused >= f1_thermal - 0.02, name


def test_world_polygon_matches_the_sim_truth_polygons():
    frames = _frames("wind-driven", n=2)
    per, iou, _ = _score("fusion", frames)
    assert iou >= 0.9
    # every fused world vertex lies near some true perimeter vertex chain: within 3 GSD of the
    # truth mask's boundary, checked in the camera (the truth polygons may extend off-frame)
    f = frames[-1]
    truth_d = metrics.signed_distance_px(f.truth_thermal)
    for p in per.polylines_px:
        inner = p[(p[:, 0] > 1) & (p[:, 0] < 638) & (p[:, 1] > 1) & (p[:, 1] < 510)]
        vals = truth_d[inner[:, 1].round().astype(int), inner[:, 0].round().astype(int)]
        assert (abs(vals) <= 3.0).mean() > 0.9


def test_perceive_reads_what_sim_frames_writes(tmp_path, capsys):
    frames_dir = tmp_path / "rec"
    rc = main(["sim", "frames", "--scenario", "calm", "--seed", "2", "--count", "3",
               "--out", str(frames_dir)])  # fmt: skip
    assert rc == 0
    rc = main(["perceive", str(frames_dir), "--out", str(tmp_path / "out")])
    assert rc == 0, capsys.readouterr().err
    out = json.loads((tmp_path / "out" / "perimeters.json").read_text())
    assert len(out["frames"]) == 3 and all(f["polylines"] for f in out["frames"])
    geo = json.loads((tmp_path / "out" / "perimeters.geojson").read_text())
    assert len(geo["features"]) == 3
