"""``emberline trials``: the loss × burst × beacon-rate grid of swarm runs, its tables and plots.

The grid logic lives in ``agents.trials``; this module adds the command line, the progress bar
with its ETA (stderr), the markdown table and the matplotlib plots.
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TextIO

from agents.trial_stats import SettingStats, aggregate, goal_checks
from agents.trials import KEY_METRICS, Trial, TrialGrid, run_grid, subprocess_runner

__all__ = ["PLOT_METRICS", "ProgressBar", "register", "write_markdown", "write_plots"]

#: Figures plotted against loss (plus every figure whose name mentions jitter).
PLOT_METRICS: tuple[str, ...] = (
    "formation_rms_m",
    "guidance_age_ms_p95",
    "perimeter_iou",
    "path_length_norm",
    "min_separation_m",
)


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
            "that mean burst. Exit code 0 when every run succeeded, 1 when some crashed or "
            "timed out, 2 for bad options."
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
    p.add_argument(
        "--scenario",
        default=d.scenario,
        metavar="NAME",
        help=f"sim scenario of every run (default {d.scenario})",
    )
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
        help="run each swarm in one process on simulated time (much faster)",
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
        help="reuse every run whose summary.json exists instead of redoing it",
    )
    p.add_argument(
        "--jobs",
        type=int,
        default=1,
        metavar="N",
        help="runs at once (default 1; each --inproc run keeps one core busy)",
    )
    p.add_argument(
        "--timeout",
        type=float,
        default=None,
        metavar="S",
        help="wall-clock limit per run (default 120 s + 4x the duration)",
    )
    p.set_defaults(func=_handle)


def _error(message: str) -> int:
    print(f"emberline trials: error: {message}", file=sys.stderr)
    return 2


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
        import sim

        if args.scenario not in sim.SCENARIOS:
            known = ", ".join(sim.SCENARIOS)
            return _error(f"--scenario {args.scenario!r}: unknown scenario (known: {known})")
    except (ImportError, AttributeError):
        pass  # the swarm run itself will name a bad scenario
    if importlib.util.find_spec("agents.cli_swarm") is None:
        return _error("the swarm command (agents.cli_swarm) is not available in this build")
    timeout_s = args.timeout if args.timeout is not None else 120.0 + 4.0 * grid.duration_s
    if timeout_s <= 0:
        return _error(f"--timeout {timeout_s:g}: must be > 0 seconds")
    if args.jobs < 1:
        return _error(f"--jobs {args.jobs}: must be >= 1")
    run_fn = subprocess_runner(inproc=args.inproc, timeout_s=timeout_s)
    progress = ProgressBar(sys.stderr, len(trials))
    started = time.monotonic()
    rows: list[dict] = []
    try:
        rows = run_grid(
            trials,
            args.out,
            run_fn,
            resume=args.resume,
            on_done=progress.update,
            jobs=args.jobs,
        )
    finally:
        progress.close()
        if not rows:  # interrupted: tabulate whatever the CSV holds
            from agents.trials import read_csv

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
    )
    command = (
        f"emberline trials --loss {_join(grid.losses)} --burst {_join(grid.bursts)} "
        f"--beacon-hz {_join(grid.beacon_hz)} --seeds {grid.seeds} --duration "
        f"{grid.duration_s:g} --scenario {grid.scenario} --agents {grid.agents}"
        f"{' --inproc' if args.inproc else ''} --jobs {args.jobs} --out {args.out}"
    )
    write_markdown(args.out / "trials.md", stats, rows, title=title, wall_s=wall_s, command=command)
    plots = write_plots(args.out, stats)
    counts = {s: sum(1 for r in rows if r["status"] == s) for s in ("ok", "crashed", "timeout")}
    print(
        f"{len(rows)} runs ({counts['ok']} ok, {counts['crashed']} crashed, "
        f"{counts['timeout']} timed out) in {_fmt_duration(wall_s)}"
    )
    for check in goal_checks(stats):
        mark = "PASS" if check["pass"] else "FAIL"
        print(
            f"  {mark} {check['setting']}: {check['check']} = {check['value']:.3g}"
            f" (goal {check['target']})"
        )
    print(f"wrote {args.out / 'trials.csv'}, {args.out / 'trials.md'} and {len(plots)} plots")


def _join(values: Sequence[float]) -> str:
    return ",".join(f"{v:g}" for v in values)


class ProgressBar:
    """A one-line progress bar; the ETA extrapolates the wall time per run executed so far
    (reused runs excluded), which also accounts for ``--jobs`` and for the machine's load."""

    def __init__(self, stream: TextIO, total: int, *, width: int = 24, clock=time.monotonic):
        self._stream, self._total, self._width, self._clock = stream, total, width, clock
        self._start = clock()
        self._executed = 0
        self._tty = getattr(stream, "isatty", lambda: False)()
        self._failed = 0

    def update(self, done: int, total: int, trial: Trial, row: dict) -> None:
        elapsed_s = self._clock() - self._start
        self._executed += not row.get("reused")
        self._failed += row.get("status") != "ok"
        remaining = total - done
        per_run_s = elapsed_s / self._executed if self._executed else None
        eta = "--" if per_run_s is None else _fmt_duration(per_run_s * remaining)
        filled = int(self._width * done / max(total, 1))
        bar = "#" * filled + "." * (self._width - filled)
        line = (
            f"[{bar}] {done}/{total} {100 * done / max(total, 1):3.0f}% "
            f"elapsed {_fmt_duration(elapsed_s)} ETA {eta} "
            f"failed {self._failed} | loss={trial.loss:g} burst={trial.burst:g} "
            f"beacon={trial.beacon_hz:g}Hz seed={trial.seed} {row.get('status')}"
        )
        self._stream.write(("\r" + line + "\x1b[K") if self._tty else line + "\n")
        self._stream.flush()

    def close(self) -> None:
        if self._tty:
            self._stream.write("\n")
            self._stream.flush()


