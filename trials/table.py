"""``trials.csv``: one row per run, the setting's columns first, then every figure seen."""

from __future__ import annotations

import csv
from collections.abc import Iterable, Sequence
from pathlib import Path

from trials.grid import KEY_METRICS
from trials.stats import RUN_COLUMNS, SETTING_COLUMNS

__all__ = ["flatten_summary", "read_csv", "write_csv"]


def flatten_summary(summary: dict) -> dict[str, float | int | str]:
    """The scalar figures of a ``summary.json``, under the same names.

    Nested dicts are flattened with ``_`` (``guidance_latency_ms.p95`` becomes
    ``guidance_latency_ms_p95``), lists become their length (``handovers`` → the number of
    handovers); the ``agents`` list and other non-scalar leaves are left out.
    """
    flat: dict[str, float | int | str] = {}

    def walk(prefix: str, value: object) -> None:
        if isinstance(value, bool):
            flat[prefix] = int(value)
        elif isinstance(value, int | float | str):
            flat[prefix] = value
        elif isinstance(value, dict):
            for key, sub in value.items():
                walk(f"{prefix}_{key}" if prefix else str(key), sub)
        elif isinstance(value, list) and prefix and prefix != "agents":
            flat[prefix] = len(value)

    walk("", summary)
    return flat


def _columns(rows: Iterable[dict]) -> list[str]:
    seen: dict[str, None] = {}
    for row in rows:
        seen.update(dict.fromkeys(row))
    head = [*SETTING_COLUMNS, *(k for k in KEY_METRICS if k in seen)]
    rest = sorted(k for k in seen if k not in head and k not in RUN_COLUMNS and k != "message")
    tail = [k for k in (*RUN_COLUMNS, "message") if k in seen]
    return [*head, *rest, *tail]


def write_csv(path: Path, rows: Sequence[dict]) -> None:
    """One row per run; columns: the setting, the status, then every figure seen in any row."""
    columns = _columns(rows)
    tmp = path.with_suffix(".csv.tmp")
    with open(tmp, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=columns, restval="", extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
    tmp.replace(path)  # a reader never sees a half-written table


def read_csv(path: Path) -> list[dict]:
    """Rows of a ``trials.csv``, numbers parsed back (empty cells dropped)."""
    rows = []
    with open(path, newline="") as fh:
        for raw in csv.DictReader(fh):
            row: dict = {}
            for key, text in raw.items():
                if text == "" or text is None:
                    continue
                try:
                    row[key] = float(text) if key not in ("scenario", "status", "link") else text
                except ValueError:
                    row[key] = text
            rows.append(row)
    return rows
