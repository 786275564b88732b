"""``emberline evaluate`` end to end on the tiny grid: every section, table and plot is there,
every number in report.md is a CSV cell, a resumed run recomputes nothing it finished, and a
failed cell is its own row."""

from __future__ import annotations

import csv
import json
import re
import shutil
from pathlib import Path

import pytest

from emberline.cli import main
from trials.evaluate.plan import SIZES, build_plan
from trials.evaluate.plots import PLOTS
from trials.evaluate.report import SECTIONS

pytestmark = pytest.mark.slow

_NUMBER = re.compile(r"-?\d+(?:\.\d+)?(?:e[+-]?\d+)?")
_CAPTION = re.compile(r"^\*\*.+\*\* \(`(\w+)\.csv`\)$")


def _evaluate(out: Path, *extra: str) -> int:
    return main(
        ["evaluate", "--size", "tiny", "--seeds", "1", "--jobs", "2", "--out", str(out), *extra]
    )


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict:
    """The tiny grid run twice into one folder: first without the RDP cell, then resumed with
    the whole plan (which must run that cell alone); the first run's records kept."""
    out = tmp_path_factory.mktemp("evaluate") / "tiny"
    keys = [s.key for s in build_plan(SIZES["tiny"], 1)]
    first = [k for k in keys if not k.startswith("rdp_")]
    only = [arg for k in first for arg in ("--only", k)]
    assert _evaluate(out, *only) == 0
    before = {p.name: p.read_text() for p in (out / "cells").glob("*.json")}
    assert _evaluate(out, "--resume") == 0
    return {"out": out, "before": before, "keys": keys}


@pytest.fixture(scope="module")
def run_dir(runs) -> Path:
    return runs["out"]