def _fmt_duration(seconds: float) -> str:
    seconds = max(0, round(seconds))
    hours, rest = divmod(seconds, 3600)
    minutes, secs = divmod(rest, 60)
    return f"{hours}h{minutes:02d}m{secs:02d}s" if hours else f"{minutes}m{secs:02d}s"


def _cell(stat: tuple[float, float, int] | None) -> str:
    if stat is None or stat[2] == 0:
        return "—"
    mean, half, _ = stat
    return f"{mean:.3g}" if math.isnan(half) else f"{mean:.3g} ± {half:.2g}"


def _table_metrics(stats: Sequence[SettingStats]) -> list[str]:
    present = {m for s in stats for m in s.metrics}
    jitter = sorted(m for m in present if "jitter" in m)
    return [m for m in (*KEY_METRICS, *jitter) if m in present]


def write_markdown(
    path: Path,
    stats: Sequence[SettingStats],
    rows: Sequence[dict],
    *,
    title: str,
    wall_s: float,
    command: str | None = None,
) -> None:
    """``trials.md``: mean ± 95 % CI (Student t over seeds) per setting, then the goal checks."""
    metrics = _table_metrics(stats)
    statuses = {
        s: sum(1 for r in rows if r.get("status") == s) for s in ("ok", "crashed", "timeout")
    }
    lines = [
        f"# Trials: {title}",
        "",
        f"{len(rows)} runs: {statuses['ok']} ok, {statuses['crashed']} crashed, "
        f"{statuses['timeout']} timed out; this invocation took {_fmt_duration(wall_s)}, the runs "
        f"themselves {_fmt_duration(sum(float(r.get('wall_s') or 0.0) for r in rows))} "
        "(summed, reused runs included). "
        "Cells are mean ± 95 % confidence half-width (Student t over the seeds; no ± with one "
        "run). Burst 1 is Bernoulli loss, > 1 Gilbert-Elliott with that mean burst.",
        "",
        *([f"Command: `{command}`", ""] if command else []),
        "| " + " | ".join(["loss", "burst", "beacon Hz", "ok/runs", *metrics]) + " |",
        "|---:|---:|---:|---:|" + "---:|" * len(metrics),
    ]
    for s in stats:
        cells = [f"{s.loss:g}", f"{s.burst:g}", f"{s.beacon_hz:g}", f"{s.ok}/{s.runs}"]
        cells += [_cell(s.metrics.get(m)) for m in metrics]
        lines.append("| " + " | ".join(cells) + " |")
    checks = goal_checks(stats)
    if checks:
        lines += ["", "## Goals at 20 % loss", "", "| setting | check | value | goal | |"]
        lines.append("|---|---|---:|---|---|")
        for c in checks:
            verdict = "pass" if c["pass"] else "**FAIL**"
            lines.append(
                f"| {c['setting']} | {c['check']} | {c['value']:.3g} | {c['target']} | {verdict} |"
            )
    failed = [r for r in rows if r.get("status") != "ok"]
    if failed:
        lines += ["", "## Failed runs", ""]
        for r in failed:
            lines.append(
                f"- loss {r['loss']:g}, burst {r['burst']:g}, beacon {r['beacon_hz']:g} Hz, "
                f"seed {int(r['seed'])}: {r['status']} {r.get('message', '')}".rstrip()
            )
    path.write_text("\n".join(lines) + "\n")


