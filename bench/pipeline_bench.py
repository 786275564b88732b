"""Perception benchmark: latency and quality of every pipeline mode on the sim scenarios.

One core (``cv2.setNumThreads(1)``), 640×512 thermal + 1280×720 RGB. For each scenario a
hovering leader at the team start position watches the front for ``--frames`` frames at 9 Hz;
every mode processes the same frames in order (so the cross-frame state is exercised), and is
scored against the sim's truth mask: IoU, boundary F1 at 1 and 2 GSD, 95th-percentile
Hausdorff distance, jitter (GSD) and vertex count. Latency is the wall time of
``Pipeline.process`` (p50/p95), with the per-stage breakdown from ``Perimeter.stage_ms``.
The baseline for latency is ``canny-contours`` measured in the same run.

Writes ``OUT/pipeline_bench.md`` (the table), ``OUT/pipeline_bench.json`` and one overlay PNG
per scenario (truth green, fusion cyan, thermal-only red on the thermal frame).

    .venv/bin/python -m bench.pipeline_bench [--json] [--frames 30] [--out runs/bench/pipeline]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

DEFAULT_SCENARIOS = ("calm", "wind-driven", "smoke", "saturation", "texture", "spot-fires")
FRAME_HZ = 9.0


def _render_sequence(name: str, seed: int, n_frames: int, t0_s: float):
    """Frames of a hovering leader, and the truth's sub-pixel signed distance per frame."""
    import cv2
    import numpy as np

    import sim
    from pipeline.camera import CameraPose

    scn = sim.scenario(name)
    world = sim.World(scn, seed=seed)
    rig = sim.SensorRig(world, seed=seed)
    x, y = scn.team_start_xy_m
    pose = CameraPose(x, y, scn.leader_alt_m, yaw_rad=scn.wind_dir_rad)
    frames = [rig.render(pose, t_s=t0_s + k / FRAME_HZ) for k in range(n_frames)]
    # truth boundary = level set arrival == t: first-order signed distance (arrival − t)/|∇arrival|
    arrival = world.arrival_in_camera(frames[0].thermal_intrinsics, pose).astype(np.float32)
    gx = cv2.Sobel(arrival, cv2.CV_32F, 1, 0, ksize=3) / 8.0
    gy = cv2.Sobel(arrival, cv2.CV_32F, 0, 1, ksize=3) / 8.0
    grad = np.maximum(np.hypot(gx, gy), 1e-6)
    truth_sd = [(arrival - np.float32(f.t_s)) / grad for f in frames]
    return frames, truth_sd


def _jitter_points(truth_mask):
    """Truth boundary pixels away from the image border (every third), for the jitter."""
    from pipeline import metrics

    h, w = truth_mask.shape
    tb = metrics.boundary_pixels(truth_mask)
    keep = (tb[:, 0] >= 3) & (tb[:, 0] <= w - 4) & (tb[:, 1] >= 3) & (tb[:, 1] <= h - 4)
    return tb[keep][::3]


def _percentile(values, q):
    import numpy as np

    return float(np.percentile(np.asarray(values, dtype=float), q)) if values else float("nan")


