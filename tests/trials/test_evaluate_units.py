"""The evaluation's pure parts without missions: the power model, the knee, corners, the
comparison and claim verdicts, and the naive follow-edge leader."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.naive_edge import naive_follow_edge
from agents.tangent import TangentParams
from trials.evaluate import power
from trials.evaluate.claims import build_claims, compare
from trials.evaluate.corners import corner_hausdorff_px, knee_index, true_corners_px
from trials.evaluate.tables import Table, aggregate, fmt


def test_hover_power_is_momentum_theory_plus_profile():
    af = power.Airframe()
    p = power.rotor_power_w(af, 0.0)
    rho, a, w = af.air_density_kgpm3, af.disc_area_m2, af.weight_n
    ideal = w**1.5 / math.sqrt(2 * rho * a)
    assert p["induced_W"] == pytest.approx((1 + af.induced_correction_k) * ideal)
    assert p["parasitic_W"] == 0.0
    assert p["profile_W"] > 0


def test_power_curve_is_a_bucket_and_compute_costs_endurance():
    af = power.Airframe()
    speeds = np.linspace(0, 25, 51)
    total = [power.rotor_power_w(af, float(v))["rotor_W"] for v in speeds]
    best = int(np.argmin(total))
    assert 0 < best < len(speeds) - 1  # cheaper than hover at some speed, dearer at the top
    idle = power.endurance(af, 12.0, 0.0)
    busy = power.endurance(af, 12.0, 2.0)
    assert busy["endurance_min"] < idle["endurance_min"]
    assert busy["range_km"] == pytest.approx(12.0 * 3.6 * busy["endurance_min"] / 60.0)


def test_every_power_parameter_has_a_source():
    for p in power.PARAMETERS:
        assert p.source and p.unit, p.name


def test_knee_of_an_l_shaped_curve():
    k = [1, 2, 3, 4, 5, 6, 7, 8]
    b = [400, 200, 120, 100, 95, 92, 90, 89]
    assert knee_index(k, b) == 2
    assert knee_index([1, 2], [3, 4]) is None
    assert knee_index([1, 2, 3], [5, 5, 5]) is None


def test_corners_of_a_square_and_their_hausdorff_distance():
    mask = np.zeros((80, 80), bool)
    mask[20:60, 20:60] = True
    corners = true_corners_px(mask)
    assert len(corners) == 4
    square = np.array([[20, 20], [59, 20], [59, 59], [20, 59]], float)
    assert corner_hausdorff_px(corners, [square], [True]) < 1.0
    cut = np.array([[30, 20], [59, 20], [59, 59], [20, 59], [20, 30]], float)  # a corner cut
    assert corner_hausdorff_px(corners, [cut], [True]) > 5.0


def test_compare_needs_disjoint_intervals():
    assert compare(1.0, 0.1, 2.0, 0.1) == "lower"
    assert compare(2.0, 0.1, 1.0, 0.1) == "higher"
    assert compare(1.0, 0.6, 2.0, 0.6) == "indistinguishable"
    assert compare(None, None, 1.0, 0.0) == "n/a"


def _baselines(ours: dict, naive: dict) -> Table:
    t = Table("baselines", "", ["baseline"])
    for label, s in (("proposed (fusion + tangent)", ours), ("naive follow-edge", naive)):
        t.stats.append({"baseline": label, "n": 3, **s})
    return t


def _tables(ours, naive):
    empty = Table("x", "", [])
    return {"baselines": _baselines(ours, naive), "budget": empty, "ingress": empty, "power": empty}


def _fig(path, jit, sd=1.0, cov=0.5, iou=0.9, ci=0.1):
    return {
        "path_per_uav_m": path,
        "path_per_uav_m_ci": ci,
        "heading_jitter_deg": jit,
        "heading_jitter_deg_ci": ci,
        "sd_std_m": sd,
        "sd_std_m_ci": ci,
        "coverage_iou": cov,
        "coverage_iou_ci": 0.01,
        "perimeter_iou": iou,
        "perimeter_iou_ci": 0.01,
    }


@pytest.mark.parametrize(
    ("ours", "naive", "verdict"),
    [
        (_fig(10, 2), _fig(20, 5), "holds"),
        (_fig(30, 8), _fig(20, 5), "does not hold"),
        (_fig(30, 2), _fig(20, 5), "holds only for jitter"),
        (_fig(20, 5), _fig(20.05, 5.05), "not shown"),
    ],
)
def test_path_and_jitter_verdict_follows_the_numbers(ours, naive, verdict):
    claims = build_claims(_tables(ours, naive))
    assert claims.stats[0]["verdict"].startswith(verdict)


def test_coverage_verdict_says_which_figure_fell():
    claims = build_claims(_tables(_fig(10, 2, cov=0.3), _fig(20, 5, cov=0.5)))
    assert claims.stats[1]["verdict"] == "does not hold: coverage_iou lower"
    claims = build_claims(_tables(_fig(10, 2, cov=0.5), _fig(20, 5, cov=0.5)))
    assert claims.stats[1]["verdict"] == "holds"


def test_aggregate_takes_only_ok_cells_and_counts_the_rest():
    recs = [
        {"status": "ok", "value": {"m": 1.0}, "g": "a"},
        {"status": "ok", "value": {"m": 3.0}, "g": "a"},
        {"status": "error", "value": None, "g": "a"},
    ]
    ((key, s),) = aggregate(recs, lambda r: (r["g"],), ["m"])
    assert key == ("a",) and s["n"] == 2 and s["runs"] == 3 and s["m"] == 2.0
    assert s["m_ci"] == pytest.approx(12.706 * math.sqrt(2) / math.sqrt(2), rel=1e-3)
    assert fmt(None) == "n/a" and fmt(1234.6) == "1235" and fmt(0.123456) == "0.1235"


def test_naive_leader_heads_for_the_vertex_after_the_nearest_one():
    # a square fire, counter-clockwise (fire on the left); the leader just outside its south side
    square = np.array([[0, 0], [100, 0], [100, 100], [0, 100]], float)
    params = TangentParams(v0_mps=12.0, standoff_m=10.0)
    res = naive_follow_edge((-5.0, -12.0), [square], [True], params)
    assert res is not None
    assert math.hypot(res.vx_mps, res.vy_mps) == pytest.approx(12.0)
    assert res.nearest_xy == (0.0, 0.0)
    # heading east, for (100, -10): the next vertex pushed out on the unburned side
    assert res.heading_rad == pytest.approx(math.atan2(2.0, 105.0), abs=1e-6)
    assert naive_follow_edge((0.0, 0.0), [], [], params) is None


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["--seeds", "0"], "--seeds 0: must be at least 1"),
        (["--jobs", "two"], "--jobs 'two': expected an integer"),
        (["--only", "no-such-cell*"], "--only no-such-cell*: matches no cell"),
        (["--report-only"], "holds no cells/ folder"),
        (["--jobs", "2", "--cluster", "tcp://127.0.0.1:1"], "--jobs and --cluster"),
    ],
)
def test_bad_options_are_one_named_line(argv, words, tmp_path, capsys):
    from emberline.cli import main

    try:
        code = main(["evaluate", "--size", "tiny", "--out", str(tmp_path / "e"), *argv])
    except SystemExit as exc:  # refused by the parser
        code = exc.code
    err = capsys.readouterr().err.strip()
    assert code == 2 and words in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "e" / "cells").exists()


def test_knee_of_the_rdp_trade_off_is_where_bytes_start_to_cost_corners():
    # k = 1..6: bytes fall fast while the corner distance barely grows, then corners go
    hausdorff = [0.5, 0.6, 0.7, 0.8, 3.0, 6.0]
    nbytes = [400, 200, 120, 100, 95, 92]
    assert knee_index(hausdorff, nbytes) == 3


def test_a_mixed_path_and_jitter_verdict_names_the_figure_that_got_worse():
    claims = build_claims(_tables(_fig(30, 2), _fig(20, 5)))
    assert claims.stats[0]["verdict"] == "holds only for jitter; path length is higher"
    claims = build_claims(_tables(_fig(10, 5), _fig(20, 5.05)))
    assert claims.stats[0]["verdict"] == "holds only for path length; jitter not shown"


def test_every_cell_key_is_unique_and_carries_every_argument():
    from trials.evaluate.plan import SIZES, build_plan

    for size in SIZES.values():
        specs = build_plan(size)
        assert len({s.key for s in specs}) == len(specs)
        for s in specs:
            if s.fn == "frames_cell":
                assert f"_f{s.kwargs['frames']}_" in s.key, s.key
            if s.fn == "rdp_cell":
                assert f"_f{s.kwargs['frames']}_" in s.key, s.key
    # the frame count differs between sizes, so their perception cells never share a key
    tiny = {s.key for s in build_plan(SIZES["tiny"]) if s.fn == "frames_cell"}
    quick = {s.key for s in build_plan(SIZES["quick"]) if s.fn == "frames_cell"}
    assert not tiny & quick


def test_resume_keeps_a_record_only_for_the_same_function_and_arguments():
    from trials.evaluate.plan import CellSpec
    from trials.evaluate.store import finished

    spec = CellSpec("k", "rdp_cell", {"seed": 0})
    rec = {"key": "k", "fn": "trials.evaluate.cells.rdp_cell", "kwargs": {"seed": 0}}
    assert finished({"k": {**rec, "status": "ok"}}, [spec]) == {"k"}
    assert finished({"k": {**rec, "status": "error"}}, [spec]) == set()
    assert finished({"k": {**rec, "status": "ok", "kwargs": {"seed": 1}}}, [spec]) == set()
    other = {**rec, "status": "ok", "fn": "trials.evaluate.cells.frames_cell"}
    assert finished({"k": other}, [spec]) == set()


def test_a_mission_cells_peak_memory_is_its_own():
    from trials.evaluate.cells import _peak_rss_mb, _reset_peak_rss

    if not _reset_peak_rss():
        pytest.skip("the peak resident memory cannot be reset here (not Linux)")
    big = np.ones(2**23)  # 64 MiB, touched
    del big
    before = _peak_rss_mb()
    assert _reset_peak_rss()
    after = _peak_rss_mb()
    assert before is not None and after is not None and before - after > 40


def test_a_redraw_covers_the_seeds_the_run_had_and_refuses_another_size(tmp_path, capsys):
    import json

    from emberline.cli import main

    out = tmp_path / "e"
    (out / "cells").mkdir(parents=True)
    (out / "plan.json").write_text(json.dumps({"size": "tiny", "seeds": 3}))
    assert main(["evaluate", "--size", "tiny", "--out", str(out), "--report-only"]) == 0
    keys = {line.split(",")[0] for line in (out / "cells.csv").read_text().splitlines()[1:]}
    assert any(k.endswith("_s2") for k in keys) and any(k.endswith("_s1003") for k in keys)
    capsys.readouterr()
    code = main(["evaluate", "--size", "quick", "--out", str(out), "--report-only"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "was run with --size tiny" in err and len(err.splitlines()) == 1


def test_a_figure_some_cells_lack_has_its_own_n():
    from trials.evaluate.sections import _grouped

    recs = [
        {"status": "ok", "value": {"m": 1.0, "r": None}, "g": "a"},
        {"status": "ok", "value": {"m": 3.0, "r": 2.0}, "g": "a"},
    ]
    ((_key, s),) = aggregate(recs, lambda r: (r["g"],), ["m", "r"])
    assert (s["n"], s["m_n"], s["r_n"]) == (2, 2, 1) and s["r_ci"] is None
    t = _grouped("x", "x", recs, ["g"], lambda r: (r["g"],), ["m", "r"])
    assert "r_n" in t.columns and "m_n" not in t.columns
    assert t.rows[0][t.columns.index("r_n")] == "1"


def _received_perimeter(seq: int, polylines, footprint) -> dict:
    return {
        "t_s": float(seq),
        "role": "follower",
        "perimeter": {
            "src": {"sender": 0, "term": 1, "seq": seq},
            "polylines_m": polylines,
            "closed": [False] * len(polylines),
            "footprint_m": footprint,
        },
    }


def test_heading_jitter_is_the_fire_edges_not_the_footprint_borders():
    from trials.evaluate.mission_metrics import heading_jitter_deg

    fp = [[0, 0], [100, 0], [100, 100], [0, 100]]
    edge = [[20, 20], [50, 30], [80, 20]]  # the fire edge, unchanged between the two
    # the cut along the footprint's bottom border, then the same cut after the camera turned
    cut0, cut1 = [[10, 0.5], [90, 0.5]], [[10, 0.5], [90, 1.5]]
    recs = [_received_perimeter(1, [edge, cut0], fp), _received_perimeter(2, [edge, cut1], fp)]
    assert heading_jitter_deg({1: {"records": recs}}) == pytest.approx(0.0, abs=1e-9)
    turned = [[20, 20], [50, 35], [80, 20]]
    recs[1] = _received_perimeter(2, [turned, cut1], fp)
    assert heading_jitter_deg({1: {"records": recs}}) > 5.0


def test_an_altitude_without_a_knee_keeps_its_row():
    from trials.evaluate.sections import rdp_tables

    sweep = [
        {"k": k, "vertices": 5, "bytes": b, "corner_hausdorff_gsd": 1.0, "corner_hausdorff_m": 0.1}
        for k, b in ((1, 60), (2, 50), (4, 47))
    ]
    rec = {"key": "a", "sections": ["rdp"], "status": "ok", "kwargs": {"altitude_m": 60.0}}
    _rdp, knee = rdp_tables({"a": {**rec, "value": {"gsd_m": 0.1, "sweep": sweep}}})
    assert knee.rows == [["60", "n/a", "n/a", "n/a", "n/a"]]  # corners kept at every k
