"""Every argument error is one stderr line, ``emberline <cmd>: error: <msg> (see emberline <cmd>
--help)``, exit status 2: what argparse refuses and what the handlers refuse alike."""

from __future__ import annotations

import pytest

from emberline.cli import main

_AGENT = ["agent", "--id", "0", "--agents", "2", "--connect", "tcp/127.0.0.1:1"]
_GROUND = ["ground", "--connect", "tcp/127.0.0.1:1", "--origin", "1,2,3"]


@pytest.mark.parametrize(
    "argv",
    [
        ["swarm", "--duration", "-5"],
        ["swarm", "--loss", "1.5"],
        ["swarm", "--beacon-hz", "100"],
        ["swarm", "--agents", "many"],
        ["swarm", "--bogus"],
        ["swarm", "--agents", "0"],
        ["swarm", "--scenario", "nowhere"],
        [*_AGENT, "--beacon-hz", "100"],
        ["agent", "--agents", "2"],
        [*_AGENT, "--epoch", "soon"],
        [*_GROUND, "--duration", "-1"],
        [*_GROUND, "--http", "nowhere"],
        ["router"],
        ["router", "--listen", "tcp/127.0.0.1:1", "--no-truth"],
    ],
)
def test_a_bad_argument_is_one_line_pointing_at_the_commands_help(argv, capsys):
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's refusals exit from inside parse_args
        code = exc.code
    assert code == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"emberline {argv[0]}: error: ")
    assert lines[0].endswith(f" (see emberline {argv[0]} --help)")
    assert "usage:" not in lines[0]


def test_a_subcommand_of_a_subcommand_points_at_its_own_help(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["keys", "init"])
    assert exc.value.code == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith("emberline keys init: error: ")
    assert line.endswith("(see emberline keys init --help)")


def test_an_unknown_command_points_at_the_top_level_help(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["nosuch"])
    assert exc.value.code == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith("emberline: error: ") and line.endswith("(see emberline --help)")