def _run_mode(mode, frames, truth_sd=None, config=None):
    import numpy as np

    from pipeline import Pipeline, metrics

    pipe = Pipeline(config, mode=mode)
    latencies, cpu, stages, outputs = [], [], {}, []
    for f in frames:
        c0 = time.process_time()
        t0 = time.perf_counter()
        per = pipe.process(
            f.thermal_counts,
            f.rgb,
            gsd_m=f.gsd_m,
            thermal_to_rgb=f.thermal_to_rgb,
            t_s=f.t_s,
            counts_to_kelvin=f.counts_to_kelvin,
            thermal_intrinsics=f.thermal_intrinsics,
            pose=f.pose,
        )
        latencies.append((time.perf_counter() - t0) * 1e3)
        cpu.append((time.process_time() - c0) * 1e3)
        for k, v in per.stage_ms.items():
            stages.setdefault(k, []).append(v)
        outputs.append(per)
    shape = frames[0].truth_thermal.shape
    masks = [metrics.fill_polylines(p.polylines_px, p.closed, shape) for p in outputs]
    truths = [f.truth_thermal for f in frames]
    ious = [metrics.iou(m, t) for m, t in zip(masks, truths, strict=True)]
    f1_1 = [metrics.boundary_f1(m, t, 1.0) for m, t in zip(masks, truths, strict=True)]
    f1_2 = [metrics.boundary_f1(m, t, 2.0) for m, t in zip(masks, truths, strict=True)]
    h95 = [metrics.hausdorff95_px(m, t) for m, t in zip(masks, truths, strict=True)]
    # the first frames warm caches and the EMA state: latency is measured after them
    warm = min(3, len(latencies) - 1)
    if truth_sd is not None:
        points = _jitter_points(truths[len(truths) // 2])
        jitter = metrics.jitter_subpixel_gsd([p.polylines_px for p in outputs], truth_sd, points)
    else:
        jitter = metrics.jitter_gsd(masks, truths)
    return {
        "p50_ms": _percentile(latencies[warm:], 50),
        "p95_ms": _percentile(latencies[warm:], 95),
        "cpu_p50_ms": _percentile(cpu[warm:], 50),
        "cpu_p95_ms": _percentile(cpu[warm:], 95),
        "stage_p50_ms": {k: _percentile(v[warm:], 50) for k, v in stages.items() if k != "total"},
        "iou": float(np.mean(ious)),
        "iou_min": float(np.min(ious)),
        "f1_1gsd": float(np.mean(f1_1)),
        "f1_2gsd": float(np.mean(f1_2)),
        "hausdorff95_gsd": float(np.mean(h95)),
        "jitter_gsd": jitter,
        "vertices": float(np.mean([p.vertex_count for p in outputs])),
        "confidence": float(np.mean([p.confidence for p in outputs])),
        "_last": outputs[-1],
    }


_COLOURS = {"truth": (0, 255, 0), "thermal-only": (60, 60, 255), "fusion": (255, 255, 0)}


def _draw(img, truth, polylines_by_mode, origin, scale):
    """Outline the truth mask and each mode's polylines on ``img``, a ``scale``x view whose top
    left is the thermal pixel ``origin``."""
    import cv2
    import numpy as np

    def to_px(xy):  # thermal px -> image px, 4 fractional bits
        return np.round(((xy - origin) + 0.5) * scale * 16 - 8).astype(np.int32).reshape(-1, 1, 2)

    contours, _ = cv2.findContours(truth.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    for c in contours:
        cv2.polylines(img, [to_px(c.reshape(-1, 2).astype(np.float64))], True, _COLOURS["truth"],
                      1, cv2.LINE_AA, 4)  # fmt: skip
    for mode, polylines in polylines_by_mode.items():
        for p in polylines:
            cv2.polylines(img, [to_px(p)], True, _COLOURS[mode], 1, cv2.LINE_AA, 4)


def _overlay(frame, results, path):
    """Thermal frame with truth/fusion/thermal-only outlines, and a 4x zoom where they differ."""
    import cv2
    import numpy as np

    from pipeline import metrics

    counts = frame.thermal_counts
    lo, hi = np.percentile(counts, [1, 99.5])
    grey = np.clip((counts.astype(np.float32) - lo) / max(hi - lo, 1) * 255, 0, 255)
    base = (cv2.applyColorMap(grey.astype(np.uint8), cv2.COLORMAP_INFERNO) * 0.6).astype(np.uint8)
    h, w = counts.shape
    truth = frame.truth_thermal
    polys = {
        m: results[m]["_last"].polylines_px for m in ("thermal-only", "fusion") if m in results
    }
    full = base.copy()
    _draw(full, truth, polys, np.zeros(2), 1)
    # zoom where thermal-only is farthest from the truth boundary (away from the image border)
    tb = metrics.boundary_pixels(truth)
    tb = tb[(tb[:, 0] > 40) & (tb[:, 0] < w - 40) & (tb[:, 1] > 40) & (tb[:, 1] < h - 40)]
    panel = np.zeros((h, 256, 3), np.uint8)
    if len(tb):
        pick = len(tb) // 2
        if "thermal-only" in results:
            per = results["thermal-only"]["_last"]
            d = metrics._distance_to(metrics.fill_polylines(per.polylines_px, per.closed, (h, w)))
            pick = int(np.argmax(d[tb[:, 1].astype(int), tb[:, 0].astype(int)]))
        x0, y0 = int(tb[pick, 0]) - 32, int(tb[pick, 1]) - 32
        zoom = cv2.resize(base[y0 : y0 + 64, x0 : x0 + 64], (256, 256),
                          interpolation=cv2.INTER_NEAREST)  # fmt: skip
        _draw(zoom, truth, polys, np.array([x0, y0], float), 4)
        panel[:256] = zoom
        cv2.rectangle(full, (x0, y0), (x0 + 64, y0 + 64), (255, 255, 255), 1)
        cv2.putText(panel, "4x zoom of the white box", (6, 276), cv2.FONT_HERSHEY_SIMPLEX, 0.45,
                    (255, 255, 255), 1)  # fmt: skip
    for i, label in enumerate(("truth", "fusion", "thermal-only")):
        cv2.putText(
            full, label, (8, 18 + 18 * i), cv2.FONT_HERSHEY_SIMPLEX, 0.5, _COLOURS[label], 1
        )
    cv2.imwrite(path, np.hstack([full, panel]))


def _precompute_check(frames):
    """Edge stage with and without the direction table; band crop against the full frame."""
    import numpy as np

    from pipeline import PipelineConfig, edges, sense

    with_table = _run_mode("fusion", frames, config=PipelineConfig(use_direction_table=True))
    without = _run_mode("fusion", frames, config=PipelineConfig(use_direction_table=False))
    lum = sense.luminance(frames[-1].rgb).astype(np.float32)
    times = []
    for _ in range(5):
        t0 = time.perf_counter()
        edges.edge_map(lum, low=20.0, high=50.0)
        times.append((time.perf_counter() - t0) * 1e3)
    return {
        "edges_band_table_p50_ms": with_table["stage_p50_ms"].get("edges", float("nan")),
        "edges_band_arctan2_p50_ms": without["stage_p50_ms"].get("edges", float("nan")),
        "edges_full_frame_p50_ms": _percentile(times, 50),
    }


def _goals(res):
    def get(scn, mode, key):
        return res.get(scn, {}).get(mode, {}).get(key, float("nan"))

    goals = []
    for scn in res:
        for clock, key in (("wall", ""), ("CPU", "cpu_")):
            p50, p95 = get(scn, "fusion", key + "p50_ms"), get(scn, "fusion", key + "p95_ms")
            canny = get(scn, "canny-contours", key + "p50_ms")
            goals.append((f"{scn}: fusion p50 <= 3 ms ({clock})", p50 <= 3.0, f"{p50:.2f} ms"))
            goals.append((f"{scn}: fusion p95 <= 5 ms ({clock})", p95 <= 5.0, f"{p95:.2f} ms"))
            goals.append(
                (f"{scn}: fusion no slower than canny-contours ({clock})", p50 <= canny,
                 f"{p50:.2f} vs {canny:.2f} ms")
            )  # fmt: skip
    for scn, floor in (("calm", 0.95), ("wind-driven", 0.95), ("smoke", 0.90), ("texture", 0.95)):
        if scn in res:
            v = get(scn, "fusion", "iou")
            goals.append((f"{scn}: fusion IoU >= {floor}", v >= floor, f"{v:.4f}"))
    if "texture" in res:
        r, c = get("texture", "rgb-only", "iou"), get("texture", "canny-contours", "iou")
        goals.append(
            ("texture: rgb-only and canny-contours fall apart (IoU < 0.8)", r < 0.8 and c < 0.8,
             f"rgb-only {r:.3f}, canny {c:.3f}")
        )  # fmt: skip
    if "calm" in res:
        a, b = get("calm", "fusion", "f1_1gsd"), get("calm", "thermal-only", "f1_1gsd")
        goals.append(("calm: fusion F1@1GSD > thermal-only", a > b, f"{a:.3f} vs {b:.3f}"))
    for scn in res:
        a, b = get(scn, "fusion", "jitter_gsd"), get(scn, "canny-contours", "jitter_gsd")
        goals.append(
            (f"{scn}: fusion jitter <= 0.5x canny-contours", a <= 0.5 * b, f"{a:.3f} vs {b:.3f}")
        )
    return goals


def _markdown(res, pre, goals, args):
    lines = [
        "# Pipeline benchmark",
        "",
        f"One core, 640x512 thermal + 1280x720 RGB, {args.frames} frames at 9 Hz per scenario "
        f"(hovering leader, seed {args.seed}, t0 {args.t0:g} s). Latency after 3 warm-up frames; "
        "wall time and process CPU time per frame (CPU time leaves out waiting for a core). "
        f"Machine load average (1 min) at start/end: {args.load_start:.1f} / {args.load_end:.1f} "
        f"on {os.cpu_count()} cores.",
        "",
        "| scenario | mode | p50 ms | p95 ms | CPU p50 ms | CPU p95 ms | IoU | F1@1 | F1@2 | "
        "H95 GSD | jitter GSD | vertices | conf | stages p50 ms |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for scn, modes in res.items():
        for mode, r in modes.items():
            stages = ", ".join(f"{k} {v:.2f}" for k, v in r["stage_p50_ms"].items())
            lines.append(
                f"| {scn} | {mode} | {r['p50_ms']:.2f} | {r['p95_ms']:.2f} | "
                f"{r['cpu_p50_ms']:.2f} | {r['cpu_p95_ms']:.2f} | {r['iou']:.4f} | "
                f"{r['f1_1gsd']:.3f} | {r['f1_2gsd']:.3f} | {r['hausdorff95_gsd']:.2f} | "
                f"{r['jitter_gsd']:.3f} | {r['vertices']:.0f} | {r['confidence']:.2f} | {stages} |"
            )
    if pre:
        lines += ["", "Precomputation and cropping (fusion edge stage, p50):", ""]
        lines += [f"- {k}: {v:.3f}" for k, v in pre.items()]
    lines += ["", "Goals:", ""]
    lines += [f"- [{'x' if ok else ' '}] {name}: {value}" for name, ok, value in goals]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="pipeline_bench", description=__doc__.split("\n")[0])
    parser.add_argument("--json", action="store_true", help="print the results as JSON")
    parser.add_argument("--frames", type=int, default=30, help="frames per scenario (default 30)")
    parser.add_argument("--seed", type=int, default=1, help="world and sensor seed (default 1)")
    parser.add_argument("--t0", type=float, default=0.0, help="mission time of frame 0, s")
    parser.add_argument(
        "--scenarios", default=",".join(DEFAULT_SCENARIOS), help="comma-separated scenarios"
    )
    parser.add_argument(
        "--modes", default="", help="comma-separated modes (default: all of pipeline.MODES)"
    )
    parser.add_argument(
        "--out", default=os.path.join("runs", "bench", "pipeline"), help="output directory"
    )
    args, _unknown = parser.parse_known_args(argv)
    import cv2

    from pipeline import MODES

    cv2.setNumThreads(1)
    args.load_start = os.getloadavg()[0]
    modes = [m for m in args.modes.split(",") if m] or list(MODES)
    os.makedirs(args.out, exist_ok=True)
    res: dict[str, dict[str, dict]] = {}
    pre = {}
    for scn in [s for s in args.scenarios.split(",") if s]:
        frames, truth_sd = _render_sequence(scn, args.seed, max(args.frames, 4), args.t0)
        res[scn] = {mode: _run_mode(mode, frames, truth_sd) for mode in modes}
        _overlay(frames[-1], res[scn], os.path.join(args.out, f"{scn}.png"))
        if scn == "calm" and "fusion" in modes:
            pre = _precompute_check(frames)
    args.load_end = os.getloadavg()[0]
    goals = _goals(res)
    md = _markdown(res, pre, goals, args)
    with open(os.path.join(args.out, "pipeline_bench.md"), "w", encoding="utf-8") as fh:
        fh.write(md)
    public = {
        scn: {m: {k: v for k, v in r.items() if not k.startswith("_")} for m, r in modes_.items()}
        for scn, modes_ in res.items()
    }
    doc = {
        "results": public,
        "precompute": pre,
        "goals": [{"goal": n, "met": bool(ok), "value": v} for n, ok, v in goals],
        "frames": args.frames,
        "seed": args.seed,
        "load_average_start_end": [args.load_start, args.load_end],
        "cpu_count": os.cpu_count(),
    }
    with open(os.path.join(args.out, "pipeline_bench.json"), "w", encoding="utf-8") as fh:
        json.dump(doc, fh, indent=1)
    if args.json:
        print(json.dumps(doc, indent=1))
    else:
        print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
