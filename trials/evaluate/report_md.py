"""``report.md``: the report's blocks as Markdown (tables with their CSV named above them)."""

from __future__ import annotations

from pathlib import Path

from trials.evaluate.plots import PLOTS
from trials.evaluate.report import Block

__all__ = ["render_markdown", "write_markdown"]


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def render_markdown(blocks: list[Block]) -> str:
    out: list[str] = []
    for b in blocks:
        if b.kind == "h1":
            out += [f"# {b.text}", ""]
        elif b.kind == "h2":
            out += [f"## {b.text}", ""]
        elif b.kind == "p":
            out += [b.text, ""]
        elif b.kind == "img":
            out += [f"![{PLOTS[b.text]}]({b.text}.png)", ""]
        elif b.kind == "table":
            t = b.table
            heads, rows = t.display_rows()
            out += [f"**{t.title}** (`{t.name}.csv`)", ""]
            if t.note:
                out += [t.note, ""]
            out.append("| " + " | ".join(_cell(h) for h in heads) + " |")
            out.append("|" + "---|" * len(heads))
            for row in rows:
                out.append("| " + " | ".join(_cell(c) for c in row) + " |")
            if not rows:
                out.append("| " + " | ".join("" for _ in heads) + " |")
            out.append("")
    return "\n".join(out)


def write_markdown(out_dir: Path, blocks: list[Block]) -> Path:
    path = Path(out_dir) / "report.md"
    path.write_text(render_markdown(blocks))
    return path
