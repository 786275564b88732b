"""Tables of the report: mean ± 95 % CI over seeds per setting, each written as a CSV.

A :class:`Table` holds its CSV columns and rows as the strings both the CSV and the report
print (``fmt``), so a number in the report is character for character a CSV cell; ``stats``
keeps the unrounded figures by row for the claims. :func:`aggregate` groups the ``ok`` cells
of a section by a setting and takes mean, CI half-width and n of each figure (Student t over
seeds, ``trials.stats.mean_ci``).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from trials.stats import mean_ci

__all__ = ["CI_LEVEL", "Table", "aggregate", "fmt", "read_table", "write_table"]

#: Confidence level of every interval in the report.
CI_LEVEL = 0.95


def fmt(x) -> str:
    """A figure as the report prints it: 4 significant digits, ``n/a`` for a missing one."""
    if x is None or isinstance(x, bool):
        return "n/a" if x is None else str(x).lower()
    if isinstance(x, str):
        return x
    x = float(x)
    if not math.isfinite(x):
        return "n/a"
    if abs(x) >= 1000:
        return f"{x:.0f}"
    out = f"{x:.4g}"
    return "0" if out == "-0" else out


@dataclass
class Table:
    """One table: ``name`` is its CSV stem; ``display`` lists the report's columns, each a
    CSV column or a ``(mean column, ci column)`` pair printed as ``mean ± ci``."""

    name: str
    title: str
    columns: list[str]
    rows: list[list[str]] = field(default_factory=list)
    display: list[str | tuple[str, str]] | None = None
    headers: list[str] | None = None  # the report's header of each display column
    stats: list[dict] = field(default_factory=list)  # unrounded, one dict per row
    note: str = ""

    def add(self, values: dict, raw: dict | None = None) -> None:
        self.rows.append([fmt(values.get(c)) for c in self.columns])
        self.stats.append(dict(raw if raw is not None else values))

    def display_rows(self) -> tuple[list[str], list[list[str]]]:
        cols = self.display or list(self.columns)
        heads = self.headers or [c if isinstance(c, str) else c[0] for c in cols]
        index = {c: i for i, c in enumerate(self.columns)}
        out = []
        for row in self.rows:
            cells = []
            for c in cols:
                if isinstance(c, str):
                    cells.append(row[index[c]])
                else:
                    mean, ci = row[index[c[0]]], row[index[c[1]]]
                    cells.append(mean if ci == "n/a" or mean == "n/a" else f"{mean} ± {ci}")
            out.append(cells)
        return heads, out


def write_table(out_dir: Path, table: Table) -> Path:
    path = Path(out_dir) / f"{table.name}.csv"
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(table.columns)
        w.writerows(table.rows)
    return path


def read_table(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def aggregate(
    records: Sequence[dict],
    group: Callable[[dict], tuple],
    metrics: Sequence[str],
) -> list[tuple[tuple, dict]]:
    """Per group key (in first-seen order): ``{metric: mean, metric_ci: half-width, metric_n:
    values behind them, "n": ok cells, "runs": all cells}`` over the ``ok`` cells' values (an
    ok cell may lack a figure, so a metric's own n can be below the ok cells')."""
    groups: dict[tuple, list[dict]] = {}
    for rec in records:
        groups.setdefault(group(rec), []).append(rec)
    out = []
    for key, recs in groups.items():
        good = [r for r in recs if r.get("status") == "ok" and r.get("value")]
        stats: dict = {"n": len(good), "runs": len(recs)}
        for m in metrics:
            vals = [r["value"].get(m) for r in good]
            mean, half, n = mean_ci([v for v in vals if isinstance(v, int | float)], CI_LEVEL)
            stats[m] = None if math.isnan(mean) else mean
            stats[f"{m}_ci"] = None if math.isnan(half) else half
            stats[f"{m}_n"] = n
        out.append((key, stats))
    return out


def metric_columns(metrics: Sequence[str]) -> tuple[list[str], list[tuple[str, str]]]:
    """CSV columns (mean and ci per metric) and the matching display pairs."""
    cols, pairs = [], []
    for m in metrics:
        cols += [m, f"{m}_ci"]
        pairs.append((m, f"{m}_ci"))
    return cols, pairs
