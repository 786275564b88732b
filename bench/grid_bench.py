"""What running `emberline trials` on Dask costs: a grid's wall time and CPU against the old
subprocess runner in the same session, and a 24-run grid's scaling from 1 to 2 workers.

Each grid runs as a real `emberline trials --inproc` process (stdout and stderr to a log);
its wall time is taken around the process and its CPU is the whole process tree's, read from
``psutil`` once the process is reaped (the children it and its children waited for). Runs of
the two runners alternate, so that a machine whose load changes treats them alike. The
per-run figures (median and p95 of each run's own wall time, from ``trials.csv``) are shown
beside the grid totals.

The baseline is a checkout of the code before the change (``git worktree add DIR COMMIT``),
run with this interpreter and ``PYTHONPATH=DIR``; without ``--old`` only the Dask runner and
its scaling are measured.

    python -m bench.grid_bench --old /tmp/oldtrials [--quick] [--repeats 1] [--out DIR]
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil

from bench._cli import write_report

ROOT = Path(__file__).resolve().parents[1]

#: the default grid (``trials.grid.TrialGrid``'s axes, 81 runs of 30 s), in-process
DEFAULT_GRID = ["--inproc"]
#: a few runs of the same kind, to try the bench itself
QUICK_GRID = "--loss 0,0.2 --burst 1 --beacon-hz 5 --seeds 2 --duration 10 --inproc".split()  # noqa: SIM905
#: 24 runs with no 0 % point (so no burst collapses): 4 losses x 2 bursts x 3 seeds
SCALING_GRID = "--loss 0.05,0.1,0.15,0.2 --burst 1,3 --beacon-hz 5 --seeds 3 --inproc".split()  # noqa: SIM905


def _grid_run(code: Path, grid: list[str], jobs: int, out: Path, duration_s: float | None) -> dict:
    """One ``emberline trials`` from the checkout at ``code``: wall s, CPU s, per-run walls."""
    from trials.table import read_csv

    shutil.rmtree(out, ignore_errors=True)
    argv = [*grid, "--jobs", str(jobs), "--out", str(out)]
    if duration_s is not None and "--duration" not in grid:
        argv += ["--duration", f"{duration_s:g}"]
    env = {**os.environ, "PYTHONPATH": str(code)}
    me = psutil.Process()
    before = me.cpu_times()
    started = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    with open(out.parent / f"{out.name}.log", "wb") as log:
        done = subprocess.run(
            [sys.executable, "-m", "emberline", "trials", *argv],
            stdout=log,
            stderr=subprocess.STDOUT,
            env=env,
            cwd=code,
            check=False,
        )
    wall_s = time.perf_counter() - started
    after = me.cpu_times()
    cpu_s = (after.children_user - before.children_user) + (
        after.children_system - before.children_system
    )
    rows = read_csv(out / "trials.csv") if (out / "trials.csv").exists() else []
    walls = sorted(float(r.get("wall_s", 0.0)) for r in rows)
    return {
        "returncode": done.returncode,
        "runs": len(rows),
        "ok": sum(r.get("status") == "ok" for r in rows),
        "wall_s": wall_s,
        "cpu_s": cpu_s,
        "run_wall_s": walls,
    }


def _p95(values: list[float]) -> float:
    if not values:
        return float("nan")
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(0.95 * (len(ordered) - 1)))]


def _median(values: list[float]) -> float:
    return statistics.median(values) if values else float("nan")


def _row(name: str, runs: list[dict]) -> str:
    walls = [r["wall_s"] for r in runs]
    cpus = [r["cpu_s"] for r in runs]
    per_run = [w for r in runs for w in r["run_wall_s"]]
    ok = f"{sum(r['ok'] for r in runs)}/{sum(r['runs'] for r in runs)}"
    return (
        f"| {name} | {ok} | {_median(walls):.1f} | {_median(cpus):.1f} | "
        f"{_median(per_run):.2f} | {_p95(per_run):.2f} |"
    )


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m bench.grid_bench",
        description="Wall time and CPU of an `emberline trials` grid on Dask against the old "
        "subprocess runner (same session, alternating), and a 24-run grid's scaling from 1 "
        "to 2 workers.",
    )
    p.add_argument(
        "--old",
        type=Path,
        default=None,
        metavar="DIR",
        help="checkout of the code before the Dask runner (git worktree add DIR COMMIT); "
        "without it only the Dask runner is measured",
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="a 4-run grid of 10 s missions instead of the default 81 runs of 30 s",
    )
    p.add_argument("--jobs", type=int, default=2, help="workers of the compared grids (default 2)")
    p.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="S",
        help="mission seconds of the compared grid (default: the grid's own, 30 s for the "
        "default grid)",
    )
    p.add_argument(
        "--repeats", type=int, default=1, help="runs of each runner, alternating (default 1)"
    )
    p.add_argument(
        "--scaling-duration",
        type=float,
        default=10.0,
        metavar="S",
        help="mission seconds of the 24-run scaling grid (default 10; 0 skips it)",
    )
    p.add_argument("--out", default="runs/bench/grid", help="output directory")
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    grid = QUICK_GRID if args.quick else DEFAULT_GRID
    work = Path(tempfile.mkdtemp(prefix="grid-bench-"))
    runners = {"dask": ROOT, **({"subprocess (old)": args.old.resolve()} if args.old else {})}
    results: dict[str, list[dict]] = {name: [] for name in runners}
    try:
        for i in range(args.repeats):
            for name, code in runners.items() if i % 2 == 0 else reversed(runners.items()):
                print(f"[{name} {i + 1}/{args.repeats}] grid ...", file=sys.stderr, flush=True)
                out = work / f"{name.split()[0]}-{i}"
                results[name].append(_grid_run(code, grid, args.jobs, out, args.duration))
        scaling: dict[int, dict] = {}
        if args.scaling_duration > 0:
            for jobs in (1, 2):
                print(f"[scaling] 24 runs, {jobs} worker(s) ...", file=sys.stderr, flush=True)
                out = work / f"scaling-{jobs}"
                scaling[jobs] = _grid_run(ROOT, SCALING_GRID, jobs, out, args.scaling_duration)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    grid_words = "4 runs of 10 s" if args.quick else "the default grid's 81 runs"
    if not args.quick:
        grid_words += f" of {args.duration or 30:g} s"
    lines = [
        f"`emberline trials --inproc --jobs {args.jobs}`, {grid_words}, {args.repeats} "
        f"run(s) of each runner, on {os.cpu_count()} cores",
        "",
        "| runner | ok/runs | grid wall s (median) | CPU s (median) | per-run wall s median | "
        "per-run wall s p95 |",
        "|---|---:|---:|---:|---:|---:|",
        *(_row(name, runs) for name, runs in results.items()),
    ]
    if args.old and results["dask"] and results["subprocess (old)"]:
        new = _median([r["wall_s"] for r in results["dask"]])
        old = _median([r["wall_s"] for r in results["subprocess (old)"]])
        new_cpu = _median([r["cpu_s"] for r in results["dask"]])
        old_cpu = _median([r["cpu_s"] for r in results["subprocess (old)"]])
        lines += [
            "",
            f"Dask against the old runner: wall {100 * (new / old - 1):+.1f} %, CPU "
            f"{100 * (new_cpu / old_cpu - 1):+.1f} % (goal: at most 5 % slower).",
        ]
    if scaling:
        one, two = scaling[1], scaling[2]
        lines += [
            "",
            f"Scaling, 24 runs of {args.scaling_duration:g} s (`{' '.join(SCALING_GRID)}`):",
            "",
            "| workers | ok/runs | wall s | CPU s | per-run wall s median | per-run wall s p95 |",
            "|---:|---:|---:|---:|---:|---:|",
            *(
                f"| {j} | {r['ok']}/{r['runs']} | {r['wall_s']:.1f} | {r['cpu_s']:.1f} | "
                f"{_median(r['run_wall_s']):.2f} | {_p95(r['run_wall_s']):.2f} |"
                for j, r in scaling.items()
            ),
            "",
            f"Speed-up with 2 workers: {one['wall_s'] / two['wall_s']:.2f}x.",
        ]
    payload = {"args": {k: str(v) for k, v in vars(args).items()}, "grid": results}
    payload["scaling"] = scaling
    write_report(args.out, "grid_bench", "\n".join(lines), payload)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
