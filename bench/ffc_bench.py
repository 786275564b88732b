"""A thermal camera's flat-field correction (FFC) freezes its image while the UAV flies on:
what the pipeline's hold is worth against processing the frozen image as a new frame.

For each report seed (never used to choose anything) a view is drawn as in
``bench.pipeline_eval`` and flown along the front at ``--speed`` m/s, 9 frames/s, with one
scheduled FFC freeze. Two pipelines see the same frames:

* **hold** (the pipeline as shipped): a repeated thermal frame returns the last observed
  frame's perimeter, with that frame's time and footprint;
* **re-posed** (the baseline, what the pipeline did before it detected repeats): the frozen
  image is processed as new and georeferenced with the current pose, so the old perimeter
  moves with the UAV. (The frozen frames are told apart by one count on one corner pixel,
  which changes nothing else.)

Each frame's perimeter is scored in world metres against the truth at the frame's time, inside
the footprint it was sent with (``swarm.perimeter_figures.iou_in_footprint``). Printed: IoU
median and p5 during the freeze for both, and outside it for reference; written:
``ffc_bench.json`` and ``ffc_bench.md`` under ``--out``.

    python -m bench.ffc_bench [--seeds 12] [--speed 10] [--freeze 1.5]
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from bench._cli import write_report
from bench.pipeline_eval import FRAME_HZ, REPORT_SEEDS, _view_poses

FREEZE_START_S = 1.0


def _frames(seed: int, speed_mps: float, freeze_s: float, n_frames: int):
    import sim
    from pipeline.camera import CameraPose

    scn = sim.scenario(
        "calm",
        seed=seed,
        ffc_interval_s=0.0,
        ffc_schedule=((FREEZE_START_S, FREEZE_START_S + freeze_s),),
    )
    world = sim.World(scn, seed=seed)
    rig = sim.SensorRig(world, seed=seed)
    poses = _view_poses(scn, world, seed, 2, 0.0)
    step = np.array([poses[1].x_m - poses[0].x_m, poses[1].y_m - poses[0].y_m])
    norm = float(np.hypot(*step))
    heading = step / norm if norm > 1e-9 else np.array([math.cos(poses[0].yaw_rad), 0.0])
    v = heading * speed_mps / FRAME_HZ
    p0 = poses[0]
    out = []
    for k in range(n_frames):
        pose = CameraPose(p0.x_m + v[0] * k, p0.y_m + v[1] * k, p0.alt_m, yaw_rad=p0.yaw_rad)
        out.append((pose, rig.render(pose, k / FRAME_HZ)))
    return world, out


def _score(world, frames, *, hold: bool) -> list[tuple[bool, float]]:
    """(frozen, IoU) per frame after the first two."""
    from pipeline import Pipeline
    from pipeline.camera import footprint_m
    from swarm.perimeter_figures import iou_in_footprint

    pipe = Pipeline()
    footprint = None
    rows = []
    for k, (pose, f) in enumerate(frames):
        counts = f.thermal_counts
        if f.thermal_frozen and not hold and k and frames[k - 1][1].thermal_frozen:
            counts = counts.copy()
            counts[0, 0] ^= 1  # not bit-for-bit the last frame: processed as new (the baseline)
        per = pipe.process(
            counts,
            f.rgb,
            gsd_m=f.gsd_m,
            thermal_to_rgb=f.thermal_to_rgb,
            t_s=f.t_s,
            counts_to_kelvin=f.counts_to_kelvin,
            thermal_intrinsics=f.thermal_intrinsics,
            pose=pose,
        )
        if not per.repeated:
            footprint = footprint_m(f.thermal_intrinsics, pose)
        if k < 2:
            continue
        iou = iou_in_footprint(world, per.polylines_m, per.closed, footprint, f.t_s)
        rows.append((bool(f.thermal_frozen), float("nan") if iou is None else iou))
    return rows


def _stats(values) -> dict:
    v = np.array([x for x in values if math.isfinite(x)])
    if not len(v):
        return {"n": 0}
    return {"n": len(v), "median": float(np.median(v)), "p5": float(np.percentile(v, 5))}


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m bench.ffc_bench",
        description="World-metre perimeter IoU through a thermal camera's FFC freeze: the "
        "pipeline's hold against processing the frozen image as a new frame.",
    )
    p.add_argument("--seeds", type=int, default=12, help="report seeds to fly (default: 12)")
    p.add_argument("--speed", type=float, default=10.0, help="ground speed, m/s (default: 10)")
    p.add_argument("--freeze", type=float, default=1.5, help="freeze length, s (default: 1.5)")
    p.add_argument("--out", default="runs/bench/ffc", help="output directory")
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    n_frames = round((FREEZE_START_S + args.freeze + 0.6) * FRAME_HZ)
    res = {"hold": {"frozen": [], "live": []}, "re-posed": {"frozen": [], "live": []}}
    seeds = REPORT_SEEDS[: args.seeds]
    for i, seed in enumerate(seeds):
        world, frames = _frames(seed, args.speed, args.freeze, n_frames)
        for name, hold in (("hold", True), ("re-posed", False)):
            for frozen, iou in _score(world, frames, hold=hold):
                res[name]["frozen" if frozen else "live"].append(iou)
        print(f"\r[{i + 1}/{len(seeds)}] seed {seed}", end="", file=sys.stderr, flush=True)
    print(file=sys.stderr)
    table = {name: {k: _stats(v) for k, v in r.items()} for name, r in res.items()}
    lines = [
        f"FFC freeze of {args.freeze:g} s at {args.speed:g} m/s, calm scenario, report seeds "
        f"{seeds[0]}-{seeds[-1]}: world-metre perimeter IoU",
        "",
        "| pipeline | frozen frames | IoU median | IoU p5 | live frames IoU median |",
        "|---|---|---|---|---|",
    ]
    for name, t in table.items():
        fz, lv = t["frozen"], t["live"]
        lines.append(
            f"| {name} | {fz['n']} | {fz.get('median', float('nan')):.3f} | "
            f"{fz.get('p5', float('nan')):.3f} | {lv.get('median', float('nan')):.3f} |"
        )
    write_report(args.out, "ffc_bench", "\n".join(lines), {"args": vars(args), "table": table})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
