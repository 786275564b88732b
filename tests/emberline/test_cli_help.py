"""``--help`` of the swarm, router, agent and ground commands says what each is for."""

from __future__ import annotations

import pytest

from emberline.cli import main


def _help(command: str, capsys) -> str:
    import os

    columns = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = "1000"  # one line per option: no word split at a hyphen
    try:
        with pytest.raises(SystemExit) as exc:
            main([command, "--help"])
    finally:
        if columns is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = columns
    assert exc.value.code == 0
    return " ".join(capsys.readouterr().out.split())


@pytest.mark.parametrize("command", ["swarm", "router", "agent", "ground"])
def test_every_command_has_a_description_with_an_example(command, capsys):
    text = _help(command, capsys)
    assert f"Example: emberline {command} " in text


def test_swarm_description_says_what_inproc_does_instead(capsys):
    text = _help("swarm", capsys)
    assert "With --inproc no router or process is started" in text
    assert "simulated time" in text


@pytest.mark.parametrize("command", ["swarm", "agent", "ground", "trials"])
def test_scenario_names_in_help_are_the_sims_scenarios(command, capsys):
    import sim

    text = _help(command, capsys)
    assert ", ".join(sim.SCENARIOS) in text


@pytest.mark.parametrize("command", ["agent", "ground"])
def test_duration_help_shows_its_default(command, capsys):
    text = _help(command, capsys)
    assert "(default: run until SIGTERM or Ctrl-C)" in text


def test_ground_origin_help_says_it_must_match_the_scenario(capsys):
    text = _help("ground", capsys)
    assert "must match the origin of the scenario" in text


def test_ground_origin_defaults_to_the_scenarios_origin(tmp_path, monkeypatch):
    import ground.bridge
    import sim

    seen = {}

    def fake_run_ground(opts):
        seen.update(vars(opts))
        return 0

    monkeypatch.setattr(ground.bridge, "run_bridge", fake_run_ground)
    out = str(tmp_path / "g.geojson")
    argv = ["ground", "--connect", "tcp/127.0.0.1:1", "--scenario", "calm", "--out", out]
    assert main(argv) == 0
    sc = sim.scenario("calm")
    origin = seen["origin"]
    assert (origin.lat_deg, origin.lon_deg, origin.alt_m) == (
        sc.origin_lat_deg,
        sc.origin_lon_deg,
        sc.origin_alt_m,
    )
    assert main([*argv, "--origin", "10,20,30"]) == 0
    assert (seen["origin"].lat_deg, seen["origin"].lon_deg) == (10.0, 20.0)


def test_ground_with_an_unknown_scenario_is_an_error_line(tmp_path, capsys):
    argv = ["ground", "--connect", "tcp/127.0.0.1:1", "--scenario", "nowhere"]
    assert main([*argv, "--out", str(tmp_path / "g")]) == 2
    assert capsys.readouterr().err.startswith("emberline ground: error: unknown scenario")