def _line_points(
    stats: Sequence[SettingStats], metric: str, rate: float, burst: float
) -> list[SettingStats]:
    """The settings on one plotted line, by loss; the 0 % point is shared by every burst."""
    points = [s for s in stats if s.beacon_hz == rate and (s.burst == burst or s.loss == 0.0)]
    points = [s for s in points if metric in s.metrics and s.metrics[metric][2] > 0]
    return sorted(points, key=lambda s: s.loss)


#: name suffix -> unit shown on a plot's axis
_UNITS = (
    ("_ms", "ms"),
    ("_m", "m"),
    ("_deg", "deg"),
    ("_gsd", "GSD"),
    ("_norm", "ratio"),
)


def axis_label(metric: str) -> str:
    """A readable axis label with the unit the metric's name carries, e.g. ``formation rms (m)``."""
    for suffix, unit in _UNITS:
        if metric.endswith(suffix):
            return f"{metric[: -len(suffix)].replace('_', ' ')} ({unit})"
        if f"{suffix}_" in metric:
            head, tail = metric.split(f"{suffix}_", 1)
            return f"{head.replace('_', ' ')} {tail.replace('_', ' ')} ({unit})"
    if metric.endswith("iou"):
        return f"{metric.replace('_', ' ')} (0-1)"
    return metric.replace("_", " ")


def write_plots(out_dir: Path, stats: Sequence[SettingStats]) -> list[Path]:
    """One PNG per figure against loss, one line per (beacon rate, burst), 95 % CI error bars.

    The 0 % point (run once, with burst 1) starts every burst's line.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    present = {m for s in stats for m in s.metrics}
    metrics = [m for m in PLOT_METRICS if m in present]
    metrics += sorted(m for m in present if "jitter" in m and m not in metrics)
    bursts = sorted({s.burst for s in stats if s.loss > 0} or {1.0})
    rates = sorted({s.beacon_hz for s in stats})
    written = []
    for metric in metrics:
        fig, ax = plt.subplots(figsize=(6.4, 4.2), dpi=100)
        lines = [(i, rate, burst) for i, rate in enumerate(rates) for burst in bursts]
        for line_index, (rate_index, rate, burst) in enumerate(lines):
            points = _line_points(stats, metric, rate, burst)
            if not points:
                continue
            # dodge the lines sideways a little so that their error bars stay apart
            dodge = 0.12 * (line_index - (len(lines) - 1) / 2)
            mean_half = [s.metrics[metric][:2] for s in points]
            model = "Bernoulli" if burst <= 1 else f"GE burst {burst:g}"
            ax.errorbar(
                [100 * s.loss + dodge for s in points],
                [mean for mean, _ in mean_half],
                yerr=[0.0 if math.isnan(half) else half for _, half in mean_half],
                color=f"C{rate_index}",
                marker="o" if burst <= 1 else "s",
                capsize=3,
                linestyle="-" if burst <= 1 else "--",
                label=f"beacon {rate:g} Hz, {model}",
            )
        ax.set_xlabel("link loss (%)")
        ax.set_ylabel(axis_label(metric))
        ax.ticklabel_format(axis="y", useOffset=False)  # an offset axis hides the values
        ax.set_title(f"{metric} against loss (mean ± 95 % CI)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        path = out_dir / f"{metric}.png"
        fig.savefig(path)
        plt.close(fig)
        written.append(path)
    return written
