"""Bad command-line input ends in one ``emberline <cmd>: error: ...`` line and exit code 2,
never a traceback from deep inside the runtime, the filesystem or Zenoh."""

from __future__ import annotations

import pytest

from agents.cli import main
from agents.runtime import BEACON_HZ_MAX, GUIDANCE_HZ_MAX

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
    from agents.runtime import AgentConfig, ConfigError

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
