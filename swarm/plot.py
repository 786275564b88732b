"""tracks.png: every UAV's track over the final fire, the truth perimeter, and the leader's
last perimeter picture (matplotlib with the Agg backend: no display needed)."""

from __future__ import annotations

import numpy as np

from swarm.tracks import tracks_by_agent

__all__ = ["plot_coverage", "plot_tracks"]


def plot_tracks(path, truth_records: list[dict], world, summary: dict | None = None) -> None:
    """Tracks over the final fire: truth perimeter, each UAV's path, the leader's last picture."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tracks = tracks_by_agent(truth_records)
    fig, ax = plt.subplots(figsize=(8, 8), dpi=110)
    t_end = max((tr["t"][-1] for tr in tracks.values()), default=0.0)
    if world is not None:
        for k, p in enumerate(world.truth_polygons_m(t_end)):
            q = np.vstack([p, p[:1]])
            ax.fill(
                q[:, 0],
                q[:, 1],
                color="#f4a582",
                alpha=0.5,
                label="fire (truth)" if k == 0 else None,
            )
            ax.plot(
                q[:, 0],
                q[:, 1],
                color="#b2182b",
                lw=1.2,
                label="truth perimeter" if k == 0 else None,
            )
    cmap = plt.get_cmap("tab10")
    last_leader_perimeter = None
    for i, tr in sorted(tracks.items()):
        xy = tr["xyz"]
        ax.plot(xy[:, 0], xy[:, 1], color=cmap(i % 10), lw=1.0, label=f"UAV {i}")
        ax.plot(xy[-1, 0], xy[-1, 1], "o", color=cmap(i % 10), ms=4)
        for r in tr["records"]:
            newer = last_leader_perimeter is None or r["t_s"] >= last_leader_perimeter[0]
            if r.get("role") == "leader" and r.get("perimeter") and newer:
                last_leader_perimeter = (r["t_s"], r["perimeter"])
    if last_leader_perimeter is not None:
        for k, p in enumerate(last_leader_perimeter[1]["polylines_m"]):
            q = np.asarray(p).reshape(-1, 2)
            if len(q):
                q = np.vstack([q, q[:1]])
                ax.plot(
                    q[:, 0],
                    q[:, 1],
                    "k--",
                    lw=1.2,
                    label="leader's last perimeter" if k == 0 else None,
                )
    ax.set_aspect("equal")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    title = "Emberline mission"
    if summary:
        title += f" — {summary.get('scenario')} seed {summary.get('seed')}"
    ax.set_title(title)
    ax.legend(loc="best", fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def plot_coverage(path, fire_map: dict) -> None:
    """coverage.png: the fraction of the true perimeter the fire map saw within the last 2 and
    5 minutes, against mission time (the paper's intersection–merge coverage)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    series = np.asarray(fire_map.get("coverage_series") or [], dtype=float).reshape(-1, 3)
    fig, ax = plt.subplots(figsize=(7, 3.6), dpi=110)
    if len(series):
        ax.plot(series[:, 0], 100 * series[:, 1], label="seen within the last 2 min")
        ax.plot(series[:, 0], 100 * series[:, 2], label="seen within the last 5 min", ls="--")
    ax.set_xlabel("mission time (s)")
    ax.set_ylabel("true perimeter covered (%)")
    ax.set_ylim(0, 105)
    iou = fire_map.get("fire_map_iou")
    laps = fire_map.get("laps")
    ax.set_title(
        "fire map coverage"
        + ("" if iou is None else f": map IoU {iou:.2f} at the end")
        + ("" if laps is None else f", {laps:.2f} laps")
    )
    ax.grid(alpha=0.3)
    if len(series):
        ax.legend(loc="lower right")
    else:
        ax.text(0.5, 0.5, "no coverage sample (a mission shorter than 5 s)", ha="center",
                transform=ax.transAxes)  # fmt: skip
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
