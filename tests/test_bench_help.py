"""Every benchmark's ``--help``: it exits 0 and its description is whole sentences.

The parsers are imported (``build_parser()`` in each module), not run in 13 processes, so this
stays fast. Also: codec_bench's table keeps its columns apart and its goal lines say whether
the goal was met.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import re

import pytest

import bench
from bench._cli import description

#: ``python -m bench`` and every module beside it (``_cli`` is the helper, not a command)
MODULES = [
    "bench.__main__",
    *sorted(
        f"bench.{m.name}"
        for m in pkgutil.iter_modules(bench.__path__)
        if m.name not in ("__main__", "_cli")
    ),
]

#: how a description cut mid-sentence ends (the bug this guards against)
CUT = re.compile(r"(,|\band|\bor|\bfor|\bthe|\bof|\bto|\bwith)\s*$")


def test_every_benchmark_is_found():
    assert {"bench.codec_bench", "bench.sim_bench", "bench.transport_bench"} <= set(MODULES)
    assert "bench.record_bench" in MODULES
    assert "bench.grid_bench" in MODULES
    assert len(MODULES) >= 12


@pytest.mark.parametrize("name", MODULES)
def test_help_exits_0_with_a_whole_sentence(name, capsys):
    parser = importlib.import_module(name).build_parser()
    assert isinstance(parser, argparse.ArgumentParser)
    text = parser.description or ""
    assert text.endswith("."), f"{name}: description ends mid-sentence: {text[-40:]!r}"
    assert not CUT.search(text.rstrip(".")), text
    assert parser.prog.startswith("python -m bench"), parser.prog
    with pytest.raises(SystemExit) as exc:
        parser.parse_args(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: python -m bench")
    assert " ".join(text.split()[-3:]) in " ".join(out.split())


def test_description_joins_a_wrapped_first_paragraph():
    doc = """Codec benchmark: bytes against TWKB and MAVLink, and
encode/decode time, on synthetic fronts.

More detail that is not part of the description.
"""
    got = description(doc)
    assert got == (
        "Codec benchmark: bytes against TWKB and MAVLink, and encode/decode time, on "
        "synthetic fronts."
    )


def test_codec_table_keeps_columns_apart():
    from bench.codec_bench import format_table

    rows = [["K", "encode", "decode"], ["64", "918.8 / 1470.0", "1470.0 / 1740.0"]]
    lines = format_table(rows)
    assert lines[1] == "64  918.8 / 1470.0  1470.0 / 1740.0"
    assert "918.81470.0" not in "".join(lines)
    # every column right-aligned to the same end
    ends = [[m.end() for m in re.finditer(r"\S+(?: / \S+)?", line)] for line in lines]
    assert ends[0][1:] == ends[1][1:]


def test_codec_goal_lines_say_met_or_not():
    from bench.codec_bench import goal_mark

    assert goal_mark(0.755, 0.75) == "goal <= 0.75: NOT met"
    assert goal_mark(0.75, 0.75) == "goal <= 0.75: met"
    assert goal_mark(1.55, 0.5) == "goal <= 0.5: NOT met"
