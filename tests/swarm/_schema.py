"""summary.json against its one schema (swarm/summary.schema.json), in either mode."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema

SCHEMA = json.loads((Path(__file__).parents[2] / "swarm" / "summary.schema.json").read_text())


def check_summary_file(path: Path) -> dict:
    """The summary written at ``path``, validated (jsonschema.ValidationError names the field)."""
    summary = json.loads(Path(path).read_text())
    jsonschema.validate(summary, SCHEMA)
    return summary
