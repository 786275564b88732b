"""Choose pipeline parameters on the tuning seeds, never on the report seeds.

Every combination of the ``--set`` values runs fusion over the same sequences: the
``randomised`` preset through the drawn view of each tuning seed (``bench.pipeline_eval``),
and, with ``--axes``, the robustness axes' levels on the ``calm`` preset through the views of
the first tuning seeds. Sequences are rendered once and shared by every combination. The table
is sorted by mean IoU; the figures reported in the README come from ``bench.pipeline_bench`` on
the report seeds, which this script cannot reach.

    .venv/bin/python -m bench.pipeline_tune --set rgb_weight=0.5,0.75,1 --set gate_gsd=1.5,2
        [--seeds 12] [--frames 6] [--axes psf,halo_strength] [--mode fusion] [--json]
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import sys
import time

from bench import pipeline_eval as pe
from bench._cli import description


def _parse_set(text: str, fields: dict) -> tuple[str, list]:
    key, sep, values = text.partition("=")
    key = key.strip()
    if not sep or key not in fields:
        raise SystemExit(f"--set {text!r}: expected knob=v1,v2,... with a PipelineConfig knob")
    kind = type(fields[key].default) if fields[key].default is not None else float
    out = []
    for v in values.split(","):
        v = v.strip()
        if kind is bool:
            out.append(v.lower() in ("1", "true", "yes"))
        else:
            out.append(kind(float(v)) if kind is int else kind(v))
    return key, out


def sequences(args):
    """The tuning sequences, rendered once: (label, Sequence)."""
    import sim

    seqs = []
    for seed in pe.TUNING_SEEDS[: args.seeds]:
        seqs.append((f"randomised {seed}", pe.view_sequence("randomised", seed, args.frames)))
        print(f"[render] randomised seed {seed}", file=sys.stderr, flush=True)
    for axis in args.axes:
        _knob, levels, _fixed = sim.VARIATION_AXES[axis]
        for level in levels:
            for seed in pe.TUNING_SEEDS[: args.axis_seeds]:
                scn = sim.variation_scenario(axis, level, base="calm", seed=seed)
                seqs.append(
                    (
                        f"{axis}={level} {seed}",
                        pe.view_sequence("calm", seed, args.frames, scenario=scn),
                    )
                )
        print(f"[render] axis {axis}", file=sys.stderr, flush=True)
    return seqs


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m bench.pipeline_tune", description=description(__doc__)
    )
    parser.add_argument(
        "--set", action="append", default=[], metavar="KNOB=V1,V2",
        help="a PipelineConfig knob and the values to try (repeatable; every combination runs)",
    )  # fmt: skip
    n_seeds = len(pe.TUNING_SEEDS)
    parser.add_argument(
        "--seeds", type=int, default=n_seeds, help=f"tuning seeds to use (default {n_seeds})"
    )
    parser.add_argument("--frames", type=int, default=6, help="frames per view (default 6)")
    parser.add_argument(
        "--axes", default="", help="robustness axes to add (comma-separated sim.VARIATION_AXES)"
    )
    parser.add_argument(
        "--axis-seeds", type=int, default=2, help="tuning seeds per axis level (default 2)"
    )
    parser.add_argument("--mode", default="fusion", help="pipeline mode (default fusion)")
    parser.add_argument("--json", action="store_true", help="print the results as JSON")
    return parser


def main(argv: list[str] | None = None) -> int:
    from pipeline import PipelineConfig

    parser = build_parser()
    args = parser.parse_args(argv)
    args.axes = [a for a in args.axes.split(",") if a]
    import sim

    unknown = [a for a in args.axes if a not in sim.VARIATION_AXES]
    if unknown:
        parser.error(f"--axes: unknown {unknown}; known: {', '.join(sim.VARIATION_AXES)}")
    fields = {f.name: f for f in dataclasses.fields(PipelineConfig)}
    grid = [_parse_set(t, fields) for t in args.set]
    import cv2

    cv2.setNumThreads(1)
    seqs = sequences(args)
    combos = list(itertools.product(*[values for _k, values in grid])) or [()]
    results = []
    for i, combo in enumerate(combos):
        knobs = {k: v for (k, _vals), v in zip(grid, combo, strict=True)}
        cfg = PipelineConfig(**knobs)
        t0 = time.perf_counter()
        rows = []
        worst = (1.0, "")
        for label, seq in seqs:
            r = pe.run_mode(args.mode, seq, cfg)
            rows += r
            iou = pe.summarise(r)["iou"]
            worst = min(worst, (iou, label))
        s = pe.summarise(rows)
        s["worst"] = {"iou": worst[0], "sequence": worst[1]}
        results.append({"knobs": knobs, **{k: v for k, v in s.items() if k != "stage_p50_ms"}})
        took = time.perf_counter() - t0
        print(
            f"[{i + 1}/{len(combos)}] {knobs}: IoU {s['iou']:.5f} ({took:.0f} s)", file=sys.stderr
        )
    results.sort(key=lambda r: -r["iou"])
    if args.json:
        print(json.dumps(results, indent=1))
        return 0
    print(f"{args.mode} on {len(seqs)} tuning sequences ({args.frames} frames each)\n")
    print("| knobs | IoU | IoU min | F1@1 | H95 GSD | offset px | worst sequence |")
    print("|---|---|---|---|---|---|---|")
    for r in results:
        print(
            f"| {r['knobs'] or 'defaults'} | {r['iou']:.5f} | {r['iou_min']:.4f} | "
            f"{r['f1_1gsd']:.4f} | {r['h95_gsd']:.2f} | {r['offset_px']:+.3f} | "
            f"{r['worst']['sequence']} ({r['worst']['iou']:.4f}) |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
