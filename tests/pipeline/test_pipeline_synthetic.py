"""The whole pipeline on synthetic frame pairs with exact truth (no dependency on ``sim``)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline import (
    MODES,
    ConfigError,
    Perimeter,
    Pipeline,
    PipelineConfig,
    PipelineInputError,
    metrics,
)
from pipeline.camera import BOSON_640, CameraPose

from .synthetic import make_frame


def _fresh(counts, k):
    """Frame k of a still scene: a real camera's noise makes no two frames equal (an equal one
    is an FFC repeat, which the pipeline holds), so one pixel differs by k counts."""
    out = counts.copy()
    out[0, 0] += k
    return out


def _run(mode, frame, n=3, pipe=None, **kw):
    pipe = pipe or Pipeline(mode=mode)
    for k in range(n):
        out = pipe.process(
            _fresh(frame.thermal_counts, k),
            frame.rgb,
            gsd_m=frame.gsd_m,
            thermal_to_rgb=frame.thermal_to_rgb,
            t_s=0.1 * k,
            counts_to_kelvin=frame.counts_to_kelvin,
            **kw,
        )
    return out


def _filled(per: Perimeter, shape=(512, 640)):
    return metrics.fill_polylines(per.polylines_px, per.closed, shape)


@pytest.fixture(scope="module")
def calm_frame():
    return make_frame()


@pytest.mark.parametrize("mode", MODES)
def test_every_mode_returns_a_well_formed_perimeter(mode, calm_frame):
    per = _run(mode, calm_frame, n=2)
    assert isinstance(per, Perimeter)
    assert len(per.polylines_px) == len(per.closed) >= 1
    for p in per.polylines_px:
        assert p.dtype == np.float64 and p.ndim == 2 and p.shape[1] == 2 and len(p) >= 3
        assert np.all((p[:, 0] >= 0) & (p[:, 0] <= 639) & (p[:, 1] >= 0) & (p[:, 1] <= 511))
    assert 0.0 <= per.confidence <= 1.0
    assert per.t_s == pytest.approx(0.1) and per.gsd_m == calm_frame.gsd_m
    assert per.polylines_m is None and "total" in per.stage_ms
    assert metrics.iou(_filled(per), calm_frame.truth_thermal) > 0.9


def test_fusion_is_accurate_and_sharper_than_thermal_only(calm_frame):
    fused = _filled(_run("fusion", calm_frame))
    thermal = _filled(_run("thermal-only", calm_frame))
    truth = calm_frame.truth_thermal
    assert metrics.iou(fused, truth) >= 0.97
    assert metrics.boundary_f1(fused, truth, 1.0) >= metrics.boundary_f1(thermal, truth, 1.0)
    # the halo widens the thermal boundary a little; the RGB edge sits on the truth
    off_fused = np.abs(metrics.signed_offsets_px(fused, truth)).mean()
    off_thermal = np.abs(metrics.signed_offsets_px(thermal, truth)).mean()
    assert off_fused < 0.6 * off_thermal


def test_vertex_count_is_capped_and_rdp_off_keeps_the_raw_polyline(calm_frame):
    per = _run("fusion", calm_frame, pipe=Pipeline(PipelineConfig(max_vertices=12)))
    assert per.vertex_count <= 12
    raw = _run("fusion-no-rdp", calm_frame)
    assert raw.vertex_count > 5 * _run("fusion", calm_frame).vertex_count


def test_smoke_lowers_confidence_but_keeps_the_thermal_boundary():
    clear = _run("fusion", make_frame())
    smoky = make_frame(smoke=0.85)
    per = _run("fusion", smoky)
    assert per.confidence < clear.confidence
    assert metrics.iou(_filled(per), smoky.truth_thermal) >= 0.95


def test_texture_does_not_pull_the_fused_boundary_away():
    frame = make_frame(texture=1.0)
    per = _run("fusion", frame)
    assert metrics.iou(_filled(per), frame.truth_thermal) >= 0.95


def test_a_frame_with_no_fire_gives_an_empty_result():
    frame = make_frame(fire=False)
    for mode in ("fusion", "thermal-only"):
        per = _run(mode, frame)
        assert per.empty and per.polylines_px == () and per.confidence == 0.0
    # and without calibration, from the histogram alone
    pipe = Pipeline()
    per = pipe.process(
        frame.thermal_counts, frame.rgb, gsd_m=0.5, thermal_to_rgb=frame.thermal_to_rgb, t_s=0.0
    )
    assert per.empty


def test_fire_cut_by_the_border_is_a_closed_polygon_along_the_border():
    frame = make_frame(centre=(600.0, 256.0), axes=(150.0, 120.0), angle_deg=0.0)
    per = _run("fusion", frame)
    assert len(per.polylines_px) == 1 and per.closed == (True,)
    poly = per.polylines_px[0]
    on_edge = poly[:, 0] == 639.0
    assert on_edge.sum() >= 2  # the polygon runs along the right border
    assert metrics.iou(_filled(per), frame.truth_thermal) >= 0.95


def test_two_separate_fires_give_two_polylines():
    a = make_frame(centre=(170.0, 256.0), axes=(90.0, 70.0))
    b = make_frame(centre=(470.0, 256.0), axes=(80.0, 60.0))
    a.thermal_counts = np.maximum(a.thermal_counts, b.thermal_counts)
    a.rgb = np.where(b.truth_rgb[..., None], b.rgb, a.rgb)
    truth = a.truth_thermal | b.truth_thermal
    per = _run("fusion", a)
    assert len(per.polylines_px) == 2
    assert metrics.iou(_filled(per), truth) >= 0.95


def test_world_coordinates_with_intrinsics_and_pose(calm_frame):
    alt = calm_frame.gsd_m * 640 / (2 * math.tan(BOSON_640.hfov_rad / 2))
    pose = CameraPose(100.0, -50.0, alt, yaw_rad=math.pi / 2)
    per = _run("fusion", calm_frame, thermal_intrinsics=BOSON_640, pose=pose)
    assert per.polylines_m is not None and len(per.polylines_m) == len(per.polylines_px)
    centre = per.polylines_m[0].mean(axis=0)
    assert abs(centre[0] - 100.0) < 5 and abs(centre[1] + 50.0) < 5
    # an ellipse of semi-axes 150 x 100 px at 0.5 m/px: area ≈ π·75·50 m²
    x, y = per.polylines_m[0].T
    area = 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))
    assert area == pytest.approx(math.pi * 75 * 50, rel=0.05)


def test_moving_camera_state_is_carried_into_the_new_frame(calm_frame):
    alt = calm_frame.gsd_m * 640 / (2 * math.tan(BOSON_640.hfov_rad / 2))
    pipe = Pipeline()
    kw = dict(gsd_m=0.5, thermal_to_rgb=calm_frame.thermal_to_rgb, counts_to_kelvin=(0.01, 0.0))
    pipe.process(calm_frame.thermal_counts, calm_frame.rgb, t_s=0.0, thermal_intrinsics=BOSON_640,
                 pose=CameraPose(0.0, 0.0, alt), **kw)  # fmt: skip
    # the camera moved 10 px worth; the scene (same images) moved with it: the EMA state is
    # warped, and the result stays consistent rather than smeared
    moved = CameraPose(5.0, 0.0, alt)
    per = pipe.process(_fresh(calm_frame.thermal_counts, 1), calm_frame.rgb, t_s=0.1,
                       thermal_intrinsics=BOSON_640, pose=moved, **kw)  # fmt: skip
    assert not per.repeated
    assert metrics.iou(_filled(per), calm_frame.truth_thermal) >= 0.93


def test_same_input_same_output(calm_frame):
    a = _run("fusion", calm_frame)
    b = _run("fusion", calm_frame)
    assert all(np.array_equal(p, q) for p, q in zip(a.polylines_px, b.polylines_px, strict=True))


def test_bad_inputs_raise_named_errors(calm_frame):
    pipe = Pipeline()
    kw = dict(gsd_m=0.5, thermal_to_rgb=calm_frame.thermal_to_rgb, t_s=0.0)
    with pytest.raises(PipelineInputError, match="thermal frame"):
        pipe.process(np.zeros((0, 0), np.uint16), calm_frame.rgb, **kw)
    with pytest.raises(PipelineInputError, match="uint16 or uint8"):
        pipe.process(calm_frame.thermal_counts.astype(np.float32), calm_frame.rgb, **kw)
    with pytest.raises(PipelineInputError, match="RGB frame"):
        pipe.process(calm_frame.thermal_counts, calm_frame.rgb[..., 0], **kw)
    with pytest.raises(PipelineInputError, match="singular"):
        pipe.process(calm_frame.thermal_counts, calm_frame.rgb, gsd_m=0.5,
                     thermal_to_rgb=np.zeros((3, 3)), t_s=0.0)  # fmt: skip
    far = calm_frame.thermal_to_rgb.copy()
    far[0, 2] += 5000
    with pytest.raises(PipelineInputError, match="outside"):
        pipe.process(calm_frame.thermal_counts, calm_frame.rgb, gsd_m=0.5, thermal_to_rgb=far,
                     t_s=0.0)  # fmt: skip
    with pytest.raises(ConfigError, match="gsd_m"):
        pipe.process(calm_frame.thermal_counts, calm_frame.rgb, gsd_m=-1.0,
                     thermal_to_rgb=calm_frame.thermal_to_rgb, t_s=0.0)  # fmt: skip
    with pytest.raises(ConfigError, match="unknown pipeline mode"):
        Pipeline(mode="magic")
    with pytest.raises(ConfigError, match="rdp_eps_gsd"):
        PipelineConfig(rdp_eps_gsd=0.0)


def test_thermal_only_needs_no_rgb(calm_frame):
    per = Pipeline(mode="thermal-only").process(
        calm_frame.thermal_counts, None, gsd_m=0.5, thermal_to_rgb=None, t_s=0.0,
        counts_to_kelvin=(0.01, 0.0),
    )  # fmt: skip
    assert len(per.polylines_px) == 1


def test_gsd_ties_scale_with_the_frame():
    cfg = PipelineConfig(min_region_m2=4.0, morph_radius_gsd=2.0, gate_gsd=3.0)
    fine, coarse = cfg.resolve(0.1), cfg.resolve(1.0)
    assert fine.min_region_px == pytest.approx(400.0) and coarse.min_region_px == pytest.approx(4.0)
    assert fine.morph_radius_px == coarse.morph_radius_px == 2
    assert fine.gate_px == 3.0


def test_a_fire_that_goes_out_or_moves_is_followed_within_a_few_frames():
    pipe = Pipeline()
    here = make_frame(centre=(200.0, 200.0), axes=(80.0, 60.0))
    there = make_frame(centre=(460.0, 330.0), axes=(70.0, 50.0))
    none = make_frame(fire=False)
    kw = dict(gsd_m=0.5, thermal_to_rgb=here.thermal_to_rgb, counts_to_kelvin=(0.01, 0.0))
    for k in range(3):
        pipe.process(_fresh(here.thermal_counts, k), here.rgb, t_s=0.1 * k, **kw)
    for k in range(3):
        per = pipe.process(_fresh(there.thermal_counts, k), there.rgb, t_s=1 + 0.1 * k, **kw)
    assert len(per.polylines_px) == 1
    assert metrics.iou(_filled(per), there.truth_thermal) >= 0.95
    for k in range(3):
        per = pipe.process(_fresh(none.thermal_counts, k), none.rgb, t_s=2 + 0.1 * k, **kw)
    assert per.empty


def test_a_frozen_thermal_frame_holds_the_last_observed_perimeter(calm_frame):
    """An FFC freeze repeats the thermal image: no new observation. The last real frame's
    perimeter stands, with its own time and flagged, and the camera's motion during the freeze
    is not applied to the held state: the next real frame is moved from the last real pose."""
    alt = calm_frame.gsd_m * 640 / (2 * math.tan(BOSON_640.hfov_rad / 2))
    pipe = Pipeline()
    kw = dict(gsd_m=0.5, thermal_to_rgb=calm_frame.thermal_to_rgb, counts_to_kelvin=(0.01, 0.0))
    counts = calm_frame.thermal_counts
    first = pipe.process(counts, calm_frame.rgb, t_s=0.0, thermal_intrinsics=BOSON_640,
                         pose=CameraPose(0.0, 0.0, alt), **kw)  # fmt: skip
    assert not first.repeated
    held = pipe.process(counts.copy(), calm_frame.rgb, t_s=0.1, thermal_intrinsics=BOSON_640,
                        pose=CameraPose(3.0, 0.0, alt), **kw)  # fmt: skip
    assert held.repeated and held.t_s == 0.0 and held.confidence == first.confidence
    for a, b in zip(held.polylines_m, first.polylines_m, strict=True):
        assert np.array_equal(a, b)
    assert pipe.state.frames == 1  # the repeat moved nothing
    moved = CameraPose(5.0, 0.0, alt)
    per = pipe.process(_fresh(counts, 1), calm_frame.rgb, t_s=0.2, thermal_intrinsics=BOSON_640,
                       pose=moved, **kw)  # fmt: skip
    assert not per.repeated and per.t_s == 0.2
    assert metrics.iou(_filled(per), calm_frame.truth_thermal) >= 0.93
