"""Statistics of the loss trials: mean ± Student-t CI over seeds, per setting, and the goals.

Pure functions over the rows of ``trials.csv`` (dicts of floats and strings, see
``trials.grid``); stdlib only, so the tables can be recomputed anywhere.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

__all__ = [
    "RUN_COLUMNS",
    "SETTING_COLUMNS",
    "WHERE_AND_WHEN_COLUMNS",
    "SettingStats",
    "aggregate",
    "goal_checks",
    "mean_ci",
    "status_counts",
    "t_quantile",
    "where_and_when",
]

#: Row columns naming the setting of a run (not figures).
SETTING_COLUMNS: tuple[str, ...] = ("loss", "burst", "beacon_hz", "seed", "scenario", "status")
#: Row columns describing how a run went (not figures).
RUN_COLUMNS: tuple[str, ...] = (
    "agents",
    "duration_s",
    "link",
    "returncode",
    "wall_s",
    "reused",
    "attempts",
    "worker",
)
#: Columns that say where and when a run went, not what it gave: they differ between two runs
#: of one cell (wall time, the worker, its tries; the mission's own wall-clock loop timing).
WHERE_AND_WHEN_COLUMNS: tuple[str, ...] = ("wall_s", "worker", "attempts", "reused")
WHERE_AND_WHEN_PREFIXES: tuple[str, ...] = ("loop_ms",)


def where_and_when(column: str) -> bool:
    """Whether a ``trials.csv`` column depends on where or when the run went (see
    :data:`WHERE_AND_WHEN_COLUMNS`); every other column is a function of the cell alone."""
    return column in WHERE_AND_WHEN_COLUMNS or column.startswith(WHERE_AND_WHEN_PREFIXES)


def status_counts(rows: Sequence[dict]) -> str:
    """``"5 ok, 1 crashed, 0 timed out, 0 lost"`` for rows of ``trials.csv``."""
    words = {"ok": "ok", "crashed": "crashed", "timeout": "timed out", "lost": "lost"}
    counts = {s: sum(1 for r in rows if r.get("status") == s) for s in words}
    return ", ".join(f"{n} {words[s]}" for s, n in counts.items())


def _betacf(a: float, b: float, x: float) -> float:
    """Continued fraction of the regularised incomplete beta function (modified Lentz)."""
    tiny = 1e-300
    c, d = 1.0, 1.0 - (a + b) * x / (a + 1.0)
    d = 1.0 / (d if abs(d) > tiny else tiny)
    h = d
    for m in range(1, 300):
        for numerator in (
            m * (b - m) * x / ((a + 2 * m - 1) * (a + 2 * m)),
            -(a + m) * (a + b + m) * x / ((a + 2 * m) * (a + 2 * m + 1)),
        ):
            d = 1.0 + numerator * d
            d = 1.0 / (d if abs(d) > tiny else tiny)
            c = 1.0 + numerator / c
            c = c if abs(c) > tiny else tiny
            h *= d * c
        if abs(d * c - 1.0) < 1e-15:
            break
    return h


def _reg_inc_beta(a: float, b: float, x: float) -> float:
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    log_front = math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b)
    front = math.exp(log_front + a * math.log(x) + b * math.log1p(-x))
    if x < (a + 1.0) / (a + b + 2.0):
        return front * _betacf(a, b, x) / a
    return 1.0 - front * _betacf(b, a, 1.0 - x) / b


def _t_cdf(t: float, df: float) -> float:
    tail = 0.5 * _reg_inc_beta(df / 2.0, 0.5, df / (df + t * t))
    return 1.0 - tail if t >= 0 else tail


def t_quantile(q: float, df: float) -> float:
    """Quantile of Student's t with ``df`` degrees of freedom (``t_quantile(0.975, 2)`` = 4.303)."""
    if not (0.0 < q < 1.0 and df > 0):
        raise ValueError(f"t_quantile needs 0 < q < 1 and df > 0, got q={q!r}, df={df!r}")
    if q < 0.5:
        return -t_quantile(1.0 - q, df)
    lo, hi = 0.0, 1.0
    while _t_cdf(hi, df) < q:
        hi *= 2.0
    for _ in range(200):  # bisection: the CDF is monotone, 200 halvings reach double precision
        mid = 0.5 * (lo + hi)
        if _t_cdf(mid, df) < q:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-12 * max(1.0, hi):
            break
    return 0.5 * (lo + hi)


