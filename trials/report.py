"""``trials.md`` (mean ± 95 % CI per setting, and the goals) and the PNG plots against loss."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

from trials.grid import KEY_METRICS
from trials.progress import fmt_duration
from trials.stats import SettingStats, goal_checks, status_counts

__all__ = ["PLOT_METRICS", "axis_label", "write_markdown", "write_plots"]

#: Figures plotted against loss (plus every figure whose name mentions jitter).
PLOT_METRICS: tuple[str, ...] = (
    "formation_rms_m",
    "guidance_age_ms_p95",
    "perimeter_iou",
    "path_length_norm",
    "min_separation_m",
)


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
    lines = [
        f"# Trials: {title}",
        "",
        f"{len(rows)} runs: {status_counts(rows)}; this invocation took {fmt_duration(wall_s)}, "
        "the runs "
        f"themselves {fmt_duration(sum(float(r.get('wall_s') or 0.0) for r in rows))} "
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


#: The figures a person reads, in words with their units.
FIGURE_WORDS: dict[str, str] = {
    "formation_rms_m": "formation error, RMS (m)",
    "min_separation_m": "closest approach between two UAVs (m)",
    "min_horizontal_separation_m": "closest horizontal approach between two UAVs (m)",
    "perimeter_iou": "perimeter IoU against the truth (0-1)",
    "guidance_age_ms_p95": "guidance age, 95th percentile (ms)",
    "path_length_norm": "path length per UAV / perimeter length",
    "handovers": "leader handovers (count)",
    "boundary_jitter_m": "boundary jitter (m)",
}


def axis_label(metric: str) -> str:
    """A readable axis label with the unit the metric's name carries, e.g. ``formation error,
    RMS (m)`` (the words of :data:`FIGURE_WORDS` where it has them)."""
    if metric in FIGURE_WORDS:
        return FIGURE_WORDS[metric]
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
        words = axis_label(metric)
        ax.set_title(
            f"{words[0].upper()}{words[1:]} against link loss\n(mean ± 95 % CI over seeds)"
        )
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        path = out_dir / f"{metric}.png"
        fig.savefig(path)
        plt.close(fig)
        written.append(path)
    return written
