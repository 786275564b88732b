"""tracks.png: every UAV's track over the final fire, the truth perimeter, and the leader's
last fire outline (matplotlib with the Agg backend: no display needed).

The picture tells the mission's story: where each UAV started (hollow circle) and how it ended
(dot: last position, cross: killed, square: stopped early), the kill and the handover, each
change of flight mode, and the stretches flown without a good GNSS fix (dashed: degraded,
dotted: lost, so the position came from dead reckoning). The axes are cropped to the tracks
and the leader's outline; an interrupted run says so in the title.
"""

from __future__ import annotations

import textwrap

import numpy as np

from swarm.tracks import tracks_by_agent

__all__ = ["TRUTH_COLOUR", "UAV_COLOURS", "plot_coverage", "plot_tracks", "tracks_figure"]

#: The truth perimeter is black: no UAV colour below comes near it.
TRUTH_COLOUR = "#000000"
#: Okabe & Ito's colour-blind-safe palette without its black (the truth) and yellow (unreadable
#: on white); cycled when there are more UAVs.
UAV_COLOURS = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#56B4E9", "#E69F00")
FIRE_FILL_COLOUR = "#fde3c8"
#: Track line style per GNSS status of the truth record (0 nominal, 1 degraded, 2 lost).
GNSS_LINESTYLES = {0: "-", 1: (0, (5, 2)), 2: (0, (1, 1.5))}
GNSS_LABELS = {
    0: "GNSS nominal",
    1: "GNSS degraded (multipath)",
    2: "GNSS lost: dead reckoning",
}
#: End-of-track markers by how the UAV ended the mission.
END_MARKERS = {"alive": "o", "killed": "X", "stopped": "s"}
END_LABELS = {
    "alive": "end: last position",
    "killed": "end: killed",
    "stopped": "end: stopped early",
}
#: Marker where a UAV enters a flight mode (agents.statemachine modes).
MODE_MARKERS = {"NOMINAL": "^", "DEGRADED": "v", "HANDOVER": "D", "AVOID": "P", "SAFE_HOLD": "h"}
#: Crop margin around the data: this fraction of its larger span, at least MIN_MARGIN_M.
MARGIN_FRACTION = 0.06
MIN_MARGIN_M = 8.0
#: Figure widths: the map, and the column beside it with the legend and the notes, inches.
MAP_WIDTH_IN = 7.0
SIDE_WIDTH_IN = 3.0
NOTE_WIDTH_CHARS = 48
#: Kill and handover labels: readable over tracks, tied to their point by a thin line.
ANNOTATION_STYLE = {
    "fontsize": 7,
    "bbox": {"boxstyle": "round,pad=0.2", "fc": "white", "ec": "grey", "alpha": 0.85},
    "arrowprops": {"arrowstyle": "-", "lw": 0.6},
}


def plot_tracks(path, truth_records: list[dict], world, summary: dict | None = None) -> None:
    """Write tracks.png (see :func:`tracks_figure`) to ``path``."""
    fig = tracks_figure(truth_records, world, summary)
    import matplotlib.pyplot as plt  # after tracks_figure chose the Agg backend

    fig.savefig(path)
    plt.close(fig)


