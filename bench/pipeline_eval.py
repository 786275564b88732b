"""Perception evaluation shared by the pipeline benchmark and the tuning script.

Frames come from the sim, in two kinds of sequence:

* ``hover_sequence`` — the leader hovering at a scenario's team start, looking along the wind
  (the view the defaults were first written on);
* ``view_sequence`` — a view drawn per seed: altitude 80–220 m, a point of the fire's
  perimeter anywhere round it, offset across the front so that the perimeter crosses the image
  at any place, any heading, a slow drift along the front (the pose goes to the pipeline).

Seeds are split once: parameters are chosen on :data:`TUNING_SEEDS` (``bench.pipeline_tune``)
and figures are reported on :data:`REPORT_SEEDS`; the two sets share no seed, and no world.

Scoring, per frame after the warm-up: IoU, boundary F1 at 1 GSD (one thermal pixel),
95th-percentile Hausdorff distance (GSD), the signed boundary offset (mean over the predicted
boundary of the truth's sub-pixel signed distance, + outwards, thermal px, the image border
left out), the confidence, and process CPU time.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass, field

import numpy as np

from bench._cli import description

__all__ = [
    "FRAME_HZ",
    "REPORT_SEEDS",
    "TUNING_SEEDS",
    "Sequence",
    "boundary_offset_px",
    "hover_sequence",
    "run_mode",
    "spearman",
    "summarise",
    "view_sequence",
]

FRAME_HZ = 9.0
#: Seeds parameters may be chosen on, and the disjoint seeds figures are reported on.
TUNING_SEEDS: tuple[int, ...] = tuple(range(1, 13))
REPORT_SEEDS: tuple[int, ...] = tuple(range(1001, 1025))
#: Frames at the start of a sequence that only warm the cross-frame state (not scored).
WARM_FRAMES = 2


@dataclass
class Sequence:
    """Frames of one view and the truth's sub-pixel signed distance per frame."""

    label: str
    seed: int
    frames: list = field(default_factory=list)
    truth_sd: list = field(default_factory=list)


def _truth_sd(world, frame) -> np.ndarray:
    """Signed distance to the truth boundary (+ outside, thermal px), from the arrival level set."""
    import cv2

    arrival = world.arrival_in_camera(frame.thermal_intrinsics, frame.pose).astype(np.float32)
    gx = cv2.Sobel(arrival, cv2.CV_32F, 1, 0, ksize=3) / 8.0
    gy = cv2.Sobel(arrival, cv2.CV_32F, 0, 1, ksize=3) / 8.0
    return (arrival - np.float32(frame.t_s)) / np.maximum(np.hypot(gx, gy), 1e-6)


def hover_sequence(name: str, seed: int, n_frames: int, *, t0_s: float = 0.0) -> Sequence:
    """A hovering leader at the scenario's team start, looking along the wind."""
    import sim
    from pipeline.camera import CameraPose

    scn = sim.scenario(name, seed=seed)
    world = sim.World(scn, seed=seed)
    rig = sim.SensorRig(world, seed=seed)
    x, y = scn.team_start_xy_m
    pose = CameraPose(x, y, scn.leader_alt_m, yaw_rad=scn.wind_dir_rad)
    seq = Sequence(f"{name} seed {seed}", seed)
    for k in range(n_frames):
        f = rig.render(pose, t_s=t0_s + k / FRAME_HZ)
        seq.frames.append(f)
        seq.truth_sd.append(_truth_sd(world, f))
    return seq


