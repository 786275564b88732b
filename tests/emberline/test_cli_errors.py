"""Bad command-line input ends in one ``emberline <cmd>: error: ...`` line and exit code 2,
never a traceback from deep inside the runtime, the filesystem or Zenoh."""

from __future__ import annotations

import pytest

from emberline.cli import main
from swarm.config import BEACON_HZ_MAX, GUIDANCE_HZ_MAX

_AGENT = ["agent", "--id", "0", "--agents", "2", "--connect", "tcp/127.0.0.1:1"]


def _parser_error(argv, capsys) -> str:
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return err


@pytest.mark.parametrize(
    "argv",
    [
        ["swarm", "--inproc", "--guidance-hz", "1000"],
        ["swarm", "--inproc", "--beacon-hz", "1000"],
        ["swarm", "--guidance-hz", "1000"],
        ["swarm", "--beacon-hz", "0"],
        [*_AGENT, "--beacon-hz", "1000"],
        [*_AGENT, "--guidance-hz", "1000"],
    ],
)
def test_a_rate_beyond_the_runtime_limit_is_refused_at_parse_time(argv, capsys):
    err = _parser_error(argv, capsys)
    option = next(a for a in argv if a.endswith("-hz"))
    limit = BEACON_HZ_MAX if option == "--beacon-hz" else GUIDANCE_HZ_MAX
    assert f"emberline {argv[0]}: error: argument {option}" in err
    assert f"(0, {limit:g}]" in err


def test_the_limits_the_cli_enforces_are_the_ones_agent_config_enforces():
    from swarm.config import AgentConfig, ConfigError

    AgentConfig(agent_id=0, n_agents=2, beacon_hz=BEACON_HZ_MAX, guidance_hz=GUIDANCE_HZ_MAX)
    with pytest.raises(ConfigError):
        AgentConfig(agent_id=0, n_agents=2, beacon_hz=BEACON_HZ_MAX * 1.01)
    with pytest.raises(ConfigError):
        AgentConfig(agent_id=0, n_agents=2, guidance_hz=GUIDANCE_HZ_MAX * 1.01)


def test_trials_refuses_a_beacon_rate_beyond_the_runtime_limit(capsys):
    assert main(["trials", "--beacon-hz", "100"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("emberline trials: error: --beacon-hz 100")
    assert f"(0, {BEACON_HZ_MAX:g}]" in err


def _error_line(argv, capsys) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"emberline {argv[0]}: error: ")
    assert "Traceback" not in err
    return err


def test_swarm_out_naming_an_existing_file_is_refused_before_the_mission(tmp_path, capsys):
    path = tmp_path / "taken"
    path.write_text("x")
    err = _error_line(["swarm", "--inproc", "--out", str(path)], capsys)
    assert "--out" in err and "not a directory" in err
    assert path.read_text() == "x"


def test_swarm_out_that_cannot_be_created_is_refused(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    err = _error_line(["swarm", "--inproc", "--out", str(blocker / "sub")], capsys)
    assert "--out" in err and "cannot create" in err


def test_ground_out_in_a_missing_directory_is_refused_up_front(tmp_path, capsys):
    out = tmp_path / "nonexistent" / "g.geojson"
    argv = ["ground", "--connect", "tcp/127.0.0.1:1", "--origin", "1,2,3", "--geojson", str(out)]
    err = _error_line(argv, capsys)
    assert "--geojson" in err and "does not exist" in err


def test_ground_connect_that_is_not_an_endpoint_is_refused(tmp_path, capsys):
    argv = ["ground", "--connect", "bogus", "--origin", "1,2,3", "--out", str(tmp_path / "g")]
    err = _error_line(argv, capsys)
    assert "--connect 'bogus'" in err and "<protocol>/<address>" in err


@pytest.mark.parametrize("epoch", ["0", "1e12", "nan"])
def test_agent_epoch_far_from_now_is_refused(epoch, capsys):
    err = _error_line([*_AGENT, "--epoch", epoch], capsys)
    assert "--epoch" in err and "more than a day" in err


def test_loss_given_by_both_loss_and_link_names_the_two_options(capsys):
    for link in ("loss=0.2", "ge:loss=0.2,burst=3"):
        err = _error_line(["swarm", "--loss", "0.1", "--link", link], capsys)
        assert "--loss and --link both set the loss; give one" in err


def test_loss_with_a_link_that_sets_no_loss_is_combined(capsys, monkeypatch):
    import argparse

    from swarm.options import link_text

    args = argparse.Namespace(link="delay=20ms", loss=0.1)
    assert link_text(args) == "delay=20ms;loss=0.1"