def tracks_figure(truth_records: list[dict], world, summary: dict | None = None):
    """The tracks picture as a matplotlib Figure (world None: no fire drawn)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    summary = summary or {}
    tracks = tracks_by_agent(truth_records)
    t_end_s = max((tr["t"][-1] for tr in tracks.values()), default=0.0)
    outline = _leader_last_outline(tracks)
    extent = _data_extent_m(tracks, outline)
    fig, (ax, side) = plt.subplots(
        1,
        2,
        figsize=_figsize_in(extent),
        dpi=110,
        layout="constrained",
        gridspec_kw={"width_ratios": (MAP_WIDTH_IN, SIDE_WIDTH_IN)},
    )
    if world is not None:
        _draw_fire(ax, world, t_end_s)
    fates = _fates(tracks, summary)
    for i, tr in sorted(tracks.items()):
        _draw_track(ax, i, tr, _uav_colour(i), fates[i])
    if outline is not None:
        _draw_outline(ax, outline, _uav_colour(outline[0]))
    _mark_kill(ax, tracks, summary.get("kill"))
    for h in summary.get("handovers") or []:
        _mark_handover(ax, tracks, h)
    if extent is not None:
        _crop(ax, extent)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_title(_title(summary, tracks))
    _side_panel(side, ax, tracks, set(fates.values()), _notes(tracks, outline))
    return fig


def _uav_colour(i: int) -> str:
    return UAV_COLOURS[i % len(UAV_COLOURS)]


def _fates(tracks, summary: dict) -> dict[int, str]:
    """How each UAV ended: "killed", "stopped" (the summary's final_role) or "alive"."""
    final = {a["id"]: a.get("final_role") for a in summary.get("agents") or []}
    return {i: final[i] if final.get(i) in ("killed", "stopped") else "alive" for i in tracks}


def _draw_fire(ax, world, t_s: float) -> None:
    for k, p in enumerate(world.truth_polygons_m(t_s)):
        q = np.vstack([p, p[:1]])
        first = k == 0
        ax.fill(q[:, 0], q[:, 1], color=FIRE_FILL_COLOUR, label="fire (truth)" if first else None)
        ax.plot(
            q[:, 0],
            q[:, 1],
            color=TRUTH_COLOUR,
            lw=1.6,
            label=f"truth perimeter at {t_s:.0f} s" if first else None,
        )


def _gnss_runs(status: np.ndarray) -> list[tuple[int, int, int]]:
    """``(first, last, status)`` index ranges of equal GNSS status; consecutive runs share
    their boundary sample so the drawn track has no gap."""
    cuts = np.flatnonzero(np.diff(status)) + 1
    starts = np.concatenate([[0], cuts])
    ends = np.concatenate([cuts, [len(status) - 1]])
    return [(int(a), int(b), int(status[a])) for a, b in zip(starts, ends, strict=True)]


def _draw_track(ax, i: int, tr: dict, colour: str, fate: str) -> None:
    xy = tr["xyz"][:, :2]
    status = np.array([int(r.get("gnss", 0)) for r in tr["records"]])
    for first, last, s in _gnss_runs(status):
        seg = xy[first : last + 1]
        ax.plot(seg[:, 0], seg[:, 1], color=colour, lw=1.4, ls=GNSS_LINESTYLES.get(s, ":"))
    ax.plot([], [], color=colour, lw=2.5, label=f"UAV {i}: {_role_story(tr)}")
    ax.plot(*xy[0], "o", mfc="white", mec=colour, mew=1.5, ms=7)
    ax.plot(*xy[-1], END_MARKERS[fate], color=colour, mec="black", mew=0.6, ms=8)
    for k, mode in _mode_changes(tr):
        ax.plot(*xy[k], MODE_MARKERS.get(mode, "d"), color=colour, mec="black", mew=0.5, ms=6)


def _role_story(tr: dict) -> str:
    """The roles a UAV held, in order, e.g. "follower → leader"."""
    roles = [r.get("role") for r in tr["records"]]
    held = [r for k, r in enumerate(roles) if r and (k == 0 or r != roles[k - 1])]
    return " → ".join(held)


def _mode_changes(tr: dict) -> list[tuple[int, str]]:
    """``(record index, new mode)`` wherever the recorded flight mode changes."""
    modes = [r.get("mode") for r in tr["records"]]
    return [(k, m) for k, m in enumerate(modes) if k and m != modes[k - 1]]


def _position_at(tr: dict, t_s: float) -> np.ndarray:
    return np.array([np.interp(t_s, tr["t"], tr["xyz"][:, j]) for j in (0, 1)])


def _mark_kill(ax, tracks, kill: dict | None) -> None:
    if not kill or kill.get("agent") not in tracks:
        return
    xy = tracks[kill["agent"]]["xyz"][-1, :2]
    ax.annotate(
        f"UAV {kill['agent']} killed\nt = {kill['t_s']:.1f} s",
        xy,
        xytext=(-30, 30),  # up-left; the handover's label goes down-right
        textcoords="offset points",
        ha="right",
        **ANNOTATION_STYLE,
    )


def _mark_handover(ax, tracks, handover: dict) -> None:
    new = handover.get("new")
    if new not in tracks:
        return
    xy = _position_at(tracks[new], handover["t_s"])
    ax.plot(*xy, "*", color="gold", mec="black", mew=0.7, ms=14, zorder=5)
    ax.annotate(
        f"handover UAV {handover.get('old')} → {new}\nt = {handover['t_s']:.1f} s",
        xy,
        xytext=(14, -30),
        textcoords="offset points",
        **ANNOTATION_STYLE,
    )


def _leader_last_outline(tracks) -> tuple[int, dict, dict] | None:
    """``(leader id, truth record, perimeter)`` of the newest perimeter a leader recorded."""
    found = [
        (r["t_s"], i, r)
        for i, tr in tracks.items()
        for r in tr["records"]
        if r.get("role") == "leader" and r.get("perimeter")
    ]
    if not found:
        return None
    _t, i, rec = max(found, key=lambda f: (f[0], f[1]))
    return i, rec, rec["perimeter"]


def _outline_polylines(perimeter: dict) -> list[np.ndarray]:
    closed = perimeter.get("closed") or []
    out = []
    for k, p in enumerate(perimeter["polylines_m"]):
        q = np.asarray(p, dtype=float).reshape(-1, 2)
        if len(q) and (closed[k] if k < len(closed) else True):
            q = np.vstack([q, q[:1]])
        if len(q):
            out.append(q)
    return out


def _draw_outline(ax, outline, colour: str) -> None:
    i, rec, perimeter = outline
    for k, q in enumerate(_outline_polylines(perimeter)):
        label = f"UAV {i}'s last fire outline ({rec['t_s']:.0f} s), in its view" if k == 0 else None
        ax.plot(q[:, 0], q[:, 1], color=colour, ls="--", lw=1.4, label=label)
    fp = perimeter.get("footprint_m")
    if fp is not None:
        q = np.vstack([fp, fp[:1]])
        ax.plot(q[:, 0], q[:, 1], color="grey", lw=0.8, ls="-.", label="its camera view")


def _data_extent_m(tracks, outline) -> np.ndarray | None:
    """``[[x0, y0], [x1, y1]]`` around the tracks and the leader's outline, m."""
    pts = [tr["xyz"][:, :2] for tr in tracks.values()]
    if outline is not None:
        pts += _outline_polylines(outline[2])
        if outline[2].get("footprint_m") is not None:
            pts.append(np.asarray(outline[2]["footprint_m"], dtype=float))
    if not pts:
        return None
    allp = np.vstack(pts)
    return np.array([allp.min(axis=0), allp.max(axis=0)])


def _crop(ax, extent: np.ndarray) -> None:
    span = extent[1] - extent[0]
    margin = max(MIN_MARGIN_M, MARGIN_FRACTION * float(span.max()))
    ax.set_xlim(extent[0, 0] - margin, extent[1, 0] + margin)
    ax.set_ylim(extent[0, 1] - margin, extent[1, 1] + margin)


def _figsize_in(extent: np.ndarray | None) -> tuple[float, float]:
    """Figure size that fits the data's aspect, with a column for the legend and notes."""
    if extent is None:
        return MAP_WIDTH_IN + SIDE_WIDTH_IN, MAP_WIDTH_IN
    dx, dy = np.maximum(extent[1] - extent[0], 1.0)
    return MAP_WIDTH_IN + SIDE_WIDTH_IN, float(np.clip(MAP_WIDTH_IN * dy / dx + 0.8, 5.5, 10.0))


def _title(summary: dict, tracks) -> str:
    t0 = min((tr["t"][0] for tr in tracks.values()), default=0.0)
    t1 = max((tr["t"][-1] for tr in tracks.values()), default=0.0)
    title = f"Emberline mission: {summary.get('scenario', '?')}, seed {summary.get('seed', '?')}"
    title += f", {len(tracks)} UAVs, t = {t0:.0f}–{t1:.0f} s"
    if summary.get("interrupted_at_s") is not None:
        title += f"\nINTERRUPTED at t = {summary['interrupted_at_s']:.1f} s: tracks end there"
    return title


def _side_panel(side, ax, tracks, fates: set[str], notes: list[str]) -> None:
    """The legend of every mark on the map ``ax``, and the notes below it."""
    side.set_axis_off()
    handles = _legend_handles(ax, tracks, fates)
    side.legend(handles=handles, loc="upper left", fontsize=7, borderaxespad=0.0)
    side.text(0.0, 0.0, "\n\n".join(notes), va="bottom", fontsize=7, transform=side.transAxes)


def _legend_handles(ax, tracks, fates: set[str]) -> list:
    from matplotlib.lines import Line2D

    def marker(m, label, **kw):
        return Line2D([], [], ls="", marker=m, color="grey", mec="black", label=label, **kw)

    statuses = {int(r.get("gnss", 0)) for tr in tracks.values() for r in tr["records"]}
    extra = [marker("o", "start", mfc="white", mew=1.5, ms=7)]
    extra += [marker(END_MARKERS[f], END_LABELS[f], ms=8) for f in END_MARKERS if f in fates]
    modes = {m for tr in tracks.values() for _k, m in _mode_changes(tr)}
    extra += [marker(MODE_MARKERS.get(m, "d"), f"enters {m} mode", ms=6) for m in sorted(modes)]
    extra.append(marker("*", "handover (new leader)", mfc="gold", ms=12))
    extra += [
        Line2D([], [], color="grey", lw=1.4, ls=GNSS_LINESTYLES[s], label=GNSS_LABELS[s])
        for s in sorted(statuses)
        if s in GNSS_LINESTYLES
    ]
    return ax.get_legend_handles_labels()[0] + extra


def _notes(tracks, outline) -> list[str]:
    """Plain-language notes: the GNSS stretches and what they do to the drawn positions."""
    notes = []
    for status, word in ((1, "degraded"), (2, "lost")):
        spans = _status_spans_s(tracks, status)
        if spans:
            when = ", ".join(f"{a:.0f}–{b:.0f} s" for a, b in spans)
            err = max(
                r.get("nav_err_m", 0.0)
                for tr in tracks.values()
                for r in tr["records"]
                if r.get("gnss") == status
            )
            notes.append(f"GNSS {word} {when}: navigation error up to {err:.1f} m.")
    if _status_spans_s(tracks, 2):
        notes.append(
            "Dotted stretches were flown on dead reckoning (IMU only): the UAV believed it was "
            "elsewhere; the lines show where it truly flew."
        )
    if outline is not None:
        i, rec, _ = outline
        notes.append(
            f"UAV {i} placed its fire outline with its own position estimate, so the outline "
            f"is shifted from the truth by its navigation error ({rec.get('nav_err_m', 0.0):.1f} "
            f"m at {rec['t_s']:.0f} s)."
        )
    return [textwrap.fill(n, NOTE_WIDTH_CHARS) for n in notes]


def _status_spans_s(tracks, status: int) -> list[tuple[float, float]]:
    """Mission-time spans in which any UAV recorded this GNSS status, merged, s."""
    spans = []
    for tr in tracks.values():
        st = np.array([int(r.get("gnss", 0)) for r in tr["records"]])
        spans += [(tr["t"][a], tr["t"][b]) for a, b, s in _gnss_runs(st) if s == status]
    merged: list[list[float]] = []
    for a, b in sorted(spans):
        if merged and a <= merged[-1][1] + 0.5:
            merged[-1][1] = max(merged[-1][1], b)
        else:
            merged.append([a, b])
    return [(a, b) for a, b in merged]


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
