"""tracks.png tells its story: a legend for every mark, a palette that never looks like the truth,
kill / handover / mode / GNSS marks, axes cropped to the data, an interrupted run said so."""

from __future__ import annotations

import matplotlib.colors as mcolors
import numpy as np
import pytest

from swarm.plot import plot_tracks, tracks_figure

KILL_T_S = 5.0
OUTAGE_S = (3.0, 6.0)  # GNSS lost: dead reckoning


def _records(n_agents: int = 3) -> list[dict]:
    """UAVs flying east in parallel lanes; UAV 0 leads until it is killed, UAV 1 takes over."""
    out = []
    for i in range(n_agents):
        for t in np.arange(0.0, 10.01, 0.2):
            if i == 0 and t > KILL_T_S:
                break
            lost = OUTAGE_S[0] <= t < OUTAGE_S[1]
            leader = (i == 0) or (i == 1 and t >= 5.2)
            out.append(
                {
                    "id": i,
                    "t_s": round(float(t), 3),
                    "x": 10.0 * t,
                    "y": 20.0 * i,
                    "z": 100.0,
                    "yaw": 0.0,
                    "role": "leader" if leader else "follower",
                    "mode": "DEGRADED" if t >= 4.0 else "NOMINAL",
                    "gnss": 2 if lost else 0,
                    "nav_err_m": 3.0 if lost else 0.2,
                }
            )
    return out


def _summary(**extra) -> dict:
    return {
        "scenario": "synthetic",
        "seed": 0,
        "agents": [
            {"id": 0, "final_role": "killed"},
            {"id": 1, "final_role": "leader"},
            {"id": 2, "final_role": "follower"},
        ],
        "handovers": [{"t_s": 5.2, "old": 0, "new": 1, "term": 1}],
        "kill": {"t_s": KILL_T_S, "agent": 0},
        **extra,
    }


class _HugeFire:
    """A fire far bigger than the tracks: cropping must not follow it."""

    def truth_polygons_m(self, t_s):
        return [np.array([[-1000.0, -1000.0], [1000.0, -1000.0], [1000.0, 1000.0]])]


@pytest.fixture
def fig():
    import matplotlib.pyplot as plt

    f = tracks_figure(_records(), _HugeFire(), _summary())
    yield f
    plt.close(f)


def _legend_labels(fig) -> list[str]:
    return [t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().texts]


def test_the_legend_explains_every_mark(fig):
    labels = _legend_labels(fig)
    for want in (
        "truth perimeter",
        "UAV 0: leader",
        "UAV 1: follower → leader",
        "start",
        "end: last position",
        "end: killed",
        "enters DEGRADED mode",
        "handover (new leader)",
        "GNSS lost: dead reckoning",
    ):
        assert any(want in s for s in labels), (want, labels)
    assert not any("stopped" in s for s in labels)  # no UAV stopped early: no such entry


def test_no_uav_colour_looks_like_the_truth_perimeter():
    import matplotlib.pyplot as plt

    f = tracks_figure(_records(12), _HugeFire(), {"agents": []})
    ax = f.axes[0]
    truth = next(ln for ln in ax.lines if ln.get_label().startswith("truth perimeter"))
    uavs = [ln for ln in ax.lines if ln.get_label().startswith("UAV ")]
    assert len(uavs) == 12
    t_rgb = np.array(mcolors.to_rgb(truth.get_color()))
    for ln in uavs:
        assert np.linalg.norm(np.array(mcolors.to_rgb(ln.get_color())) - t_rgb) > 0.5, ln
    plt.close(f)


def test_axes_are_cropped_to_the_tracks_not_the_fire(fig):
    ax = fig.axes[0]
    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    assert -20.0 < x0 < 0.0 and 100.0 < x1 < 120.0  # tracks span x 0..100 m
    assert -20.0 < y0 < 0.0 and 40.0 < y1 < 60.0  # lanes at y 0, 20, 40 m
    assert "east" in ax.get_xlabel() and "(m)" in ax.get_xlabel()
    assert "north" in ax.get_ylabel() and "(m)" in ax.get_ylabel()


def test_dead_reckoning_stretches_are_drawn_differently_and_explained(fig):
    ax = fig.axes[0]
    lane2 = [ln for ln in ax.lines if len(ln.get_xdata()) > 1 and np.all(ln.get_ydata() == 40.0)]
    styles = {
        (float(min(ln.get_xdata())), float(max(ln.get_xdata()))): ln.get_linestyle() for ln in lane2
    }
    assert styles[(0.0, 30.0)] == "-"
    assert styles[(30.0, 60.0)] != "-"  # 3..6 s at 10 m/s, GNSS lost
    notes = " ".join(t.get_text() for t in fig.axes[1].texts)
    assert "dead reckoning" in notes and "3.0 m" in notes


def test_kill_and_handover_are_marked_where_they_happened(fig):
    ax = fig.axes[0]
    texts = {t.get_text(): t.xy for t in ax.texts}
    kill = next(xy for s, xy in texts.items() if "killed" in s)
    handover = next(xy for s, xy in texts.items() if "handover UAV 0 → 1" in s)
    np.testing.assert_allclose(kill, (50.0, 0.0))
    np.testing.assert_allclose(handover, (52.0, 20.0))


def test_an_interrupted_run_says_so_in_the_title():
    import matplotlib.pyplot as plt

    f = tracks_figure(_records(), None, _summary(interrupted_at_s=7.4))
    assert "INTERRUPTED at t = 7.4 s" in f.axes[0].get_title()
    plt.close(f)
    f = tracks_figure(_records(), None, _summary())
    assert "INTERRUPTED" not in f.axes[0].get_title()
    plt.close(f)


def test_plot_tracks_writes_a_png_without_a_world(tmp_path):
    path = tmp_path / "tracks.png"
    plot_tracks(path, _records(), None, _summary())
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
