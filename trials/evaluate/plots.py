"""The report's PNG plots, each drawn from one or two tables' unrounded figures."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from trials.evaluate import embedded, power
from trials.evaluate.tables import Table

__all__ = ["PLOTS", "write_plots"]

#: file stem -> caption (the report shows them in this order, beside their section).
PLOTS: dict[str, str] = {
    "iou_time": "IoU over time per scenario (mean and CI band over seeds)",
    "ingress": "Formation RMS and perimeter IoU against ingress speed",
    "power": "Battery power and endurance of the modelled airframe against speed",
    "ablations": "Ablations in flight: perimeter IoU and Guidance bytes per mode",
    "baselines": "Baselines: path per UAV against heading jitter (error bars: CI)",
    "beacon_loss": "Heading jitter and perimeter IoU per link, one line per beacon rate",
    "eps_gsd": "Bytes per message against corner Hausdorff distance; the knee marked",
    "smoke": "RGB support and IoU against smoke density, one line per scene contrast",
    "budget": "Per-frame latency here and scaled to a Cortex-A76 SoC, against the target",
}


def _v(s: dict, k: str) -> float:
    x = s.get(k)
    return np.nan if x is None else float(x)


def _err(s: dict, k: str) -> float:
    x = s.get(f"{k}_ci")
    return 0.0 if x is None else float(x)


def _legend(ax, **kw) -> None:
    if ax.get_legend_handles_labels()[0]:
        ax.legend(**kw)


def _fig(n: int = 1):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, n, figsize=(5.2 * n, 3.6), squeeze=False)
    return plt, fig, axes[0]


def _iou_time(t, ax):
    rows = t["iou_time"].stats
    for name in dict.fromkeys(s["scenario"] for s in rows):
        pts = [s for s in rows if s["scenario"] == name]
        x = np.array([s["t_s"] for s in pts], float)
        y = np.array([_v(s, "iou") for s in pts])
        e = np.array([_err(s, "iou") for s in pts])
        ax[0].plot(x, y, marker=".", label=name)
        ax[0].fill_between(x, y - e, y + e, alpha=0.15)
    ax[0].set(xlabel="mission time (s)", ylabel="perimeter IoU")
    _legend(ax[0], fontsize=7)


def _ingress(t, ax):
    rows = sorted(t["ingress"].stats, key=lambda s: s["speed_mps"])
    x = [s["speed_mps"] for s in rows]
    for a, m, label in (
        (ax[0], "formation_rms_m", "formation RMS (m)"),
        (ax[1], "perimeter_iou", "perimeter IoU"),
    ):
        a.errorbar(x, [_v(s, m) for s in rows], yerr=[_err(s, m) for s in rows], marker="o")
        a.set(xlabel="ingress speed (m/s)", ylabel=label)


def _power(t, ax):
    af = power.Airframe()
    rows = sorted(t["power"].stats, key=lambda s: s["speed_mps"])
    cores = np.nanmean([_v(s, "soc_cores") for s in rows]) if rows else 0.0
    cores = 0.0 if not np.isfinite(cores) else cores
    v = np.linspace(0.0, 22.0, 45)
    e = [power.endurance(af, float(x), cores) for x in v]
    ax[0].plot(v, [x["total_W"] for x in e], label="total")
    ax[0].plot(v, [x["rotor_W"] / af.eta_motor for x in e], label="rotors")
    ax[0].set(xlabel="speed (m/s)", ylabel="battery power (W)")
    _legend(ax[0], fontsize=7)
    ax[1].plot(v, [x["endurance_min"] for x in e])
    ax[1].scatter(
        [s["speed_mps"] for s in rows],
        [_v(s, "endurance_min") for s in rows],
        color="C3",
        zorder=3,
        label="evaluated speeds",
    )
    ax[1].set(xlabel="speed (m/s)", ylabel="endurance (min)")
    _legend(ax[1], fontsize=7)


def _bars(ax, rows, label_key, metric, ylabel):
    names = [str(s[label_key]) for s in rows]
    ax.bar(
        range(len(rows)),
        [_v(s, metric) for s in rows],
        yerr=[_err(s, metric) for s in rows],
        capsize=3,
    )
    ax.set_xticks(range(len(rows)), names, rotation=30, ha="right", fontsize=7)
    ax.set(ylabel=ylabel)


def _ablations(t, ax):
    rows = t["ablations"].stats
    _bars(ax[0], rows, "pipeline_mode", "perimeter_iou", "perimeter IoU")
    _bars(ax[1], rows, "pipeline_mode", "guidance_bytes_p50", "Guidance bytes (median)")


def _baselines(t, ax):
    for s in t["baselines"].stats:
        ax[0].errorbar(
            _v(s, "heading_jitter_deg"),
            _v(s, "path_per_uav_m"),
            xerr=_err(s, "heading_jitter_deg"),
            yerr=_err(s, "path_per_uav_m"),
            marker="o",
            label=s["baseline"],
        )
    ax[0].set(xlabel="heading jitter (deg)", ylabel="path per UAV (m)")
    _legend(ax[0], fontsize=7)


def _beacon_loss(t, ax):
    rows = t["beacon_loss"].stats
    links = list(dict.fromkeys(s["link"] for s in rows))
    for rate in dict.fromkeys(s["beacon_hz"] for s in rows):
        pts = {s["link"]: s for s in rows if s["beacon_hz"] == rate}
        for a, m in ((ax[0], "heading_jitter_deg"), (ax[1], "perimeter_iou")):
            a.errorbar(
                range(len(links)),
                [_v(pts.get(k, {}), m) for k in links],
                yerr=[_err(pts.get(k, {}), m) for k in links],
                marker="o",
                label=f"beacon {rate:g} Hz",
            )
    for a, label in ((ax[0], "heading jitter (deg)"), (ax[1], "perimeter IoU")):
        a.set_xticks(range(len(links)), links, rotation=20, ha="right", fontsize=7)
        a.set(ylabel=label)
        _legend(a, fontsize=7)


def _eps_gsd(t, ax):
    rows, knees = t["rdp"].stats, {s["altitude_m"]: s for s in t["rdp_knee"].stats}
    for i, alt in enumerate(dict.fromkeys(s["altitude_m"] for s in rows)):
        pts = sorted((s for s in rows if s["altitude_m"] == alt), key=lambda s: s["k"])
        x = [_v(s, "corner_hausdorff_gsd") for s in pts]
        y = [_v(s, "bytes") for s in pts]
        ax[0].plot(x, y, marker=".", color=f"C{i}", label=f"{alt:g} m")
        for s, xx, yy in zip(pts, x, y, strict=True):
            ax[0].annotate(f"k={s['k']:g}", (xx, yy), fontsize=6, alpha=0.7)
        k = knees.get(alt)
        if k is not None:
            ax[0].scatter(
                [_v(k, "corner_hausdorff_gsd")],
                [_v(k, "bytes")],
                s=140,
                facecolors="none",
                edgecolors=f"C{i}",
                linewidths=2,
                zorder=3,
            )
    ax[0].set(
        xlabel="corner Hausdorff distance (GSD)",
        ylabel="Guidance bytes per message",
        title="circled: the knee",
    )
    _legend(ax[0], fontsize=7, title="altitude")


def _smoke(t, ax):
    rows = t["smoke"].stats
    for c in dict.fromkeys(s["texture_contrast"] for s in rows):
        pts = sorted(
            (s for s in rows if s["texture_contrast"] == c), key=lambda s: s["smoke_density"]
        )
        x = [s["smoke_density"] for s in pts]
        for a, m in ((ax[0], "rgb_support"), (ax[1], "iou")):
            a.errorbar(
                x,
                [_v(s, m) for s in pts],
                yerr=[_err(s, m) for s in pts],
                marker="o",
                label=f"contrast {c:g}",
            )
    ax[0].set(xlabel="smoke density", ylabel="boundary samples from RGB")
    ax[1].set(xlabel="smoke density", ylabel="IoU")
    _legend(ax[0], fontsize=7)


def _budget(t, ax):
    rows = t["budget"].stats
    x = np.arange(len(rows))
    ax[0].bar(x - 0.2, [_v(s, "frame_ms_p50") for s in rows], 0.4, label="p50")
    ax[0].bar(x + 0.2, [_v(s, "frame_ms_p95") for s in rows], 0.4, label="p95")
    ax[0].axhline(embedded.PAPER_LOOP_MS, color="C3", linestyle="--", label="paper's target")
    ax[0].set_xticks(x, [s["platform"] for s in rows], rotation=15, ha="right", fontsize=7)
    ax[0].set(ylabel="ms per frame")
    _legend(ax[0], fontsize=7)


_DRAW = {
    "iou_time": (_iou_time, 1),
    "ingress": (_ingress, 2),
    "power": (_power, 2),
    "ablations": (_ablations, 2),
    "baselines": (_baselines, 1),
    "beacon_loss": (_beacon_loss, 2),
    "eps_gsd": (_eps_gsd, 1),
    "smoke": (_smoke, 2),
    "budget": (_budget, 1),
}


def write_plots(out_dir: Path, tables: dict[str, Table]) -> list[str]:
    """Draw every plot into ``out_dir``; returns the file names written."""
    written = []
    for stem in PLOTS:
        draw, n = _DRAW[stem]
        plt, fig, axes = _fig(n)
        try:
            draw(tables, axes)
            fig.tight_layout()
            fig.savefig(Path(out_dir) / f"{stem}.png", dpi=90)
            written.append(f"{stem}.png")
        finally:
            plt.close(fig)
    return written