def mean_ci(values: Sequence[float], level: float = 0.95) -> tuple[float, float, int]:
    """Mean, Student-t half-width ``t_{(1+level)/2, n-1} s / sqrt(n)`` and n of the finite values.

    The half-width is NaN for n < 2 (no spread to estimate); the mean is NaN for n = 0.
    """
    xs = [float(v) for v in values if isinstance(v, int | float) and math.isfinite(v)]
    n = len(xs)
    if n == 0:
        return math.nan, math.nan, 0
    mean = sum(xs) / n
    if n < 2:
        return mean, math.nan, n
    sd = math.sqrt(sum((x - mean) ** 2 for x in xs) / (n - 1))
    return mean, t_quantile(0.5 + level / 2.0, n - 1) * sd / math.sqrt(n), n


@dataclass(frozen=True)
class SettingStats:
    """The runs of one (scenario, loss, burst, beacon rate) setting, over seeds."""

    scenario: str
    loss: float
    burst: float
    beacon_hz: float
    runs: int
    ok: int
    metrics: dict[str, tuple[float, float, int]] = field(default_factory=dict)

    def mean(self, metric: str) -> float:
        return self.metrics.get(metric, (math.nan, math.nan, 0))[0]


def aggregate(rows: Sequence[dict], metrics: Sequence[str] | None = None) -> list[SettingStats]:
    """Mean ± 95 % CI per setting of every numeric figure (only rows with status ``ok``)."""
    groups: dict[tuple, list[dict]] = {}
    for row in rows:
        key = (row["scenario"], float(row["loss"]), float(row["burst"]), float(row["beacon_hz"]))
        groups.setdefault(key, []).append(row)
    skip = {*SETTING_COLUMNS, *RUN_COLUMNS, "message"}
    out = []
    for (scenario, loss, burst, beacon_hz), group in sorted(groups.items()):
        good = [r for r in group if r.get("status") == "ok"]
        names = metrics
        if names is None:
            names = sorted({k for r in good for k, v in r.items() if k not in skip and _is_num(v)})
        stats = {m: mean_ci([r[m] for r in good if _is_num(r.get(m))]) for m in names}
        out.append(SettingStats(scenario, loss, burst, beacon_hz, len(group), len(good), stats))
    return out


def _is_num(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def goal_checks(stats: Sequence[SettingStats], loss: float = 0.2) -> list[dict]:
    """Issue 6's goals at ``loss`` (Bernoulli, and GE with each burst > 1) against 0 % loss, per
    beacon rate: formation RMS <= 1.5x, no buffer violation, followers' IoU >= 0.9, no handover."""
    checks = []
    by_key = {(s.scenario, s.loss, s.burst, s.beacon_hz): s for s in stats}
    for s in stats:
        if not math.isclose(s.loss, loss):
            continue
        base = by_key.get((s.scenario, 0.0, 1.0, s.beacon_hz))
        label = f"loss {s.loss:g}, burst {s.burst:g}, beacon {s.beacon_hz:g} Hz"
        if base is not None:
            ratio = s.mean("formation_rms_m") / base.mean("formation_rms_m")
            checks.append(_check(label, "formation_rms_m / its 0 % value", ratio, "<= 1.5"))
        if "collision_violations" in s.metrics:
            value = s.mean("collision_violations")
            checks.append(_check(label, "collision-buffer violations", value, "== 0"))
        elif "min_separation_m" in s.metrics and "collision_buffer_m" in s.metrics:
            value = s.mean("min_separation_m") - s.mean("collision_buffer_m")
            checks.append(_check(label, "min separation - buffer (m)", value, ">= 0"))
        checks.append(_check(label, "followers' perimeter IoU", s.mean("perimeter_iou"), ">= 0.9"))
        checks.append(_check(label, "handovers (leader healthy)", s.mean("handovers"), "== 0"))
    return checks


def _check(setting: str, what: str, value: float, target: str) -> dict:
    op, threshold = target.split()
    bound = float(threshold)
    ok = {"<=": value <= bound, ">=": value >= bound, "==": value == bound}[op]
    return {"setting": setting, "check": what, "value": value, "target": target, "pass": ok}
