"""Perception benchmark: quality and latency of every pipeline mode, on frames it was not tuned on.

One core (``cv2.setNumThreads(1)``), 640×512 thermal + 1280×720 RGB (other RGB sizes in the
randomised set). Four sections, every mode of a section on the same frames in order:

* ``presets`` — each named scenario from a hovering leader at its team start (report seed
  1001), ``--frames`` frames at 9 Hz: latency (process CPU time per frame, p50/p95, and the
  per-stage split) and quality. ``fusion (no registration)`` beside ``fusion`` prices the
  registration stage.
* ``randomised`` — the ``randomised`` preset (sensor, fire and appearance knobs drawn per
  seed) through a view drawn per seed, on the tuning seeds and, separately, on the report
  seeds (``bench.pipeline_eval``: parameters are chosen on the first with
  ``bench.pipeline_tune``, never on the second).
* ``robustness`` — one knob at a time (``sim.VARIATION_AXES``: halo width and strength,
  heated ground, registration error, smoke, NETD, PSF, ash, sun elevation, exposure) on the
  ``calm`` preset, through the drawn views of the first report seeds.
* the confidence check — over the randomised report frames, the rank correlation of fusion's
  per-frame ``confidence`` with the frame's IoU.

Quality is IoU, boundary F1 at 1 GSD, Hausdorff 95 (GSD) and the signed boundary offset (thermal
px, + outwards) against the sim's truth. Baselines beside fusion in every table: thermal-only,
plain Otsu on the 16-bit counts with the largest region's holes filled (``otsu-fill``),
canny-contours, snake and grabcut. Nothing is asserted; the goals of the perception issue are
printed as a checklist.

Writes ``OUT/pipeline_bench.md``, ``OUT/pipeline_bench.json``, ``OUT/robustness.png``,
``OUT/randomised.png``, ``OUT/confidence.png`` and an overlay PNG per preset.

    .venv/bin/python -m bench.pipeline_bench [--quick] [--sections presets,randomised,robustness]
        [--frames 30] [--out runs/bench/pipeline] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

from bench import pipeline_eval as pe
from bench._cli import description

PRESETS = ("calm", "wind-driven", "smoke", "saturation", "texture", "spot-fires", "gps-outage")
#: Modes of the randomised and robustness sections (the baselines beside fusion).
COMPARED = ("fusion", "thermal-only", "otsu-fill", "canny-contours", "snake", "grabcut")
SECTIONS = ("presets", "randomised", "robustness")
NO_REGISTRATION = "fusion (no registration)"


def _progress(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _config_for(mode: str):
    from pipeline import PipelineConfig

    if mode == NO_REGISTRATION:
        return "fusion", PipelineConfig(estimate_registration=False)
    return mode, None


def _run(mode: str, seq):
    real, cfg = _config_for(mode)
    return pe.run_mode(real, seq, cfg)


# --- sections ---------------------------------------------------------------------------------
def section_presets(args, modes):
    res, overlays = {}, {}
    for i, name in enumerate(args.presets):
        t0 = time.perf_counter()
        seq = pe.hover_sequence(name, pe.REPORT_SEEDS[0], max(args.frames, pe.WARM_FRAMES + 2))
        rows = {m: _run(m, seq) for m in modes}
        res[name] = {m: pe.summarise(r) for m, r in rows.items()}
        overlays[name] = (seq.frames[-1], {m: r[-1]["_perimeter"] for m, r in rows.items()})
        _progress(f"[presets {i + 1}/{len(args.presets)}] {name}: {time.perf_counter() - t0:.1f} s")
    return res, overlays


def section_randomised(args, modes):
    out, frames_by_set = {}, {}
    for label, seeds in (("tuning", args.tuning_seeds), ("report", args.report_seeds)):
        rows = {m: [] for m in modes}
        per_seed = []
        for i, seed in enumerate(seeds):
            t0 = time.perf_counter()
            seq = pe.view_sequence("randomised", seed, args.random_frames)
            seed_rows = {m: _run(m, seq) for m in modes}
            for m in modes:
                rows[m] += seed_rows[m]
            per_seed.append({m: pe.summarise(r)["iou"] for m, r in seed_rows.items()})
            _progress(
                f"[randomised {label} {i + 1}/{len(seeds)}] seed {seed}: "
                + ", ".join(f"{m} {per_seed[-1][m]:.4f}" for m in modes[:3])
                + f" ({time.perf_counter() - t0:.1f} s)"
            )
        out[label] = {
            "seeds": list(seeds),
            "modes": {m: pe.summarise(r) for m, r in rows.items()},
            "per_seed_iou": per_seed,
        }
        frames_by_set[label] = rows
    return out, frames_by_set


def section_robustness(args, modes):
    import sim

    out = {}
    axes = [a for a in sim.VARIATION_AXES if not args.axes or a in args.axes]
    for k, axis in enumerate(axes):
        knob, levels, fixed = sim.VARIATION_AXES[axis]
        cells = []
        for level in levels:
            t0 = time.perf_counter()
            rows = {m: [] for m in modes}
            for seed in args.robust_seeds:
                scn = sim.variation_scenario(axis, level, base="calm", seed=seed)
                seq = pe.view_sequence("calm", seed, args.random_frames, scenario=scn)
                for m in modes:
                    rows[m] += _run(m, seq)
            cells.append({"level": level, "modes": {m: pe.summarise(r) for m, r in rows.items()}})
            _progress(
                f"[robustness {k + 1}/{len(axes)}] {axis} {knob}={level}: fusion "
                f"{cells[-1]['modes']['fusion']['iou']:.4f} ({time.perf_counter() - t0:.1f} s)"
            )
        out[axis] = {"knob": knob, "fixed": fixed, "cells": cells}
    return out


# --- goals ----------------------------------------------------------------------------------
def _rows(res):
    """Every (name, {mode: summary}) row of every section."""
    for scn, modes in res.get("presets", {}).items():
        yield f"preset {scn}", modes
    for label, r in res.get("randomised", {}).items():
        yield f"randomised {label} seeds", r["modes"]
    for axis, r in res.get("robustness", {}).items():
        for cell in r["cells"]:
            yield f"{axis} {r['knob']}={cell['level']}", cell["modes"]


def goals(res):
    out = []
    rep = res.get("randomised", {}).get("report", {}).get("modes", {})
    if "fusion" in rep:
        f = rep["fusion"]
        out.append(
            ("randomised report seeds: fusion IoU >= 0.98", f["iou"] >= 0.98, f"{f['iou']:.4f}")
        )
        out.append(
            ("randomised report seeds: boundary F1 at 1 GSD >= 0.9", f["f1_1gsd"] >= 0.9,
             f"{f['f1_1gsd']:.3f}")
        )  # fmt: skip
        out.append(
            ("randomised report seeds: mean signed offset within ±0.5 px",
             abs(f["offset_px"]) <= 0.5, f"{f['offset_px']:+.3f} px")
        )  # fmt: skip
    worse_otsu, worse_thermal, n = [], [], 0
    for name, modes in _rows(res):
        if "fusion" not in modes:
            continue
        n += 1
        fi = modes["fusion"]["iou"]
        if "otsu-fill" in modes and fi < modes["otsu-fill"]["iou"]:
            worse_otsu.append(f"{name} ({fi:.4f} < {modes['otsu-fill']['iou']:.4f})")
        if "thermal-only" in modes and fi < modes["thermal-only"]["iou"]:
            worse_thermal.append(f"{name} ({fi:.4f} < {modes['thermal-only']['iou']:.4f})")
    out.append(
        (f"fusion IoU >= otsu-fill in every row ({n} rows)", not worse_otsu,
         "; ".join(worse_otsu) or "all rows")
    )  # fmt: skip
    out.append(
        (f"fusion IoU >= thermal-only in every row ({n} rows)", not worse_thermal,
         "; ".join(worse_thermal) or "all rows")
    )  # fmt: skip
    conf = res.get("confidence")
    if conf:
        out.append(
            ("confidence ranks the frames by IoU (Spearman > 0)", conf["spearman_iou"] > 0,
             f"rho {conf['spearman_iou']:+.3f} over {conf['frames']} frames")
        )  # fmt: skip
    for scn, modes in res.get("presets", {}).items():
        if "fusion" in modes:
            v = modes["fusion"]["cpu_p50_ms"]
            out.append((f"{scn}: fusion CPU p50 <= 3 ms", v <= 3.0, f"{v:.2f} ms"))
    return out


# --- output ---------------------------------------------------------------------------------
def _fmt_level(level) -> str:
    if isinstance(level, tuple):
        return "(" + ", ".join(f"{v:g}" for v in level) + ")"
    return "none" if level is None else f"{level:g}"


def _quality_table(modes_by_row, first_col):
    lines = [
        f"| {first_col} | mode | IoU | IoU min | F1@1 | H95 GSD | offset px | conf | CPU p50 ms |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for row, modes in modes_by_row:
        for m, s in modes.items():
            lines.append(
                f"| {row} | {m} | {s['iou']:.4f} | {s['iou_min']:.4f} | {s['f1_1gsd']:.3f} | "
                f"{s['h95_gsd']:.2f} | {s['offset_px']:+.2f} | {s['confidence']:.3f} | "
                f"{s['cpu_p50_ms']:.2f} |"
            )
    return lines


def markdown(res, args) -> str:
    lines = [
        "# Pipeline benchmark",
        "",
        f"One core. Machine load average (1 min) at start/end: {args.load_start:.1f} / "
        f"{args.load_end:.1f} on {os.cpu_count()} cores; {args.wall_s:.0f} s in all. CPU is "
        "process CPU time per frame pair, after the warm-up frames.",
        "",
    ]
    if "presets" in res:
        lines += [
            "## Presets (hovering leader, report seed 1001)",
            "",
            "| scenario | mode | CPU p50 ms | CPU p95 ms | IoU | F1@1 | H95 GSD | offset px | "
            "conf | vertices | stages p50 ms |",
            "|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for scn, modes in res["presets"].items():
            for m, s in modes.items():
                stages = ", ".join(f"{k} {v:.2f}" for k, v in s["stage_p50_ms"].items())
                lines.append(
                    f"| {scn} | {m} | {s['cpu_p50_ms']:.2f} | {s['cpu_p95_ms']:.2f} | "
                    f"{s['iou']:.4f} | {s['f1_1gsd']:.3f} | {s['h95_gsd']:.2f} | "
                    f"{s['offset_px']:+.2f} | {s['confidence']:.3f} | {s.get('vertices', 0):.0f} | "
                    f"{stages} |"
                )
        lines.append("")
    if "randomised" in res:
        lines += [
            "## Randomised preset, drawn views: tuning seeds and report seeds",
            "",
            "Defaults were chosen on the tuning seeds (`python -m bench.pipeline_tune`); the "
            "report seeds share no seed with them.",
            "",
        ]
        rows = [
            (f"{k} ({len(v['seeds'])} seeds)", v["modes"]) for k, v in res["randomised"].items()
        ]
        lines += [*_quality_table(rows, "seeds"), ""]
        for label, r in res["randomised"].items():
            per = r["per_seed_iou"]
            if per and "fusion" in per[0]:
                for other in ("thermal-only", "otsu-fill"):
                    if other in per[0]:
                        wins = sum(p["fusion"] >= p[other] for p in per)
                        lines.append(
                            f"- {label} seeds: fusion IoU >= {other} on {wins} of {len(per)} seeds"
                        )
        lines.append("")
    if "confidence" in res:
        c = res["confidence"]
        lines += [
            "## Confidence",
            "",
            f"Over {c['frames']} randomised report frames, the Spearman rank correlation of "
            f"fusion's per-frame confidence with the frame's IoU is **{c['spearman_iou']:+.3f}** "
            f"(with its boundary offset magnitude {c['spearman_abs_offset']:+.3f}).",
            "",
        ]
    if "robustness" in res:
        lines += [
            "## Robustness (calm preset, one knob at a time, drawn views of report seeds "
            f"{', '.join(map(str, args.robust_seeds))})",
            "",
            "Each cell: IoU / boundary F1 at 1 GSD / Hausdorff 95 in GSD.",
            "",
        ]
        for axis, r in res["robustness"].items():
            modes = list(r["cells"][0]["modes"])
            fixed = ", ".join(f"{k}={v}" for k, v in r["fixed"].items())
            lines += [
                f"### {axis}: `{r['knob']}`" + (f" (with {fixed})" if fixed else ""),
                "",
                "| level | " + " | ".join(modes) + " |",
                "|---|" + "---|" * len(modes),
            ]
            for cell in r["cells"]:
                vals = [
                    f"{s['iou']:.4f} / {s['f1_1gsd']:.3f} / {s['h95_gsd']:.2f}"
                    for s in cell["modes"].values()
                ]
                lines.append(f"| {_fmt_level(cell['level'])} | " + " | ".join(vals) + " |")
            lines.append("")
    lines += ["## Goals", ""]
    lines += [
        f"- [{'x' if ok else ' '}] {name}: {value} ({'met' if ok else 'NOT met'})"
        for name, ok, value in res["goals"]
    ]
    return "\n".join(lines) + "\n"


_COLOURS = {"truth": (0, 255, 0), "thermal-only": (60, 60, 255), "fusion": (255, 255, 0),
            "otsu-fill": (255, 0, 255)}  # fmt: skip


def overlay(frame, perimeters, path):
    """Thermal frame with the truth and the fusion / thermal-only / otsu-fill outlines."""
    import cv2
    import numpy as np

    from sim.views import false_colour_thermal

    img = (false_colour_thermal(frame) * 0.6).astype(np.uint8)
    contours, _ = cv2.findContours(
        frame.truth_thermal.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE
    )
    cv2.drawContours(img, contours, -1, _COLOURS["truth"], 1)
    for i, mode in enumerate(("fusion", "thermal-only", "otsu-fill")):
        per = perimeters.get(mode)
        if per is None:
            continue
        for p in per.polylines_px:
            pts = np.round(p * 16).astype(np.int32).reshape(-1, 1, 2)
            cv2.polylines(img, [pts], True, _COLOURS[mode], 1, cv2.LINE_AA, 4)
        cv2.putText(img, mode, (8, 36 + 18 * i), cv2.FONT_HERSHEY_SIMPLEX, 0.5, _COLOURS[mode], 1)
    cv2.putText(img, "truth", (8, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, _COLOURS["truth"], 1)
    cv2.imwrite(path, img)


def plots(res, frames_by_set, out_dir):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    if "robustness" in res:
        axes = list(res["robustness"])
        fig, grid = plt.subplots(3, len(axes), figsize=(3.2 * len(axes), 8), squeeze=False)
        for j, axis in enumerate(axes):
            r = res["robustness"][axis]
            labels = [_fmt_level(c["level"]) for c in r["cells"]]
            x = np.arange(len(labels))
            for mode in r["cells"][0]["modes"]:
                for i, (key, name) in enumerate(
                    (("iou", "IoU"), ("f1_1gsd", "F1 @ 1 GSD"), ("h95_gsd", "H95 (GSD)"))
                ):
                    y = [c["modes"][mode][key] for c in r["cells"]]
                    grid[i][j].plot(x, y, marker="o", label=mode, lw=1.5 if mode == "fusion" else 1)
                    grid[i][j].set_xticks(x, labels, fontsize=7)
                    if j == 0:
                        grid[i][j].set_ylabel(name)
            grid[0][j].set_title(f"{axis}\n{r['knob']}", fontsize=9)
            grid[0][j].set_ylim(0.9, 1.0)
            grid[1][j].set_ylim(0.0, 1.0)
            grid[2][j].set_yscale("log")
        grid[0][0].legend(fontsize=7, loc="lower left")
        fig.suptitle("Perception against one knob at a time (calm preset, drawn views)")
        fig.tight_layout()
        fig.savefig(os.path.join(out_dir, "robustness.png"), dpi=110)
        plt.close(fig)
    if frames_by_set:
        fig, ax = plt.subplots(figsize=(10, 4.5))
        labels, data = [], []
        for label, rows in frames_by_set.items():
            for mode, r in rows.items():
                labels.append(f"{mode}\n{label}")
                data.append([max(x["iou"], 0.9) for x in r])
        ax.boxplot(data, tick_labels=labels, showfliers=True)
        ax.set_ylabel("per-frame IoU (clipped at 0.9)")
        ax.tick_params(axis="x", labelsize=7)
        ax.set_title("Randomised preset: tuning seeds and report seeds")
        fig.tight_layout()
        fig.savefig(os.path.join(out_dir, "randomised.png"), dpi=110)
        plt.close(fig)
        rows = frames_by_set.get("report", {}).get("fusion", [])
        if rows:
            fig, ax = plt.subplots(figsize=(5, 4))
            ax.scatter([x["confidence"] for x in rows], [1 - x["iou"] for x in rows], s=8)
            ax.set_xlabel("fusion confidence (expected IoU)")
            ax.set_ylabel("1 − IoU")
            ax.set_yscale("log")
            ax.set_title(f"Report frames, Spearman ρ = {res['confidence']['spearman_iou']:+.2f}")
            fig.tight_layout()
            fig.savefig(os.path.join(out_dir, "confidence.png"), dpi=110)
            plt.close(fig)


def _public(obj):
    if isinstance(obj, dict):
        return {str(k): _public(v) for k, v in obj.items() if not str(k).startswith("_")}
    if isinstance(obj, list | tuple):
        return [_public(v) for v in obj]
    if isinstance(obj, float) and obj != obj:
        return None
    return obj


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m bench.pipeline_bench", description=description(__doc__)
    )
    parser.add_argument("--json", action="store_true", help="print the results as JSON")
    parser.add_argument(
        "--quick", action="store_true", help="a few frames and seeds of each section (minutes)"
    )
    parser.add_argument(
        "--sections", default=",".join(SECTIONS), help="comma-separated: " + ", ".join(SECTIONS)
    )
    parser.add_argument(
        "--frames", type=int, default=30, help="frames per preset sequence (default 30)"
    )
    parser.add_argument(
        "--random-frames", type=int, default=6,
        help="frames per drawn view, 2 of them warm-up (default 6)",
    )  # fmt: skip
    parser.add_argument("--tuning-seeds", type=int, default=len(pe.TUNING_SEEDS),
                        help=f"how many tuning seeds (default {len(pe.TUNING_SEEDS)})")  # fmt: skip
    parser.add_argument("--report-seeds", type=int, default=len(pe.REPORT_SEEDS),
                        help=f"how many report seeds (default {len(pe.REPORT_SEEDS)})")  # fmt: skip
    parser.add_argument(
        "--robust-seeds", type=int, default=3, help="report seeds per robustness cell (default 3)"
    )
    parser.add_argument("--axes", default="", help="robustness axes (default: all)")
    parser.add_argument("--presets", default=",".join(PRESETS), help="comma-separated presets")
    parser.add_argument(
        "--out", default=os.path.join("runs", "bench", "pipeline"), help="output directory"
    )
    return parser


def parse_args(argv):
    parser = build_parser()
    args, _unknown = parser.parse_known_args(argv)
    if args.quick:
        args.frames = min(args.frames, 10)
        args.tuning_seeds = min(args.tuning_seeds, 3)
        args.report_seeds = min(args.report_seeds, 4)
        args.robust_seeds = min(args.robust_seeds, 1)
    args.sections = [s for s in args.sections.split(",") if s]
    for s in args.sections:
        if s not in SECTIONS:
            parser.error(f"--sections: unknown section {s!r}; choose from {', '.join(SECTIONS)}")
    args.presets = [p for p in args.presets.split(",") if p]
    args.axes = [a for a in args.axes.split(",") if a]
    args.tuning_seeds = pe.TUNING_SEEDS[: args.tuning_seeds]
    args.report_seeds = pe.REPORT_SEEDS[: args.report_seeds]
    args.robust_seeds = pe.REPORT_SEEDS[: args.robust_seeds]
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv if argv is not None else sys.argv[1:])
    import cv2

    from pipeline import MODES

    cv2.setNumThreads(1)
    t_start = time.perf_counter()
    args.load_start = os.getloadavg()[0]
    os.makedirs(args.out, exist_ok=True)
    res: dict = {}
    frames_by_set: dict = {}
    if "presets" in args.sections:
        modes = [*MODES, NO_REGISTRATION]
        res["presets"], overlays = section_presets(args, modes)
        for name, (frame, pers) in overlays.items():
            overlay(frame, pers, os.path.join(args.out, f"{name}.png"))
    if "randomised" in args.sections:
        res["randomised"], frames_by_set = section_randomised(args, list(COMPARED))
        rows = frames_by_set.get("report", {}).get("fusion", [])
        if rows:
            conf = [r["confidence"] for r in rows]
            res["confidence"] = {
                "frames": len(rows),
                "spearman_iou": pe.spearman(conf, [r["iou"] for r in rows]),
                "spearman_abs_offset": pe.spearman(
                    conf,
                    [
                        abs(r["offset_px"]) if r["offset_px"] == r["offset_px"] else 0.0
                        for r in rows
                    ],
                ),
            }
    if "robustness" in args.sections:
        res["robustness"] = section_robustness(args, list(COMPARED))
    res["goals"] = goals(res)
    args.load_end = os.getloadavg()[0]
    args.wall_s = time.perf_counter() - t_start
    md = markdown(res, args)
    plots(res, frames_by_set, args.out)
    with open(os.path.join(args.out, "pipeline_bench.md"), "w", encoding="utf-8") as fh:
        fh.write(md)
    doc = {
        **_public({k: v for k, v in res.items() if k != "goals"}),
        "goals": [{"goal": n, "met": bool(ok), "value": v} for n, ok, v in res["goals"]],
        "tuning_seeds": list(args.tuning_seeds),
        "report_seeds": list(args.report_seeds),
        "load_average_start_end": [args.load_start, args.load_end],
        "cpu_count": os.cpu_count(),
    }
    with open(os.path.join(args.out, "pipeline_bench.json"), "w", encoding="utf-8") as fh:
        json.dump(doc, fh, indent=1, default=str)
    print(json.dumps(doc, indent=1, default=str) if args.json else md)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
