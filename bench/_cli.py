"""What the benchmarks' command lines share: the ``--help`` description from a docstring."""

from __future__ import annotations

__all__ = ["description"]


def description(doc: str | None) -> str:
    """A docstring's first paragraph as one line: the whole first sentence, never cut at a wrap.

    ``__doc__.split("\\n")[0]`` stops at the end of the first physical line, which cuts a
    sentence that wraps ("... GeoJSON and MAVLink, and"); this joins the paragraph's lines.
    """
    paragraph = (doc or "").strip().split("\n\n")[0]
    return " ".join(line.strip() for line in paragraph.splitlines())
