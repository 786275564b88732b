"""``emberline evaluate``: the paper's evaluation design carried out, and the report on its
claims (see ``trials.evaluate``). Registration is cheap: the work is imported in the handler."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from transport.options import error

__all__ = ["register"]

_SIZES = ("tiny", "quick", "full")


def _positive_int(name: str):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} {text!r}: expected an integer") from None
        if value < 1:
            raise argparse.ArgumentTypeError(f"{name} {value}: must be at least 1")
        return value

    return parse


def _retries(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--retries {text!r}: expected an integer") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"--retries {value}: must be 0 or more")
    return value


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``emberline evaluate``."""
    p = subparsers.add_parser(
        "evaluate",
        help="run the paper's evaluation (scenarios, metrics, power, ablations, baselines, "
        "sensitivities) and write a report with a verdict on each claim",
        description=(
            "Carry out the paper's Evaluation Design on the simulator (missions in process on "
            "simulated time, perception on rendered frames) and write DIR/report.md, a "
            "self-contained DIR/report.html, the CSV behind every table and PNG plots. Each "
            "abstract claim gets a verdict computed from the numbers. Every cell is written "
            "to DIR/cells/ as it finishes; --resume skips the finished ones. Exit code 0 when "
            "every cell finished, 1 when some failed (each has its own row), 2 for bad options. "
            "Example: emberline evaluate --quick --out runs/evaluate"
        ),
    )
    size = p.add_mutually_exclusive_group()
    size.add_argument(
        "--quick",
        dest="size",
        action="store_const",
        const="quick",
        help="the quick grid (the default): about 10 minutes on 2 cores",
    )
    size.add_argument(
        "--full",
        dest="size",
        action="store_const",
        const="full",
        help="the full grid: longer missions, more losses, seeds and smoke levels (about 45 min "
        "on 2 cores)",
    )
    size.add_argument(
        "--size",
        choices=_SIZES,
        dest="size",
        help="the grid by name; tiny is a seconds-long grid for the test suite",
    )
    p.set_defaults(size="quick")
    p.add_argument(
        "--seeds",
        type=_positive_int("--seeds"),
        metavar="N",
        help="seeds per setting, 0..N-1 (default: the grid's, 2 quick, 3 full)",
    )
    p.add_argument(
        "--jobs",
        type=_positive_int("--jobs"),
        metavar="N",
        help="worker processes of the local Dask cluster (default: the usable cores)",
    )
    p.add_argument(
        "--cluster",
        metavar="ADDRESS",
        help="run the cells on a running Dask scheduler (tcp://HOST:8786) instead",
    )
    p.add_argument(
        "--retries",
        type=_retries,
        default=2,
        metavar="N",
        help="re-runs of a cell whose worker died (default 2); a cell that raises is not re-run",
    )
    p.add_argument(
        "--out",
        type=Path,
        metavar="DIR",
        help="output folder (default runs/evaluate-<size>)",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="go on with the cells already in DIR: finished ones are skipped, failed ones re-run",
    )
    p.add_argument(
        "--only",
        action="append",
        default=[],
        metavar="PATTERN",
        help="run only the cells whose key matches this glob (repeatable); each cell's "
        "recorded command uses it",
    )
    p.add_argument(
        "--report-only",
        action="store_true",
        help="run nothing: redraw the tables, plots and report from the cells in DIR",
    )
    p.set_defaults(func=_run)


def _canonical_argv(args: argparse.Namespace, out: Path) -> list[str]:
    """The options of this invocation, spelled out (what the run table records)."""
    argv = ["--size", args.size]
    argv += [] if args.seeds is None else ["--seeds", str(args.seeds)]
    argv += [] if args.jobs is None else ["--jobs", str(args.jobs)]
    argv += [] if args.cluster is None else ["--cluster", args.cluster]
    argv += ["--out", str(out), *(["--resume"] if args.resume else [])]
    argv += [arg for pattern in args.only for arg in ("--only", pattern)]
    return argv + (["--report-only"] if args.report_only else [])


def _last_run(out: Path, size: str, seeds: int | None) -> tuple[int | None, str]:
    """The seeds a redraw covers (the last run's, from plan.json, unless given) and why it
    is refused ('' when not): a redraw of a ``--seeds 5`` run without ``--seeds`` reported
    only the grid's default seeds, and one of another size reported every cell 'not run'."""
    import json

    try:
        last = json.loads((out / "plan.json").read_text())
    except (OSError, ValueError):
        last = {}
    if last.get("size") not in (None, size):
        return None, f"--report-only: {out} was run with --size {last['size']}; pass it"
    return (seeds if seeds is not None else last.get("seeds")), ""


def _run(args: argparse.Namespace) -> int:
    from trials.cluster import ClusterError
    from trials.evaluate.plan import SIZES, build_plan
    from trials.evaluate.run import EvaluateError, evaluate, select, write_report

    size = SIZES[args.size]
    out = args.out or Path("runs") / f"evaluate-{size.name}"
    argv = _canonical_argv(args, out)
    if args.jobs is not None and args.cluster is not None:
        return error("evaluate", "--jobs and --cluster: give one (a cluster has its workers)")
    try:
        if args.report_only:
            if not (out / "cells").is_dir():
                return error("evaluate", f"--report-only: {out} holds no cells/ folder to report")
            seeds, refused = _last_run(out, size.name, args.seeds)
            if refused:
                return error("evaluate", refused)
            seeds = size.seeds if seeds is None else int(seeds)
            specs = select(build_plan(size, seeds), args.only)
            write_report(out, specs, size, seeds)
            print(f"emberline evaluate: report redrawn in {out}/report.md and report.html")
            return 0
        result = evaluate(
            out,
            size,
            args.seeds,
            resume=args.resume,
            only=args.only,
            jobs=args.jobs,
            cluster=args.cluster,
            retries=args.retries,
            argv=argv,
        )
    except EvaluateError as exc:
        return error("evaluate", str(exc))
    except ClusterError as exc:
        return error("evaluate", f"--cluster {args.cluster}: {exc}", see_help=False)
    except KeyboardInterrupt:
        print(
            f"emberline evaluate: interrupted; finished cells are in {out}/cells, the report "
            f"covers them; run again with --resume to go on",
            file=sys.stderr,
        )
        return 130
    print(
        f"emberline evaluate: {result.cells} cells ({result.skipped} already done, {result.ran} "
        f"run, {result.failed} failed) in {result.wall_s:.0f} s; report: {out}/report.md, "
        f"{out}/report.html"
    )
    return 1 if result.failed else 0