def _dicts(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _csv_rows(path: Path) -> list[list[str]]:
    with open(path, newline="") as f:
        return list(csv.reader(f))


def _md_tables(text: str) -> list[tuple[str, list[str], list[list[str]]]]:
    """(csv stem, header cells, body rows as cells) of every table in report.md."""
    lines = text.splitlines()
    out = []
    for i, line in enumerate(lines):
        m = _CAPTION.match(line)
        if not m:
            continue
        j = i + 1
        while not lines[j].startswith("|"):
            j += 1
        rows = []
        for row in [lines[j], *lines[j + 2 :]]:
            if not row.startswith("|"):
                break
            cells = re.split(r"(?<!\\)\|", row.strip()[1:-1])
            rows.append([c.strip().replace("\\|", "|") for c in cells])
        out.append((m.group(1), rows[0], rows[1:]))
    return out


def test_every_section_table_and_plot_is_there(run_dir):
    md = (run_dir / "report.md").read_text()
    html = (run_dir / "report.html").read_text()
    for section in SECTIONS:
        assert f"## {section}\n" in md
        assert f">{section}</h2>" in html.replace("&#x27;", "'")
    tables = [name for name, _head, _rows in _md_tables(md)]
    for name in (
        "claims",
        "scenarios",
        "metrics",
        "ingress",
        "power_params",
        "power",
        "power_check",
        "ablations",
        "per_frame",
        "baselines",
        "beacon_loss",
        "rdp",
        "rdp_knee",
        "smoke",
        "budget",
        "scaling",
        "cells",
        "failures",
        "run",
    ):
        assert name in tables, name
        rows = _csv_rows(run_dir / f"{name}.csv")
        assert rows and rows[0], name
        if name != "failures":
            assert len(rows) > 1, f"{name}.csv has no rows"
    for stem in PLOTS:
        png = (run_dir / f"{stem}.png").read_bytes()
        assert png[:8] == b"\x89PNG\r\n\x1a\n", stem
        assert f"({stem}.png)" in md
        assert f"({stem}.png)</figcaption>" in html
    # self-contained: every plot inline, nothing fetched from elsewhere
    assert html.count('src="data:image/png;base64,') == len(PLOTS)
    assert not re.search(r'(src|href)="(?!data:|#)', html)


def test_every_claim_has_a_verdict_from_the_numbers(run_dir):
    rows = _dicts(run_dir / "claims.csv")
    assert len(rows) == 4
    verdicts = ("holds", "does not hold", "holds only", "not shown", "not measured")
    for row in rows:
        assert row["verdict"].startswith(verdicts), row
        assert row["evidence"] and row["criterion"]
        # the table and figure it rests on are in the folder
        assert (run_dir / row["figure"]).is_file(), row["figure"]
        for name in row["tables"].split(", "):
            assert (run_dir / f"{name}.csv").is_file(), name
    # the loop-latency verdict follows the budget table's numbers
    budget = {r["platform"]: r for r in _dicts(run_dir / "budget.csv")}
    central = next(r for k, r in budget.items() if "central" in k)
    high = next(r for k, r in budget.items() if "pessimistic" in k)
    latency = next(r for r in rows if "loop" in r["claim"])
    if float(high["frame_ms_p95"]) < float(high["target_ms"]):
        assert latency["verdict"] == "holds"
    elif float(central["frame_ms_p95"]) < float(central["target_ms"]):
        assert latency["verdict"].startswith("holds only")
    else:
        assert latency["verdict"] != "holds"


def _shows(md_cell: str, csv_row: list[str]) -> bool:
    """An md cell is one CSV cell of the row, or 'mean ± ci' of two of its cells."""
    cells = set(csv_row)
    if md_cell in cells or not _NUMBER.search(md_cell):
        return True
    mean, sep, ci = md_cell.partition(" ± ")
    return bool(sep) and mean in cells and ci in cells


def _row_shown(head: list[str], md_row: list[str], csv_head: list[str], r: list[str]) -> bool:
    """Every cell of ``md_row`` is its own column's cell of CSV row ``r`` ('mean ± ci' for a
    mean column with its CI); a column under a header of its own (``mean ± CI``) is any cell."""
    for h, c in zip(head, md_row, strict=True):
        if h not in csv_head:
            if not _shows(c, r):
                return False
            continue
        cell = r[csv_head.index(h)]
        ci = r[csv_head.index(f"{h}_ci")] if f"{h}_ci" in csv_head else None
        if c != cell and c != f"{cell} ± {ci}":
            return False
    return True


def test_every_number_in_report_md_comes_from_a_csv_row(run_dir):
    md = (run_dir / "report.md").read_text()
    csvs = {p.stem: _csv_rows(p) for p in run_dir.glob("*.csv")}
    checked = 0
    shown = set()
    for name, head, rows in _md_tables(md):
        shown.add(name)
        csv_head, body = csvs[name][0], csvs[name][1:]
        for row in rows:
            if not any(row):
                continue  # an empty table's blank row
            # one CSV row holds every cell of this table row, each in its own column
            match = [r for r in body if _row_shown(head, row, csv_head, r)]
            assert match, f"{name}: no row of {name}.csv shows {row!r}"
            checked += sum(len(_NUMBER.findall(c)) for c in row)
    assert checked > 100  # the tables hold numbers, and they were all found
    # every table of the report was parsed (none escaped the check by an unusual caption)
    assert md.count("(`") == len(shown), "a table caption was not recognised"
    # and the text outside the tables carries no figure at all (a name such as Cortex-A76
    # aside): a number typed into the prose would be in no CSV
    for line in md.splitlines():
        if line.startswith("|"):
            continue
        assert not re.search(r"\d", line.replace("Cortex-A76", "")), line


def test_claim_verdicts_follow_the_baselines_csv(run_dir):
    """The path-and-jitter and coverage verdicts follow baselines.csv (one seed: the means
    decide), and every number in a claim's evidence is a cell of the tables it names."""
    claims = {r["claim"]: r for r in _dicts(run_dir / "claims.csv")}
    base = {r["baseline"]: r for r in _dicts(run_dir / "baselines.csv")}
    ours, naive = base["proposed (fusion + tangent)"], base["naive follow-edge"]

    def way(m: str) -> str:
        a, b = float(ours[m]), float(naive[m])
        return "lower" if a < b else "higher" if a > b else "same"

    path, jit = way("path_per_uav_m"), way("heading_jitter_deg")
    verdict = next(r for c, r in claims.items() if c.startswith("shorter"))["verdict"]
    if (path, jit) == ("lower", "lower"):
        assert verdict.startswith("holds (") or verdict == "holds", verdict
    elif (path, jit) == ("higher", "higher"):
        assert verdict.startswith("does not hold"), verdict
    elif {path, jit} == {"lower", "higher"}:
        good, bad = ("jitter", "path length") if jit == "lower" else ("path length", "jitter")
        assert verdict.startswith(f"holds only for {good}; {bad} is higher"), verdict
    cover = next(r for c, r in claims.items() if c.startswith("coverage"))["verdict"]
    lost = [m for m in ("coverage_iou", "perimeter_iou") if way(m) == "lower"]
    assert cover.startswith("does not hold" if lost else "holds"), cover
    for row in claims.values():
        tokens = set(_NUMBER.findall(row["evidence"]))
        have = {
            t
            for name in row["tables"].split(", ")
            for r in _csv_rows(run_dir / f"{name}.csv")
            for c in r
            for t in _NUMBER.findall(c)
        }
        assert tokens <= have, f"{row['claim']}: {tokens - have} in no row of {row['tables']}"


def test_each_cell_records_its_command_and_seed(run_dir):
    specs = build_plan(SIZES["tiny"], 1)
    for spec in specs:
        rec = json.loads((run_dir / "cells" / f"{spec.key}.json").read_text())
        assert rec["status"] == "ok", rec["error"]
        assert rec["seed"] == spec.seed and rec["kwargs"] == spec.kwargs
        assert f"--only {spec.key}" in rec["command"] and "--size tiny" in rec["command"]
    cells = {r["key"]: r for r in _dicts(run_dir / "cells.csv")}
    assert set(cells) == {s.key for s in specs}


def test_a_second_run_without_resume_is_refused(run_dir, capsys):
    code = main(["evaluate", "--size", "tiny", "--seeds", "1", "--out", str(run_dir)])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "--resume" in err and len(err.splitlines()) == 1


def test_resume_recomputes_only_what_is_missing(runs):
    after = {p.name: p.read_text() for p in (runs["out"] / "cells").glob("*.json")}
    assert set(after) == {f"{k}.json" for k in runs["keys"]}
    added = set(after) - set(runs["before"])
    assert len(added) == 1 and next(iter(added)).startswith("rdp_")
    for name, text in runs["before"].items():
        assert after[name] == text, f"{name} was recomputed"


def test_a_failed_cell_gets_its_own_row_and_the_report_still_builds(run_dir, tmp_path):
    out = tmp_path / "failed"
    shutil.copytree(run_dir, out)
    path = next((out / "cells").glob("mission_*naive-edge*.json"))
    rec = json.loads(path.read_text())
    rec.update(status="error", value=None, error="RuntimeError: the cell blew up")
    path.write_text(json.dumps(rec))
    assert (
        main(["evaluate", "--size", "tiny", "--seeds", "1", "--out", str(out), "--report-only"])
        == 0
    )
    fails = _dicts(out / "failures.csv")
    assert [f["key"] for f in fails] == [rec["key"]]
    assert "the cell blew up" in fails[0]["error"]
    claims = {r["claim"]: r for r in _dicts(out / "claims.csv")}
    assert any(r["verdict"].startswith("not") for r in claims.values())
    assert "the cell blew up" in (out / "report.md").read_text()
