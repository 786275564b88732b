"""Benchmark of the proving ground: world construction, world step, frame-pair rendering, memory.

``python -m bench.sim_bench [--json] [--frames N] [--scenario NAME ...] [--baseline-tree DIR]``

On one OpenCV thread (``cv2.setNumThreads(1)``) it measures, per scenario:

- world construction with the disk cache disabled (landscape + fire solve) and from the cache;
- one world step: the whole-domain fire state at ``t`` (``World.fire_state``) for ``t`` advancing
  by 1 s;
- one thermal + RGB frame pair (``SensorRig.render``) at 9 Hz along the fire edge, median and
  p95, with the thermal-only and RGB-only parts, against a baseline measured in the same run
  (one bare ``cv2.warpPerspective`` of the four-channel ground raster into 1280x720, a full-
  resolution warp of the colour: it shows how loaded the run was);
- with ``--baseline-tree DIR`` (another checkout, e.g. a ``git worktree`` of an older commit),
  the same frame pairs rendered by that checkout's ``sim``, frame by frame alternately with
  this one's in the same process, and the ratio of the medians: old against new code under
  the same load;
- resident memory of the process after building the world and the rig.

On a shared machine the wall-clock figures include time spent waiting for a core; the frame
pair is also given in process CPU time, and the bare-warp baseline shows how loaded the run was.

Figures, never assertions.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time

from bench._cli import description

__all__ = ["build_parser", "main"]


def _stats_ms(samples: list[float]) -> dict[str, float]:
    import numpy as np

    a = np.asarray(samples) * 1e3
    return {
        "median_ms": round(float(np.median(a)), 3),
        "p95_ms": round(float(np.percentile(a, 95)), 3),
    }


def _load_baseline_sim(tree: str):
    """The ``sim`` package of another checkout ``tree``, imported as ``sim_baseline``."""
    import importlib.util

    init = os.path.join(os.path.abspath(tree), "sim", "__init__.py")
    if not os.path.exists(init):
        raise SystemExit(f"--baseline-tree: no sim package in {tree!r}")
    spec = importlib.util.spec_from_file_location(
        "sim_baseline", init, submodule_search_locations=[os.path.dirname(init)]
    )
    mod = importlib.util.module_from_spec(spec)
    sys.modules["sim_baseline"] = mod
    spec.loader.exec_module(mod)
    return mod


def _bench_scenario(name: str, n_frames: int, baseline=None) -> dict:
    import cv2
    import numpy as np
    import psutil

    import sim
    from pipeline.camera import CameraPose, homography_world_to_pixel
    from sim.sensors import THERMAL_ARRIVAL_REDUCTION

    proc = psutil.Process()
    scn = sim.scenario(name)
    rss0 = proc.memory_info().rss
    t0 = time.perf_counter()
    world = sim.World(scn, seed=0, cache=False)
    build_s = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as tmp:
        old = os.environ.get("EMBERLINE_CACHE")
        os.environ["EMBERLINE_CACHE"] = tmp
        try:
            sim.World(scn, seed=0)  # writes the cache
            t0 = time.perf_counter()
            sim.World(scn, seed=0)
            cached_s = time.perf_counter() - t0
        finally:
            if old is None:
                del os.environ["EMBERLINE_CACHE"]
            else:
                os.environ["EMBERLINE_CACHE"] = old
    t0 = time.perf_counter()
    rig = sim.SensorRig(world, seed=0)
    rig_s = time.perf_counter() - t0
    rss = proc.memory_info().rss

    steps = []
    for k in range(30):
        t = time.perf_counter()
        world.fire_state(float(k))
        steps.append(time.perf_counter() - t)

    x0, y0 = scn.team_start_xy_m
    th = scn.wind_dir_rad
    poses = [
        CameraPose(
            x0 + 5.0 * (i / 9) * math.cos(th),
            y0 + 5.0 * (i / 9) * math.sin(th),
            scn.leader_alt_m,
            th,
        )
        for i in range(n_frames)
    ]
    old_rig = None
    if baseline is not None:
        old_rig = baseline.SensorRig(baseline.World(baseline.scenario(name), seed=0), seed=0)
    for i in range(3):  # warm-up
        rig.render(poses[i], i / 9)
        if old_rig is not None:
            old_rig.render(poses[i], i / 9)
    pair, pair_cpu, thermal, rgb, base, old, old_cpu = [], [], [], [], [], [], []
    h_app = world.landscape.appearance_grid.pixel_to_world_affine()
    for i, pose in enumerate(poses):
        t_s = i / 9.0
        if old_rig is not None and i % 2:  # alternate which of the two renders first
            t, c = time.perf_counter(), time.process_time()
            old_rig.render(pose, t_s)
            old.append(time.perf_counter() - t)
            old_cpu.append(time.process_time() - c)
        t, c = time.perf_counter(), time.process_time()
        rig.render(pose, t_s)
        pair.append(time.perf_counter() - t)
        pair_cpu.append(time.process_time() - c)
        if old_rig is not None and not i % 2:
            t, c = time.perf_counter(), time.process_time()
            old_rig.render(pose, t_s)
            old.append(time.perf_counter() - t)
            old_cpu.append(time.process_time() - c)
        h_th = homography_world_to_pixel(rig.thermal, pose)
        h_rgb = homography_world_to_pixel(rig.rgb, pose)
        t = time.perf_counter()
        arr = rig._warp_arrival(h_th, rig.thermal, THERMAL_ARRIVAL_REDUCTION)
        rig._render_thermal(h_th, arr, pose, t_s, i)
        thermal.append(time.perf_counter() - t)
        t = time.perf_counter()
        rig._render_rgb(h_rgb, pose, t_s, i)
        rgb.append(time.perf_counter() - t)
        t = time.perf_counter()
        cv2.warpPerspective(
            world.landscape.bgra, h_rgb @ h_app, (1280, 720), flags=cv2.INTER_LINEAR
        )
        base.append(time.perf_counter() - t)
    extra = {}
    if old_rig is not None:
        extra = {
            "baseline_tree_frame_pair": _stats_ms(old),
            "baseline_tree_frame_pair_cpu": _stats_ms(old_cpu),
            "new_over_baseline_tree": round(float(np.median(pair) / np.median(old)), 3),
            "new_over_baseline_tree_cpu": round(float(np.median(pair_cpu) / np.median(old_cpu)), 3),
        }
    return {
        "scenario": name,
        "world_build_s": round(build_s, 3),
        "world_build_cached_s": round(cached_s, 4),
        "rig_build_s": round(rig_s, 3),
        "world_step": _stats_ms(steps),
        "frame_pair": _stats_ms(pair),
        "frame_pair_cpu": _stats_ms(pair_cpu),
        "thermal_only": _stats_ms(thermal),
        "rgb_only": _stats_ms(rgb),
        "baseline_bare_rgb_warp": _stats_ms(base),
        "rss_mb": round(rss / 2**20, 1),
        "world_and_rig_mb": round((rss - rss0) / 2**20, 1),
        "domain_m": scn.domain_m,
        "cell_m": scn.cell_m,
        "frames": n_frames,
        "burned_area_t0_m2": round(world.burned_area_m2(0.0)),
        "head_ros_mps": round(scn.head_ros_mps, 3),
        **extra,
    }


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m bench.sim_bench", description=description(__doc__)
    )
    parser.add_argument(
        "--json", action="store_true", help="print one JSON object instead of a table"
    )
    parser.add_argument(
        "--frames", type=int, default=60, help="frame pairs rendered per scenario (default 60)"
    )
    parser.add_argument(
        "--scenario",
        action="append",
        default=None,
        help="scenario to measure (repeatable; default: calm, smoke, spot-fires)",
    )
    parser.add_argument(
        "--baseline-tree",
        default=None,
        metavar="DIR",
        help="another checkout whose sim renders the same frames alternately (old against new)",
    )
    return parser


#: The table's columns: (result key, header). Wall time unless the header says CPU.
COLUMNS = (
    ("world_step", "world step"),
    ("frame_pair", "pair wall"),
    ("frame_pair_cpu", "pair CPU"),
    ("thermal_only", "thermal"),
    ("rgb_only", "RGB"),
    ("baseline_bare_rgb_warp", "bare warp"),
)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args, _unknown = parser.parse_known_args(argv)
    import cv2

    cv2.setNumThreads(1)
    names = args.scenario or ["calm", "smoke", "spot-fires"]
    baseline = _load_baseline_sim(args.baseline_tree) if args.baseline_tree else None
    results = [_bench_scenario(n, max(5, args.frames), baseline) for n in names]
    load = [round(v, 2) for v in os.getloadavg()]
    if args.json:
        doc = {"bench": "sim", "opencv_threads": 1, "load_average": load, "results": results}
        print(json.dumps(doc, indent=1))
        return 0
    print(
        "sim bench (one OpenCV thread; median / p95 ms, wall time except 'pair CPU' (process\n"
        "CPU time of the frame pair); 'bare warp' = the baseline, one bare RGB warp, same run)"
    )
    print(
        f"{'scenario':12s} {'build s':>8s} {'cached s':>8s} "
        + " ".join(f"{label:>15s}" for _key, label in COLUMNS)
        + "      MB"
    )
    for r in results:
        cells = " ".join(
            f"{r[key]['median_ms']:7.2f}/{r[key]['p95_ms']:7.2f}" for key, _label in COLUMNS
        )
        print(
            f"{r['scenario']:12s} {r['world_build_s']:8.2f} {r['world_build_cached_s']:8.3f} "
            f"{cells} {r['world_and_rig_mb']:7.0f}"
        )
    if baseline is not None:
        print(
            f"\nbaseline tree {args.baseline_tree} (its sim, the same frames, alternately with "
            "this one's)\n"
            f"{'scenario':12s} {'old pair wall':>15s} {'new pair wall':>15s} {'new/old':>8s} "
            f"{'old pair CPU':>15s} {'new pair CPU':>15s} {'new/old':>8s}"
        )
        for r in results:
            o, n = r["baseline_tree_frame_pair"], r["frame_pair"]
            oc, nc = r["baseline_tree_frame_pair_cpu"], r["frame_pair_cpu"]
            print(
                f"{r['scenario']:12s} {o['median_ms']:7.2f}/{o['p95_ms']:7.2f} "
                f"{n['median_ms']:7.2f}/{n['p95_ms']:7.2f} {r['new_over_baseline_tree']:8.3f} "
                f"{oc['median_ms']:7.2f}/{oc['p95_ms']:7.2f} "
                f"{nc['median_ms']:7.2f}/{nc['p95_ms']:7.2f} {r['new_over_baseline_tree_cpu']:8.3f}"
            )
    print(f"load average (1, 5, 15 min) at the end: {load}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
