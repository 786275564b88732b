"""Perceive throughput from a ROS 2 bag in MCAP against the same frames from a frame folder,
in the same run: frames per second and per-frame milliseconds (median, p95), reading alone and
reading plus the pipeline.

The simulator records ``--frames`` frames of ``calm`` (640x512 16-bit thermal, 1280x720 RGB,
camera poses) as a frame folder (16-bit PNG thermal, PNG RGB; the baseline), and the same frames
as bags written with ``mcap-ros2-support``: ``sensor_msgs/Image`` (mono16 + bgr8) in zstd
chunks (as rosbag2 records with compression), the same in uncompressed chunks, and
``sensor_msgs/CompressedImage`` (PNG, as ``image_transport``'s png plugin publishes), each
with a PoseStamped pose topic. Each source is read ``--repeats`` times, the sources taking
turns so that load on a shared machine falls on all of them alike:

* **read**: the frames decoded and synchronised, no perception (ms per frame from one frame
  to the next, and frames/s over the pass);
* **perceive**: :func:`pipeline.perceive.perceive_frames` as ``emberline perceive`` runs it,
  writing OUT (ms per frame from reading it to its result).

Each bag's ``perimeters.json`` is checked equal to the folder's (all but the per-frame ``ms``).
Written: ``perceive_bag_bench.md`` and ``.json`` under ``--out``.

    python -m bench.perceive_bag_bench [--frames 40] [--repeats 3] [--out runs/bench/perceive_bag]
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from bench._cli import description, write_report

THERMAL, RGB, POSE = "/boson/image_raw", "/camera/image_raw", "/camera/pose"

#: source name -> write_bag options (None: the frame folder)
SOURCES = {
    "folder (PNG files, baseline)": None,
    "bag: Image, zstd chunks": {"chunk_compression": "zstd"},
    "bag: Image, uncompressed chunks": {"chunk_compression": "none"},
    "bag: CompressedImage PNG": {"compressed": True, "chunk_compression": "none"},
}


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m bench.perceive_bag_bench", description=description(__doc__)
    )
    p.add_argument(
        "--frames", type=int, default=40, help="frame pairs to record and perceive (default 40)"
    )
    p.add_argument(
        "--repeats", type=int, default=3, help="passes over each source, taking turns (default 3)"
    )
    p.add_argument(
        "--scenario", default="calm", help="sim scenario of the recording (default calm)"
    )
    p.add_argument("--out", default="runs/bench/perceive_bag", help="output directory")
    p.add_argument("--json", action="store_true", help="also print the figures as JSON")
    return p


def _record(out: str, scenario: str, n: int) -> tuple[str, dict[str, str]]:
    from emberline.cli import main as emberline
    from pipeline.bag_write import frame_dir_to_bag

    folder = os.path.join(out, "frames")
    argv = ["sim", "frames", "--scenario", scenario, "--count", str(n), "--out", folder]
    if emberline(argv) != 0:
        raise SystemExit("bench.perceive_bag_bench: recording the frames failed")
    bags = {}
    for name, opts in SOURCES.items():
        if opts is None:
            continue
        path = os.path.join(
            out, name.split(": ", 1)[1].replace(" ", "_").replace(",", "") + ".mcap"
        )
        frame_dir_to_bag(
            folder, path, thermal_topic=THERMAL, rgb_topic=RGB, pose_topic=POSE, **opts
        )
        bags[name] = path
    return folder, bags


def _calibration(folder: str):
    from pipeline.frames import dir_calibration, load_frame_dir

    return dir_calibration(load_frame_dir(folder))


def _source(name: str, folder: str, bags: dict[str, str], cal):
    from pipeline.bag import BagTopics, read_bag_frames
    from pipeline.frames import iter_frames, load_frame_dir

    if name not in bags:
        return iter_frames(load_frame_dir(folder))
    return read_bag_frames(bags[name], BagTopics(THERMAL, RGB, POSE), cal)


def _read_pass(frames) -> tuple[list[float], float]:
    per, t0 = [], time.perf_counter()
    last = t0
    for _frame in frames:
        now = time.perf_counter()
        per.append((now - last) * 1e3)
        last = now
    return per, (time.perf_counter() - t0)


def _stats(per_ms: list[float], walls_s: list[float], n: int) -> dict:
    a = np.asarray(per_ms)
    return {
        "fps": float(np.median([n / w for w in walls_s])),
        "median_ms": float(np.median(a)),
        "p95_ms": float(np.percentile(a, 95)),
    }


def _folder_bytes(folder: str) -> int:
    """frames.json and the thermal and RGB images it names (not the truth masks)."""
    with open(os.path.join(folder, "frames.json"), encoding="utf-8") as fh:
        meta = json.load(fh)
    names = ["frames.json"] + [f[k] for f in meta["frames"] for k in ("thermal", "rgb")]
    return sum(os.path.getsize(os.path.join(folder, n)) for n in names)


def _without_ms(path: str) -> dict:
    with open(path, encoding="utf-8") as fh:
        doc = json.load(fh)
    for f in doc["frames"]:
        f.pop("ms")
    return doc


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    if args.frames < 2 or args.repeats < 1:
        raise SystemExit("bench.perceive_bag_bench: --frames must be >= 2 and --repeats >= 1")
    from pipeline.perceive import perceive_frames

    folder, bags = _record(args.out, args.scenario, args.frames)
    cal = _calibration(folder)
    res = {name: {"read": ([], []), "perceive": ([], [])} for name in SOURCES}
    outs = {}
    for rep in range(args.repeats):
        order = list(SOURCES) if rep % 2 == 0 else list(reversed(SOURCES))
        for name in order:
            per, wall = _read_pass(_source(name, folder, bags, cal))
            res[name]["read"][0].extend(per)
            res[name]["read"][1].append(wall)
            out = os.path.join(args.out, "out", str(list(SOURCES).index(name)))
            t0 = time.perf_counter()
            summary = perceive_frames(_source(name, folder, bags, cal), cal, out)
            res[name]["perceive"][1].append(time.perf_counter() - t0)
            res[name]["perceive"][0].extend(summary["frame_ms"])
            outs[name] = os.path.join(out, "perimeters.json")
    base = _without_ms(outs[next(iter(SOURCES))])
    table = {}
    for name in SOURCES:
        size = os.path.getsize(bags[name]) if name in bags else _folder_bytes(folder)
        table[name] = {
            "MB": size / 1e6,
            "read": _stats(*res[name]["read"], args.frames),
            "perceive": _stats(*res[name]["perceive"], args.frames),
            "same_results": _without_ms(outs[name]) == base,
        }
    lines = [
        f"perceive from a ROS 2 bag against a frame folder: {args.frames} frames of "
        f"{args.scenario} (640x512 mono16 + 1280x720 bgr8, PoseStamped), {args.repeats} passes "
        "each, sources taking turns; per-frame ms median / p95",
        "",
        "| source | MB | read frames/s | read ms | perceive frames/s | perceive ms "
        "| same results |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, t in table.items():
        r, p = t["read"], t["perceive"]
        lines.append(
            f"| {name} | {t['MB']:.0f} | {r['fps']:.0f} | {r['median_ms']:.1f} / {r['p95_ms']:.1f} "
            f"| {p['fps']:.1f} | {p['median_ms']:.1f} / {p['p95_ms']:.1f} | "
            f"{'yes' if t['same_results'] else 'NO'} |"
        )
    payload = {"args": vars(args), "table": table}
    write_report(args.out, "perceive_bag_bench", "\n".join(lines), payload)
    if args.json:
        print(json.dumps(payload, indent=2))
    return 0 if all(t["same_results"] for t in table.values()) else 1


if __name__ == "__main__":
    raise SystemExit(main())
