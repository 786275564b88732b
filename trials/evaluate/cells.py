"""The evaluation's cell functions: one mission, one perception sequence, one RDP sweep.

Each is module-level and picklable, takes JSON-able keyword arguments and returns a JSON-able
dict of figures, so ``trials.executor`` can run it on any worker and the result can be
written as it arrives. Heavy imports happen inside (the parser stays cheap).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

__all__ = ["frames_cell", "mission_cell", "rdp_cell", "reference_workload_ms"]

#: Time bin of the IoU-over-time series, s.
IOU_BIN_S = 2.0


def _finite(x):
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _prepare_worker() -> None:
    """On someone else's Dask worker, keep frame-sized arrays on the heap as trials' own
    cells do (``trials.cells._heap_for_frames``; a mission costs 1.7x the CPU otherwise)."""
    from trials.cells import _heap_for_frames

    _heap_for_frames()


def _reset_peak_rss() -> bool:
    """Reset this process's peak resident memory (Linux: ``5`` into /proc/self/clear_refs),
    so that the peak read after a cell is that cell's, not the worker's since it started
    (``ru_maxrss`` never falls: every cell after the largest would report the largest)."""
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


def _peak_rss_mb() -> float | None:
    """Peak resident memory since :func:`_reset_peak_rss` (VmHWM), MiB."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return float(line.split()[1]) / 1024.0
    except (OSError, ValueError, IndexError):
        pass
    return None


def mission_cell(
    *,
    scenario: str,
    seed: int,
    agents: int,
    duration_s: float,
    v0_mps: float = 10.0,
    pipeline_mode: str = "fusion",
    link: str = "none",
    beacon_hz: float = 5.0,
    leader_strategy: str = "tangent",
) -> dict:
    """One in-process mission on simulated time; its summary's figures and the paper's extras."""
    from swarm.inproc import MissionConfig, run_mission
    from swarm.tracks import tracks_by_agent
    from trials.evaluate import mission_metrics as mm

    _prepare_worker()
    overrides = [("v0_mps", float(v0_mps))]
    if leader_strategy != "tangent":
        overrides.append(("leader_strategy", leader_strategy))
    cfg = MissionConfig(
        n_agents=int(agents),
        scenario=scenario,
        seed=int(seed),
        duration_s=float(duration_s),
        link_spec=None if link == "none" else link,
        beacon_hz=float(beacon_hz),
        pipeline_mode=pipeline_mode,
        agent_overrides=tuple(overrides),
    )
    peak_reset = _reset_peak_rss()
    cpu0, wall0 = time.process_time(), time.perf_counter()
    res = run_mission(cfg, return_result=True)
    peak_mb = _peak_rss_mb() if peak_reset else None
    cpu_s, wall_s = time.process_time() - cpu0, time.perf_counter() - wall0
    s = res.summary
    tracks = tracks_by_agent(res.truth)
    world = next(iter(res.runtimes.values())).world if res.runtimes else None
    paths = [a["path_length_m"] for a in s.get("agents", [])]
    loop = s.get("loop_ms") or {}
    gbytes = s.get("guidance_bytes") or {}
    fire_map = s.get("fire_map") or {}
    out = {
        "formation_rms_m": _finite(s.get("formation_rms_m")),
        "perimeter_iou": _finite(s.get("perimeter_iou")),
        "coverage_iou": _finite(fire_map.get("fire_map_iou")),
        "path_per_uav_m": _finite(sum(paths) / len(paths)) if paths else None,
        "path_length_norm": _finite(s.get("path_length_norm")),
        "leader_speed_mps": _finite(mm.leader_speed_mps(tracks)),
        "perimeter_length_m": _finite(s.get("perimeter_length_m")),
        "boundary_jitter_m": _finite(s.get("boundary_jitter_m")),
        "heading_jitter_deg": _finite(mm.heading_jitter_deg(tracks)),
        "leader_course_jitter_deg": _finite(s.get("leader_course_jitter_deg")),
        "guidance_age_ms_p95": _finite(s.get("guidance_age_ms_p95")),
        "guidance_loss_max": _finite(s.get("guidance_loss_max")),
        "guidance_bytes_p50": _finite(gbytes.get("p50")),
        "loop_ms_p50": _finite(loop.get("p50")),
        "loop_ms_p95": _finite(loop.get("p95")),
        # On simulated time all agents share this process: CPU per agent per simulated second
        # is what one agent process would use flying in real time (rendering included).
        "cpu_pct_per_agent": 100.0 * cpu_s / (float(duration_s) * int(agents)),
        "rss_peak_mb": peak_mb,
        "collision_violations": _finite(s.get("collision_violations")),
        "handovers": float(len(s.get("handovers") or [])),
        "wall_s": wall_s,
    }
    if world is not None:
        out.update({k: _finite(v) for k, v in mm.signed_distance_stats(tracks, world).items()})
        out["iou_series"] = [[t, round(v, 5)] for t, v in mm.iou_series(tracks, world, IOU_BIN_S)]
    return out


