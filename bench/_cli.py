"""What the benchmarks' command lines share: the ``--help`` description from a docstring."""

from __future__ import annotations

import json
from pathlib import Path

__all__ = ["description", "write_report"]


def description(doc: str | None) -> str:
    """A docstring's first paragraph as one line: the whole first sentence, never cut at a wrap.

    ``__doc__.split("\\n")[0]`` stops at the end of the first physical line, which cuts a
    sentence that wraps ("... GeoJSON and MAVLink, and"); this joins the paragraph's lines.
    """
    paragraph = (doc or "").strip().split("\n\n")[0]
    return " ".join(line.strip() for line in paragraph.splitlines())


def write_report(out_dir: str | Path, stem: str, markdown: str, payload: dict) -> Path:
    """Print ``markdown`` and write it as ``out_dir/stem.md`` beside ``out_dir/stem.json``
    (``payload``), the directory made; returns the directory."""
    print(markdown)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{stem}.md").write_text(markdown + "\n")
    (out / f"{stem}.json").write_text(json.dumps(payload, indent=2))
    return out
