"""The fire map's figures for a mission: how much of the whole fire the team's views add up to.

A ground station hears every guidance (``ground.picture.TeamPicture``) and merges its views
into one fire map. Against the sim's truth this gives the paper's coverage figures
("intersection–merge"):

* ``fire_map_iou`` — IoU of the map's burned area and the true burned-or-burning ground at the
  end, over the map's raster (cells never seen count as not burned);
* ``coverage_2min`` / ``coverage_5min`` — the fraction of the true perimeter (sampled every
  metre) that the map saw within the last 2 and 5 minutes, at the end; ``coverage_series``
  the same two fractions every ``sample_s`` seconds, for a plot against time;
* ``laps`` — the leader's path length over the true perimeter's length, so that "after one
  lap" can be read off.
"""

from __future__ import annotations

import numpy as np

from ground.picture import TeamPicture

__all__ = ["FireMapObserver", "leader_path_m", "observer_for"]


class FireMapObserver:
    """Feeds a ground picture with what a ground station hears and measures it against truth.

    Parameters
    ----------
    world : sim.World (its ``truth_polygons_m`` and ``fire_state``).
    key : the swarm's codec key (None: frames are not authenticated).
    sample_s : period of the coverage series, mission seconds.
    """

    def __init__(self, world, key=None, *, sample_s: float = 5.0, cell_m: float = 1.0) -> None:
        self.world = world
        self.picture = TeamPicture(key, map_cell_m=cell_m)
        self.sample_s = sample_s
        self.series: list[list[float]] = []
        self._next_s = sample_s

    def offer(self, key: str, sender: int, payload: bytes, t_s: float) -> None:
        """One radio payload heard at mission time ``t_s`` (the mission clock: no offset)."""
        if key == "guidance" or key.startswith("state/"):
            self.picture.offer(key, sender, payload, t_s)
        while t_s >= self._next_s:
            self.series.append([round(self._next_s, 1), *self._coverage(self._next_s)])
            self._next_s += self.sample_s

    def _perimeter_samples(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        xs, ys = [], []
        for ring in self.world.truth_polygons_m(t_s):
            closed = np.vstack([ring, ring[:1]])
            seg = np.diff(closed, axis=0)
            length = np.hypot(*seg.T)
            for (x0, y0), (dx, dy), n in zip(
                closed[:-1], seg, np.ceil(length).astype(int), strict=True
            ):
                u = np.arange(max(n, 1)) / max(n, 1)
                xs.append(x0 + u * dx)
                ys.append(y0 + u * dy)
        if not xs:
            return np.zeros(0), np.zeros(0)
        return np.concatenate(xs), np.concatenate(ys)

    def _coverage(self, t_s: float) -> tuple[float, float]:
        x, y = self._perimeter_samples(t_s)
        fm = self.picture.firemap
        return (
            round(fm.coverage(x, y, t_s, 120.0), 4),
            round(fm.coverage(x, y, t_s, 300.0), 4),
        )

    def _iou(self, t_s: float) -> float | None:
        fm = self.picture.firemap
        if not fm.burned.size:
            return None
        h, w = fm.burned.shape
        bounds = fm.bounds_m
        # the world's grid is north-up (row 0 at the top); the map's row 0 is its south edge
        truth = self.world.truth_mask_world(t_s, bounds, fm.cell_m)[:h, :w][::-1]
        union = np.logical_or(truth, fm.burned).sum()
        return (
            None if union == 0 else round(float(np.logical_and(truth, fm.burned).sum() / union), 4)
        )

    def figures(self, t_end_s: float, leader_path_m: float | None = None) -> dict:
        c2, c5 = self._coverage(t_end_s)
        perimeter_m = sum(
            float(np.hypot(*np.diff(np.vstack([r, r[:1]]), axis=0).T).sum())
            for r in self.world.truth_polygons_m(t_end_s)
        )
        return {
            "fire_map_iou": self._iou(t_end_s),
            "fire_map_area_m2": round(self.picture.firemap.burned_area_m2(), 1),
            "fire_map_views": self.picture.firemap.views,
            "coverage_2min": c2,
            "coverage_5min": c5,
            "coverage_series": self.series,
            "laps": None
            if not leader_path_m or not perimeter_m
            else round(leader_path_m / perimeter_m, 3),
        }


def leader_path_m(summary: dict) -> float | None:
    """Path length of the agent that led longest (the one that flew the perimeter)."""
    leaders = [a for a in summary.get("agents", []) if "leader" in a.get("roles_held", [])]
    return max((a["path_length_m"] for a in leaders), default=None)


def observer_for(scenario: str, seed: int, key_file: str | None, overrides=()) -> FireMapObserver:
    """An observer for a mission of ``scenario`` and ``seed`` with the knobs ``overrides``
    (its world is built, or cached), checking frames with the swarm secret in ``key_file``
    (None: unauthenticated)."""
    import sim
    from codec.keys import read_key_file

    world = sim.World(sim.scenario(scenario, seed=seed, **dict(overrides)), seed)
    return FireMapObserver(world, key=None if key_file is None else read_key_file(key_file))
