"""The evaluation's output folder: one JSON file per finished cell, written as it arrives.

Layout::

    DIR/plan.json             the size, seeds and command line of the run
    DIR/cells/<key>.json      one cell: its function, arguments, seed, exact command, outcome
    DIR/*.csv, *.png          the tables and plots (``trials.evaluate.report``)
    DIR/report.md, .html      the report

A cell's file is written atomically (a temporary file renamed), so an interrupted run leaves
only whole records; ``finished`` lists the cells a resumed run skips (status ``ok``; a cell
that failed is run again).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

__all__ = ["EvaluateError", "cell_path", "finished", "load_records", "write_json", "write_record"]


class EvaluateError(ValueError):
    """Bad input to ``emberline evaluate`` (the message names the option or file)."""


def cell_path(out_dir: Path, key: str) -> Path:
    return Path(out_dir) / "cells" / f"{key}.json"


def write_json(path: Path, payload: dict) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(payload, indent=1, sort_keys=True))
    os.replace(tmp, path)


def write_record(out_dir: Path, record: dict) -> None:
    write_json(cell_path(out_dir, record["key"]), record)


def load_records(out_dir: Path) -> dict[str, dict]:
    """Every cell record in ``out_dir/cells``, by key (an unreadable file is named)."""
    out = {}
    folder = Path(out_dir) / "cells"
    if not folder.is_dir():
        return out
    for path in sorted(folder.glob("*.json")):
        try:
            record = json.loads(path.read_text())
        except ValueError as exc:
            raise EvaluateError(f"{path}: not a cell record ({exc}); delete it to re-run") from exc
        out[record["key"]] = record
    return out


def finished(records: dict[str, dict], specs) -> set[str]:
    """Keys of ``specs`` whose record is ``ok`` with the same function and arguments."""
    done = set()
    for spec in specs:
        rec = records.get(spec.key)
        fn = f"trials.evaluate.cells.{spec.fn}"
        if (
            rec
            and rec.get("status") == "ok"
            and (rec.get("fn"), rec.get("kwargs")) == (fn, spec.kwargs)
        ):
            done.add(spec.key)
    return done
