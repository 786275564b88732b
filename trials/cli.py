"""``emberline trials``: the loss × burst × beacon-rate grid of swarm runs, its tables and plots.

The grid lives in ``trials.grid`` and runs through ``trials.runner``, one Dask task per run
(``trials.executor``); this module is the command line: it checks the options, runs the grid
with a progress bar and writes the reports. Dask is imported only once a grid runs, so that
``emberline --help`` stays fast.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from sim.options import (
    add_knob_options,
    add_scenario_option,
    check_scenario,
    override_argv,
    scenario_overrides,
)
from sim.scenarios import ScenarioError
from transport.options import error
from trials.grid import TrialGrid
from trials.progress import ProgressBar, fmt_duration
from trials.report import write_markdown, write_plots
from trials.runner import GridMismatch, MissionRunner, check_out_dir, run_grid
from trials.stats import aggregate, goal_checks, status_counts

__all__ = ["register"]


def _float_list(text: str) -> tuple[float, ...]:
    try:
        values = tuple(float(part) for part in text.split(",") if part.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected comma-separated numbers") from None
    if not values or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"{text!r}: expected comma-separated finite numbers")
    return tuple(dict.fromkeys(values))


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``emberline trials``."""
    p = subparsers.add_parser(
        "trials",
        help="run the packet-loss trial grid (loss x burst x beacon rate x seed) of swarm runs",
        description=(
            "Run `emberline swarm` over a grid of link losses, loss-burst lengths and beacon "
            "rates, several seeds each, and write DIR/trials.csv (one row per run), "
            "DIR/trials.md (mean ± 95 % CI per setting, and the loss goals) and PNG plots "
            "against loss. A burst of 1 is Bernoulli loss, > 1 a Gilbert-Elliott model with "
            "that mean burst. Each run is one task on Dask distributed: a local cluster of "
            "--jobs worker processes, or the running scheduler of --cluster. Exit code 0 when "
            "every run succeeded, 1 when some crashed, timed out or were lost, 2 for bad "
            "options or a cluster that cannot be used, 130 when interrupted."
        ),
    )
    d = TrialGrid()

    def _csv(values) -> str:
        return ",".join(f"{v:g}" for v in values)

    p.add_argument(
        "--loss",
        type=_float_list,
        default=d.losses,
        metavar="P,P,...",
        help=f"link loss fractions to try (default {_csv(d.losses)})",
    )
    p.add_argument(
        "--burst",
        type=_float_list,
        default=d.bursts,
        metavar="B,B,...",
        help=(
            "mean loss-burst lengths; 1 = Bernoulli, >1 = Gilbert-Elliott "
            f"(default {_csv(d.bursts)})"
        ),
    )
    p.add_argument(
        "--beacon-hz",
        type=_float_list,
        default=d.beacon_hz,
        metavar="F,F,...",
        help=f"State beacon rates in Hz (default {_csv(d.beacon_hz)})",
    )
    p.add_argument(
        "--seeds",
        type=int,
        default=d.seeds,
        metavar="N",
        help=f"seeds per setting, 0..N-1 (default {d.seeds})",
    )
    p.add_argument(
        "--duration",
        type=float,
        default=d.duration_s,
        metavar="S",
        help=f"mission seconds per run (default {d.duration_s:g})",
    )
    add_scenario_option(p, "sim scenario of every run")
    p.set_defaults(scenario=d.scenario)
    add_knob_options(p, "every run")
    p.add_argument(
        "--agents",
        type=int,
        default=d.agents,
        metavar="N",
        help=f"agents per swarm, the leader included (default {d.agents})",
    )
    p.add_argument(
        "--inproc",
        action="store_true",
        help="fly each mission inside its worker's process on simulated time (much faster); "
        "without it each is `emberline swarm` with its router and agent processes, started "
        "by the worker",
    )
    p.add_argument(
        "--no-record",
        action="store_true",
        help="no flight recording (mission.mcap, about 0.4 MB a 30 s run) per run: for big "
        "grids; the figures are the same",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=Path("runs/trials"),
        metavar="DIR",
        help="output directory (default runs/trials)",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="reuse every finished run made with the same parameters (duration, agents, "
        "scenario, knobs, link, rates, --inproc, version: DIR/runs/*/trial.json) instead of "
        "redoing it; a run made otherwise is run again, and DIR's other finished runs of the "
        "same kind stay in the table",
    )
    p.add_argument(
        "--jobs",
        type=int,
        default=None,
        metavar="N",
        help="worker processes of the local Dask cluster, one run at a time each (default: "
        "one per core; each --inproc run keeps one core busy)",
    )
    p.add_argument(
        "--cluster",
        default=None,
        metavar="tcp://HOST:PORT",
        help="run on the Dask scheduler at this address instead of a local cluster (start it "
        "with `dask scheduler`, and workers with `dask worker tcp://HOST:PORT --nthreads 1`; "
        "each worker needs the same emberline and emberline-codec, checked at connect)",
    )
    p.add_argument(
        "--retries",
        type=int,
        default=2,
        metavar="N",
        help="times a run is started again after its worker died under it (default 2); past "
        "them its row says lost. A run that fails by itself is not retried",
    )
    p.add_argument(
        "--timeout",
        type=float,
        default=None,
        metavar="S",
        help="wall-clock limit per run (default 120 s + 4x the duration)",
    )
    p.set_defaults(func=_handle)


def _error(message: str, *, see_help: bool = True) -> int:
    return error("trials", message, see_help=see_help)


