"""``report.html``: the report's blocks as one self-contained page (inline CSS, the plots as
PNG data URIs, no script and no link outside the file), openable offline."""

from __future__ import annotations

import base64
import html
from pathlib import Path

from trials.evaluate.plots import PLOTS
from trials.evaluate.report import Block

__all__ = ["render_html", "write_html"]

_CSS = """
body { font: 14px/1.45 system-ui, sans-serif; margin: 2em auto; max-width: 1180px;
       color: #1d232a; padding: 0 1em; }
h1 { font-size: 1.6em; border-bottom: 2px solid #c2410c; padding-bottom: .3em; }
h2 { font-size: 1.25em; margin-top: 2em; color: #9a3412; }
table { border-collapse: collapse; margin: .6em 0 1.4em; font-size: 12.5px; }
th, td { border: 1px solid #d5d9de; padding: 3px 7px; text-align: left; vertical-align: top; }
th { background: #f3f4f6; }
tr:nth-child(even) td { background: #fafafa; }
caption { caption-side: top; text-align: left; font-weight: 600; padding: .2em 0; }
caption code { font-weight: normal; color: #555; }
.note { color: #555; font-size: 12px; max-width: 70em; }
figure { margin: .5em 0 1.5em; }
figcaption { color: #555; font-size: 12px; }
img { max-width: 100%; border: 1px solid #e5e7eb; }
td.holds { background: #dcfce7 !important; font-weight: 600; }
td.fails { background: #fee2e2 !important; font-weight: 600; }
td.partly { background: #fef3c7 !important; font-weight: 600; }
nav a { margin-right: .8em; }
"""


def _verdict_class(text: str) -> str:
    if text == "holds" or text.startswith("holds (one seed"):
        return "holds"
    if text.startswith("does not hold"):
        return "fails"
    return "partly"


def _anchor(text: str) -> str:
    return "".join(c if c.isalnum() else "-" for c in text.lower())


def _table(t) -> str:
    heads, rows = t.display_rows()
    out = ["<table>", f"<caption>{html.escape(t.title)} <code>{t.name}.csv</code></caption>"]
    out.append("<tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in heads) + "</tr>")
    for row in rows:
        cells = []
        for h, c in zip(heads, row, strict=True):
            cls = f' class="{_verdict_class(c)}"' if h == "verdict" else ""
            cells.append(f"<td{cls}>{html.escape(c)}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    out.append("</table>")
    note = f'<p class="note">{html.escape(t.note)}</p>' if t.note else ""
    return note + "\n".join(out)


def render_html(blocks: list[Block], out_dir: Path) -> str:
    body = []
    heads = [b.text for b in blocks if b.kind == "h2"]
    nav = " ".join(f'<a href="#{_anchor(h)}">{html.escape(h)}</a>' for h in heads)
    for b in blocks:
        if b.kind == "h1":
            body.append(f"<h1>{html.escape(b.text)}</h1><nav>{nav}</nav>")
        elif b.kind == "h2":
            body.append(f'<h2 id="{_anchor(b.text)}">{html.escape(b.text)}</h2>')
        elif b.kind == "p":
            body.append(f"<p>{html.escape(b.text)}</p>")
        elif b.kind == "table":
            body.append(_table(b.table))
        elif b.kind == "img":
            path = Path(out_dir) / f"{b.text}.png"
            if path.exists():
                data = base64.b64encode(path.read_bytes()).decode("ascii")
                body.append(
                    f'<figure><img alt="{html.escape(PLOTS[b.text])}" '
                    f'src="data:image/png;base64,{data}"><figcaption>'
                    f"{html.escape(PLOTS[b.text])} ({b.text}.png)</figcaption></figure>"
                )
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        "<title>Emberline evaluation report</title>"
        f"<style>{_CSS}</style></head><body>\n" + "\n".join(body) + "\n</body></html>\n"
    )


def write_html(out_dir: Path, blocks: list[Block]) -> Path:
    path = Path(out_dir) / "report.html"
    path.write_text(render_html(blocks, out_dir))
    return path