def reference_workload_ms() -> float:
    """CPU time of a fixed workload (sorting 2**18 doubles, five times; median of three), ms:
    the same-run baseline the budget's per-frame figures can be read against."""
    import numpy as np

    data = np.random.default_rng(0).random(2**18)
    times = []
    for _ in range(3):
        c0 = time.process_time()
        for _ in range(5):
            np.sort(data)
        times.append((time.process_time() - c0) * 1e3)
    return float(sorted(times)[1])


def frames_cell(
    *,
    scenario: str,
    seed: int,
    mode: str,
    frames: int,
    overrides: dict | None = None,
) -> dict:
    """One pipeline mode over a drawn view of a scenario (``bench.pipeline_eval``'s scoring):
    IoU, boundary F1, Hausdorff, signed offset, vertices, RGB support and per-frame CPU time."""
    import cv2
    import numpy as np

    import sim
    from bench.pipeline_eval import run_mode, summarise, view_sequence

    _prepare_worker()
    scn = sim.scenario(scenario, seed=int(seed), **dict(overrides or {}))
    seq = view_sequence(scenario, int(seed), int(frames), scenario=scn)
    # one core, single threaded, as the embedded budget states and bench.pipeline_bench
    # measures (OpenCV's own threads otherwise add their CPU time to every frame's)
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        rows = run_mode(mode, seq)
    finally:
        cv2.setNumThreads(threads)
    figures = summarise(rows)
    support = [r["diagnostics"].get("rgb_support") for r in rows]
    support = [v for v in support if v is not None]
    keep = ("iou", "f1_1gsd", "h95_gsd", "offset_px", "abs_offset_px", "vertices")
    out = {k: _finite(figures.get(k)) for k in keep}
    out["cpu_ms_p50"] = _finite(figures.get("cpu_p50_ms"))
    out["cpu_ms_p95"] = _finite(figures.get("cpu_p95_ms"))
    out["rgb_support"] = _finite(np.mean(support)) if support else None
    out["frames_scored"] = float(figures.get("frames", 0))
    # every observed frame's CPU time (the budget pools them) and a fixed reference workload
    # timed in the same process, so that a slowed host shows in the figures
    out["cpu_ms_each"] = [round(r["cpu_ms"], 3) for r in rows if not r.get("repeated")]
    out["reference_ms"] = reference_workload_ms()
    return out


def rdp_cell(*, seed: int, altitude_m: float, ks: list[float], frames: int) -> dict:
    """RDP ε = k·GSD at one altitude: per k, vertices, Guidance bytes and the Hausdorff
    distance at the truth's corners (``trials.evaluate.corners``), on the last of ``frames``."""
    import sim
    from pipeline import Pipeline, PipelineConfig
    from pipeline.camera import CameraPose
    from trials.evaluate.corners import corner_hausdorff_px, guidance_bytes, true_corners_px

    scn = sim.scenario("spot-fires", seed=int(seed))
    world = sim.World(scn, seed=int(seed))
    rig = sim.SensorRig(world, seed=int(seed))
    x, y = scn.team_start_xy_m
    pose = CameraPose(x, y, float(altitude_m), yaw_rad=scn.wind_dir_rad)
    shots = [rig.render(pose, t_s=k / 9.0) for k in range(int(frames))]
    last = shots[-1]
    corners = true_corners_px(last.truth_thermal)
    rows = []
    for k in ks:
        pipe = Pipeline(PipelineConfig(rdp_eps_gsd=float(k)))
        per = None
        for f in shots:
            per = pipe.process_frame(f)
        h_px = corner_hausdorff_px(corners, per.polylines_px, per.closed)
        rows.append(
            {
                "k": float(k),
                "vertices": float(per.vertex_count),
                "bytes": float(guidance_bytes(per, pose)),
                "corner_hausdorff_m": _finite(h_px * last.gsd_m) if h_px is not None else None,
                "corner_hausdorff_gsd": _finite(h_px),
                "corners": float(len(corners)),
            }
        )
    return {"gsd_m": float(last.gsd_m), "sweep": rows}