def _view_poses(scn, world, seed: int, n_frames: int, t0_s: float):
    """Poses of a drawn view: a point of the perimeter, an offset across it, heading, drift."""
    from pipeline.camera import BOSON_640, CameraPose, footprint_m

    rng = np.random.default_rng([seed, 0x51E7])
    polys = world.truth_polygons_m(t0_s)
    ring = polys[0]
    i = int(rng.integers(len(ring)))
    p = ring[i]
    tangent = ring[(i + 1) % len(ring)] - ring[i - 1]
    tangent /= max(float(np.hypot(*tangent)), 1e-9)
    outward = np.array([tangent[1], -tangent[0]])
    centroid = ring.mean(axis=0)
    if float(np.dot(outward, p - centroid)) < 0:
        outward = -outward
    alt = float(rng.uniform(80.0, 220.0))
    half = 0.5 * float(np.ptp(footprint_m(BOSON_640, CameraPose(0.0, 0.0, alt))[:, 1]))
    centre = p + outward * rng.uniform(-0.35, 0.35) * half
    yaw = float(rng.uniform(0.0, 2.0 * math.pi))
    drift = tangent * rng.uniform(0.0, 3.0)  # m/s along the front
    return [
        CameraPose(
            float(centre[0] + drift[0] * k / FRAME_HZ),
            float(centre[1] + drift[1] * k / FRAME_HZ),
            alt,
            yaw_rad=yaw,
        )
        for k in range(n_frames)
    ]


def view_sequence(
    name: str, seed: int, n_frames: int, *, t0_s: float = 0.0, scenario=None
) -> Sequence:
    """A view drawn per seed of scenario ``name`` (or of the given ``scenario``)."""
    import sim

    scn = scenario if scenario is not None else sim.scenario(name, seed=seed)
    world = sim.World(scn, seed=seed)
    rig = sim.SensorRig(world, seed=seed)
    seq = Sequence(f"{scn.name} seed {seed}", seed)
    for k, pose in enumerate(_view_poses(scn, world, seed, n_frames, t0_s)):
        f = rig.render(pose, t_s=t0_s + k / FRAME_HZ)
        seq.frames.append(f)
        seq.truth_sd.append(_truth_sd(world, f))
    return seq


def boundary_offset_px(polylines_px, truth_sd: np.ndarray, *, step_px: float = 1.0) -> float:
    """Mean signed offset of a predicted boundary from the truth (+ outwards), thermal px.

    The truth's signed distance is sampled along the predicted polygons every ``step_px``;
    stretches within a pixel of the image border (the border is no perimeter) are left out.
    NaN when nothing is left.
    """
    import cv2

    h, w = truth_sd.shape
    vals = []
    for poly in polylines_px:
        p = np.asarray(poly, dtype=np.float64)
        if len(p) < 3:
            continue
        q = np.roll(p, -1, axis=0)
        seg = np.hypot(*(q - p).T)
        n = np.maximum(1, np.ceil(seg / step_px).astype(int))
        t = np.concatenate([np.arange(k) / k for k in n])
        idx = np.repeat(np.arange(len(p)), n)
        pts = p[idx] + t[:, None] * (q[idx] - p[idx])
        inner = (pts[:, 0] > 1) & (pts[:, 0] < w - 2) & (pts[:, 1] > 1) & (pts[:, 1] < h - 2)
        pts = pts[inner].astype(np.float32)
        if len(pts):
            vals.append(
                cv2.remap(truth_sd, pts[None, :, 0], pts[None, :, 1], cv2.INTER_LINEAR).ravel()
            )
    if not vals:
        return float("nan")
    v = np.concatenate(vals)
    v = v[np.isfinite(v) & (np.abs(v) < 50)]  # far from any truth edge: not an offset
    return float(v.mean()) if len(v) else float("nan")


