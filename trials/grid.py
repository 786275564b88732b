"""The loss-trial grid: loss × burst × beacon rate × seed, one swarm run per point.

``TrialGrid`` holds the axes and the run parameters shared by every trial and lists the
``Trial`` runs; ``trials.runner`` runs them, one Dask task each (a crash, timeout or lost
run is a row, never an abort),
``trials.table`` writes and reads ``trials.csv``, ``trials.stats`` aggregates over seeds,
``trials.report`` writes ``trials.md`` and the plots, ``trials.cli`` is ``emberline trials``.

Layout of an output directory::

    DIR/runs/<setting>/summary.json   one run (written by ``emberline swarm``)
    DIR/runs/<setting>/trial.json     how the grid saw that run (status, exit code, wall time)
    DIR/runs/<setting>/run.log        the swarm's stdout and stderr (process missions)
    DIR/runs/<setting>/...            the mission's own files (tracks.png, mission.mcap, ...)
    DIR/dask.log                      Dask's log (client and local scheduler)
    DIR/trials.csv                    one row per run
    DIR/trials.md                     mean ± 95 % CI per setting (Student t), and the goals
"""

from __future__ import annotations

from dataclasses import dataclass

from swarm.limits import BEACON_HZ_MAX

__all__ = ["KEY_METRICS", "STATUSES", "Trial", "TrialGrid", "link_spec_for"]

#: Figures tabulated and plotted (when the summaries carry them), in display order.
KEY_METRICS: tuple[str, ...] = (
    "formation_rms_m",
    "min_separation_m",
    "perimeter_iou",
    "guidance_age_ms_p95",
    "path_length_norm",
    "handovers",
)
#: What became of a run: a summary; none (the mission or its cell failed); no result in time;
#: its worker died more often than the retries allow.
STATUSES: tuple[str, ...] = ("ok", "crashed", "timeout", "lost")


def link_spec_for(loss: float, burst: float) -> str:
    """The netem spec of one grid point: none at 0 loss, Bernoulli for burst <= 1, else GE."""
    if loss <= 0.0:
        return "none"
    if burst <= 1.0:
        return f"loss={loss:g}"
    return f"ge:loss={loss:g},burst={burst:g}"


@dataclass(frozen=True)
class Trial:
    """One swarm run of the grid."""

    loss: float
    burst: float
    beacon_hz: float
    seed: int
    scenario: str
    agents: int
    duration_s: float

    @property
    def link(self) -> str:
        return link_spec_for(self.loss, self.burst)

    @property
    def setting(self) -> str:
        """Directory name of the run: every grid coordinate, filesystem-safe."""
        return (
            f"{self.scenario}_loss{self.loss:.3f}_burst{self.burst:g}_beacon{self.beacon_hz:g}hz"
            f"_seed{self.seed}"
        )


@dataclass(frozen=True)
class TrialGrid:
    """The grid's axes and the run parameters shared by every trial."""

    losses: tuple[float, ...] = (0.0, 0.05, 0.1, 0.15, 0.2)
    bursts: tuple[float, ...] = (1.0, 3.0)
    beacon_hz: tuple[float, ...] = (2.0, 5.0, 10.0)
    seeds: int = 3
    scenario: str = "wind-driven"
    agents: int = 4
    duration_s: float = 30.0

    def __post_init__(self) -> None:
        for loss in self.losses:
            if not 0.0 <= loss < 1.0:
                raise ValueError(f"--loss {loss:g}: a loss must be in [0, 1)")
        for burst in self.bursts:
            if not burst >= 1.0:
                raise ValueError(f"--burst {burst:g}: a mean burst length must be >= 1")
        for rate in self.beacon_hz:
            if not 0.0 < rate <= BEACON_HZ_MAX:
                raise ValueError(
                    f"--beacon-hz {rate:g}: a beacon rate must be in (0, {BEACON_HZ_MAX:g}] Hz"
                )
        if self.seeds < 1:
            raise ValueError(f"--seeds {self.seeds}: need at least one seed")
        if self.agents < 2:
            raise ValueError(f"--agents {self.agents}: a swarm needs at least 2 agents")
        if not self.duration_s > 0.0:
            raise ValueError(f"--duration {self.duration_s:g}: must be > 0 seconds")

    def trials(self) -> list[Trial]:
        """Every run, in grid order. At 0 % loss the burst length is moot: it is run once (burst
        1) and shared by every burst's curve."""
        out: list[Trial] = []
        for loss in self.losses:
            bursts = (1.0,) if loss == 0.0 else self.bursts
            for burst in dict.fromkeys(bursts):
                for rate in self.beacon_hz:
                    for seed in range(self.seeds):
                        args = (loss, burst, rate, seed, self.scenario, self.agents)
                        out.append(Trial(*args, self.duration_s))
        return out