def _handle(args: argparse.Namespace) -> int:
    import netem

    try:
        grid = TrialGrid(
            losses=args.loss,
            bursts=args.burst,
            beacon_hz=args.beacon_hz,
            seeds=args.seeds,
            scenario=args.scenario,
            agents=args.agents,
            duration_s=args.duration,
        )
        trials = grid.trials()
        for trial in trials:
            netem.parse_spec(trial.link)
    except (ValueError, netem.SpecError) as exc:
        return _error(str(exc))
    try:
        check_scenario(args.scenario)
    except ScenarioError as exc:
        return _error(f"--scenario: {exc}")
    try:
        knobs = scenario_overrides(args)
    except ScenarioError as exc:
        return _error(str(exc) if str(exc).startswith("--") else f"--set: {exc}")
    timeout_s = args.timeout if args.timeout is not None else 120.0 + 4.0 * grid.duration_s
    if timeout_s <= 0:
        return _error(f"--timeout {timeout_s:g}: must be > 0 seconds")
    if args.jobs is not None and args.jobs < 1:
        return _error(f"--jobs {args.jobs}: must be >= 1")
    if args.jobs is not None and args.cluster is not None:
        return _error("--jobs sizes a local cluster: drop it with --cluster")
    if args.cluster is not None and not _looks_like_address(args.cluster):
        return _error(f"--cluster {args.cluster!r}: want a scheduler address, tcp://HOST:PORT")
    if args.retries < 0:
        return _error(f"--retries {args.retries}: must be >= 0")
    runner = MissionRunner(
        inproc=args.inproc,
        timeout_s=timeout_s,
        extra_args=tuple(override_argv(knobs)),
        knobs=tuple(knobs),
        record=not args.no_record,
    )
    try:  # a directory of another grid is refused before anything runs or is rewritten
        check_out_dir(trials, args.out, runner)
    except GridMismatch as exc:
        return _error(str(exc), see_help=False)
    except OSError as exc:
        return _error(f"--out {args.out}: {exc.strerror or exc}", see_help=False)
    from swarm.console import Interrupts
    from trials.cluster import ClusterError
    from trials.table import read_csv

    progress = ProgressBar(sys.stderr, len(trials))
    started = time.monotonic()
    rows: list[dict] = []
    interrupts = Interrupts()  # SIGTERM stops the grid as Ctrl-C does
    try:
        with interrupts:
            rows = run_grid(
                trials,
                args.out,
                runner,
                resume=args.resume,
                on_done=progress.update,
                jobs=args.jobs,
                cluster=args.cluster,
                retries=args.retries,
            )
    except ClusterError as exc:
        where = f"--cluster {args.cluster}" if args.cluster else "the local cluster"
        return _error(f"{where}: {exc}", see_help=False)
    except KeyboardInterrupt as exc:
        code = interrupts.interrupted(exc)
        csv_path = args.out / "trials.csv"
        kept = len(read_csv(csv_path)) if csv_path.exists() else 0
        print(
            f"emberline trials: interrupted; {kept} finished run(s) kept in {csv_path}",
            file=sys.stderr,
        )
        return code
    finally:
        progress.close()
        if not rows:  # interrupted: tabulate whatever the CSV holds
            csv_path = args.out / "trials.csv"
            rows = read_csv(csv_path) if csv_path.exists() else []
        if rows:
            _write_reports(args, grid, rows, time.monotonic() - started)
    failed = sum(1 for r in rows if r["status"] != "ok")
    return 0 if failed == 0 else 1


def _write_reports(args: argparse.Namespace, grid: TrialGrid, rows: list[dict], wall_s: float):
    stats = aggregate(rows)
    title = (
        f"`emberline trials` — scenario {grid.scenario}, {grid.agents} agents, "
        f"{grid.duration_s:g} s runs, {grid.seeds} seed(s), "
        f"{'in-process' if args.inproc else 'Zenoh processes'}"
        + "".join(f", {text}" for text in args.overrides)
    )
    command = (
        f"emberline trials --loss {_join(grid.losses)} --burst {_join(grid.bursts)} "
        f"--beacon-hz {_join(grid.beacon_hz)} --seeds {grid.seeds} --duration "
        f"{grid.duration_s:g} --scenario {grid.scenario} --agents {grid.agents}"
        f"{' --inproc' if args.inproc else ''}{_where(args)} --out {args.out}"
        + "".join(f" --set '{text}'" for text in args.overrides)
    )
    write_markdown(args.out / "trials.md", stats, rows, title=title, wall_s=wall_s, command=command)
    plots = write_plots(args.out, stats)
    print(f"{len(rows)} runs ({status_counts(rows)}) in {fmt_duration(wall_s)}")
    for check in goal_checks(stats):
        mark = "PASS" if check["pass"] else "FAIL"
        print(
            f"  {mark} {check['setting']}: {check['check']} = {check['value']:.3g}"
            f" (goal {check['target']})"
        )
    print(f"wrote {args.out / 'trials.csv'}, {args.out / 'trials.md'} and {len(plots)} plots")


def _where(args: argparse.Namespace) -> str:
    if args.cluster is not None:
        return f" --cluster {args.cluster}"
    return "" if args.jobs is None else f" --jobs {args.jobs}"


def _looks_like_address(text: str) -> bool:
    scheme, sep, rest = text.partition("://")
    host, colon, port = rest.rpartition(":")
    return bool(sep and host and colon) and scheme in ("tcp", "tls") and port.isdigit()


def _join(values: Sequence[float]) -> str:
    return ",".join(f"{v:g}" for v in values)