def run_mode(mode: str, seq: Sequence, config=None, *, warm: int = WARM_FRAMES) -> list[dict]:
    """One mode over a sequence (frames in order, one pipeline): per scored frame, its figures."""
    from pipeline import Pipeline, metrics

    pipe = Pipeline(config, mode=mode)
    out = []
    for k, (f, sd) in enumerate(zip(seq.frames, seq.truth_sd, strict=True)):
        c0 = time.process_time()
        per = pipe.process_frame(f)
        cpu_ms = (time.process_time() - c0) * 1e3
        if k < warm:
            continue
        truth = f.truth_thermal
        mask = metrics.fill_polylines(per.polylines_px, per.closed, truth.shape)
        f1, h95 = metrics.boundary_scores(mask, truth, 1.0)
        out.append(
            {
                "iou": metrics.iou(mask, truth),
                "f1_1gsd": f1,
                "h95_gsd": min(h95, 1e3),
                "offset_px": boundary_offset_px(per.polylines_px, sd),
                "confidence": per.confidence,
                "cpu_ms": cpu_ms,
                "repeated": per.repeated,
                "stage_ms": dict(per.stage_ms),
                "vertices": per.vertex_count,
                "diagnostics": dict(per.diagnostics),
                "_perimeter": per,
            }
        )
    return out


def summarise(rows: list[dict]) -> dict:
    """Means (and the IoU's minimum, the CPU time's median and p95) over scored frames. A frame
    the camera repeated (FFC) is scored on the perimeter the pipeline held, but its near-zero
    CPU time is left out of the latency figures."""

    def arr(key):
        return np.array([r[key] for r in rows], dtype=float)

    if not rows:
        return {}
    iou = arr("iou")
    off = arr("offset_px")
    observed = [r for r in rows if not r.get("repeated")] or rows
    cpu = np.array([r["cpu_ms"] for r in observed], dtype=float)
    stages: dict[str, list[float]] = {}
    for r in observed:
        for k, v in r["stage_ms"].items():
            stages.setdefault(k, []).append(v)
    return {
        "frames": len(rows),
        "frames_repeated": len(rows) - len([r for r in rows if not r.get("repeated")]),
        "iou": float(iou.mean()),
        "iou_min": float(iou.min()),
        "f1_1gsd": float(arr("f1_1gsd").mean()),
        "h95_gsd": float(arr("h95_gsd").mean()),
        "offset_px": float(np.nanmean(off)) if np.isfinite(off).any() else float("nan"),
        "abs_offset_px": float(np.nanmean(np.abs(off))) if np.isfinite(off).any() else float("nan"),
        "confidence": float(arr("confidence").mean()),
        "vertices": float(arr("vertices").mean()),
        "cpu_p50_ms": float(np.median(cpu)),
        "cpu_p95_ms": float(np.percentile(cpu, 95)),
        "stage_p50_ms": {k: float(np.median(v)) for k, v in stages.items() if k != "total"},
    }


def spearman(a, b) -> float:
    """Spearman rank correlation of two equal-length samples (average ranks for ties)."""
    x = np.asarray(a, dtype=float)
    y = np.asarray(b, dtype=float)
    if len(x) != len(y):
        raise ValueError("spearman: samples differ in length")
    if len(x) < 3:
        return float("nan")

    def ranks(v):
        order = np.argsort(v, kind="mergesort")
        r = np.empty(len(v))
        r[order] = np.arange(len(v), dtype=float)
        # average the ranks of ties
        _, inv, counts = np.unique(v, return_inverse=True, return_counts=True)
        sums = np.bincount(inv, weights=r)
        return (sums / counts)[inv]

    rx, ry = ranks(x), ranks(y)
    rx -= rx.mean()
    ry -= ry.mean()
    denom = math.sqrt(float(np.dot(rx, rx)) * float(np.dot(ry, ry)))
    return float(np.dot(rx, ry) / denom) if denom > 0 else float("nan")


def build_parser() -> argparse.ArgumentParser:
    return argparse.ArgumentParser(
        prog="python -m bench.pipeline_eval",
        description=description(__doc__),
        epilog="A library: it runs nothing by itself. Run bench.pipeline_bench (the figures, on "
        "the report seeds) or bench.pipeline_tune (parameter choice, on the tuning seeds).",
    )


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    parser.parse_args(argv)
    parser.print_help()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
