"""One short mission with the real sim world, sensor rig and perception pipeline."""

from __future__ import annotations

import json

import pytest

from swarm.inproc import MissionConfig, run_mission


@pytest.fixture(scope="module")
def real(tmp_path_factory):
    out = tmp_path_factory.mktemp("mission")
    cfg = MissionConfig(
        n_agents=3,
        scenario="wind-driven",
        duration_s=12.0,
        camera_hz=4.0,
        kill_leader_at_s=6.0,
        out_dir=str(out),
    )
    return run_mission(cfg, return_result=True), out


@pytest.fixture(scope="module")
def nominal():
    """20 s at 0 % loss, no kill: long enough for the 10 s formation settle."""
    cfg = MissionConfig(n_agents=3, scenario="wind-driven", duration_s=20.0, camera_hz=4.0)
    return run_mission(cfg, return_result=True)


def test_real_pipeline_perimeter_matches_the_sim_truth(nominal):
    s = nominal.summary
    assert s["perimeter_iou_samples"] >= 20
    assert s["perimeter_iou"] >= 0.9, s["perimeter_iou"]


def test_real_mission_holds_formation_and_buffers(nominal):
    s = nominal.summary
    assert s["formation_samples"] >= 50
    assert s["formation_rms_m"] <= 3.0, s["formation_rms_m"]
    assert s["collision_violations"] == 0
    assert s["handovers"] == []


def test_real_mission_reports_loop_time_and_guidance_timing(nominal):
    s = nominal.summary
    assert s["loop_ms"]["p95"] is not None and s["loop_ms"]["p95"] > 0
    assert s["loop_ms"]["p50"] <= s["loop_ms"]["p95"]
    # On simulated time receive - stamp is the step, not a latency: the summary says n/a. On
    # a perfect link each guidance is handled at the step it is published in: its stamp is
    # taken when published, not after the camera frame.
    assert s["guidance_latency_ms"] is None
    rx_minus_stamp_ms = [
        (g[0] - g[1]) * 1000.0 for r in nominal.truth for g in r.get("guidance_rx", [])
    ]
    assert rx_minus_stamp_ms and max(abs(v) for v in rx_minus_stamp_ms) < 1.0
    assert s["guidance_age_ms_p95"] <= 600
    assert s["guidance_bytes"]["max"] <= 250


def test_outputs_are_written(real):
    _res, out = real
    summary = json.loads((out / "summary.json").read_text())
    assert summary["n_agents"] == 3
    assert (out / "tracks.png").stat().st_size > 10_000
    lines = (out / "events.jsonl").read_text().splitlines()
    assert any(json.loads(x)["kind"] == "killed" for x in lines)


def test_leader_perimeter_reaches_followers_from_the_real_pipeline(real):
    res, _out = real
    s = res.summary
    assert s["perimeter_iou_samples"] > 0
    assert s["perimeter_iou"] >= 0.9, s["perimeter_iou"]  # across the handover too
    assert s["loop_ms"]["p95"] is not None and s["loop_ms"]["p95"] > 0
    assert s["collision_violations"] == 0
    assert s["guidance_bytes"]["max"] <= 250
    assert s["messages"]["malformed"] == 0


def test_new_leader_runs_its_own_perception_after_the_kill(real):
    res, _out = real
    kill = res.summary["kill"]
    assert kill["replaced_within_s"] is not None and kill["replaced_within_s"] <= 2.5
    new = res.runtimes[kill["new_leader"]]
    assert new.agent.is_leader and new.perception.running
    assert new.agent.perimeter_src.get("sender") == kill["new_leader"]
