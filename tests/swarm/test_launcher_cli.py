"""The swarm/router/agent commands' input checks, the status line and the guidance-loss figure
(no processes are started except where a bad endpoint must be refused)."""

from __future__ import annotations

import pytest

from emberline.cli import main
from swarm.status import format_status, format_summary_table, formation_error_m, guidance_loss


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["swarm", "--agents", "0"], "--agents must be in 1..254"),
        (["swarm", "--scenario", "nowhere"], "unknown scenario 'nowhere'"),
        (["swarm", "--link", "loss=banana"], "bad link spec"),
        (["swarm", "--duration", "10", "--kill-leader-at", "20"], "--kill-leader-at 20.0"),
        (["swarm", "--agents", "1", "--kill-leader-at", "1"], "at least 2 agents"),
        (["agent", "--id", "5", "--agents", "3", "--connect", "tcp/127.0.0.1:1"], "--id must be"),
        (["agent", "--id", "0", "--agents", "3"], "--connect"),
        (["agent", "--id", "0", "--agents", "2", "--connect", "x", "--epoch", "soon"], "--epoch"),
        (["ground", "--connect", "x", "--origin", "91,0,0", "--out", "f.geojson"], "latitude"),
    ],
)
def test_bad_input_is_one_line_on_stderr_and_exit_code_2(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"emberline {argv[0]}: error: ")
    assert message in err
    assert "Traceback" not in err


def test_an_out_of_range_loss_is_rejected_by_the_parser(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["swarm", "--loss", "1.5"])
    assert exc.value.code == 2
    assert "probability" in capsys.readouterr().err


def test_an_agent_with_no_router_to_reach_says_so(capsys):
    import time

    from transport.router import free_tcp_endpoint

    endpoint = free_tcp_endpoint()
    epoch = f"{time.time():.3f}"
    argv = ["agent", "--id", "0", "--agents", "2", "--connect", endpoint, "--epoch", epoch]
    assert main(argv) == 2
    assert endpoint.split("/")[1] in capsys.readouterr().err


def test_a_ground_bridge_with_no_router_to_reach_retries_and_says_so_once(tmp_path, capsys):
    from transport.router import free_tcp_endpoint

    endpoint = free_tcp_endpoint()
    out = tmp_path / "g.geojson"
    argv = ["ground", "--connect", endpoint, "--origin", "1,2,3", "--geojson", str(out)]
    assert main([*argv, "--duration", "2", "--quiet"]) == 0
    err = capsys.readouterr().err
    assert err.count(f"no router at {endpoint} yet; retrying") == 1
    assert "no file written" in err and not out.exists()
    assert "Traceback" not in err


def test_every_option_has_help_text():
    from emberline.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    for name in ("swarm", "router", "agent", "ground"):
        for action in sub.choices[name]._actions:
            assert action.help, f"{name} {action.option_strings} has no help"


def test_status_line_shows_role_mode_age_and_formation_error():
    latest = {
        0: {"role": "leader", "mode": "NOMINAL", "x": 0.0, "y": 0.0},
        1: {
            "role": "follower",
            "mode": "DEGRADED",
            "guidance_age_s": 0.25,
            "x": 3,
            "y": 4,
            "target": [0, 0],
        },
    }
    line = format_status(12.3, 60, latest, 4, dead=[3])
    assert line.startswith("t=  12.3s/60s")
    assert "0:L/NOM" in line and "1:F/DEG" in line and "2:?" in line and "3:x" in line
    assert "age  0.25s" in line and "form   5.0m" in line
    assert formation_error_m(latest[0]) is None


def test_summary_table_lists_the_headline_figures():
    table = format_summary_table(
        {
            "scenario": "calm",
            "seed": 1,
            "n_agents": 3,
            "formation_rms_m": 1.234,
            "guidance_latency_ms": {"p50": 0.5, "p95": 1.0, "p99": 2.0},
            "handovers": [{"t_s": 4.1, "old": 0, "new": 1, "gap_s": 0.8}],
            "kill": {"t_s": 4.0, "agent": 0, "new_leader": 1, "replaced_within_s": 0.9},
        }
    )
    assert "formation RMS" in table and "1.23 m" in table
    assert "0.50 ms / 1.00 ms / 2.00 ms" in table
    assert "0 -> 1" in table and "within 0.90 s" in table


def test_guidance_loss_counts_what_each_follower_missed_while_present():
    leader = {"id": 0, "t_s": 0.0, "sent_guidance": []}
    sent = [{"term": 0, "seq": s, "t_s": 1.0 + 0.5 * s} for s in range(10)]
    records = [
        {**leader, "t_s": 0.0},
        {**leader, "t_s": 10.0, "sent_guidance": sent},
        # follower 1 is there all along and misses seq 3; follower 2 leaves at t = 4
        {"id": 1, "t_s": 0.0, "guidance_rx": [[0, 0, 0, 0, s] for s in range(10) if s != 3]},
        {"id": 1, "t_s": 10.0},
        {"id": 2, "t_s": 0.0, "guidance_rx": [[0, 0, 0, 0, s] for s in range(5)]},
        {"id": 2, "t_s": 4.0},
    ]
    loss = guidance_loss(records)
    assert loss[1] == pytest.approx(1 / 10)
    assert loss[2] == 0.0
    assert 0 not in loss


def test_swarm_and_swarm_inproc_build_the_same_mission_from_the_same_flags(tmp_path, monkeypatch):
    import swarm.inproc
    import swarm.launcher

    seen = {}
    monkeypatch.setattr(
        swarm.inproc,
        "run_mission",
        lambda cfg, progress=None, return_result=False: (
            seen.setdefault("inproc", cfg) and swarm.inproc.MissionResult({})
        ),
    )
    monkeypatch.setattr(
        swarm.launcher.SwarmLauncher,
        "run",
        lambda self: seen.setdefault("zenoh", self.opts) and {},
    )
    argv = ["swarm", "--agents", "3", "--scenario", "calm", "--seed", "7", "--duration", "12"]
    argv += ["--kill-leader-at", "5", "--beacon-hz", "4", "--guidance-hz", "3", "--quiet"]
    argv += ["--formation", "perimeter-slot", "--out", str(tmp_path)]
    argv += ["--set", "wind_mps=8", "--set", 'gnss_schedule=[[2,4,"lost"]]']
    assert main(argv) == 0
    assert main([*argv, "--inproc"]) == 0
    names = ["n_agents", "scenario", "seed", "duration_s", "kill_leader_at_s", "beacon_hz"]
    names += ["guidance_hz", "formation", "out_dir", "scenario_overrides"]
    knobs = (("wind_mps", 8.0), ("gnss_schedule", ((2, 4, "lost"),)))
    expected = [3, "calm", 7, 12.0, 5.0, 4.0, 3.0, "perimeter-slot", str(tmp_path), knobs]
    for config in (seen["zenoh"], seen["inproc"]):
        assert [getattr(config, n) for n in names] == expected


def test_the_launcher_hands_each_agent_the_knobs_and_a_restart_its_airframe_pose():
    import math

    from emberline.cli import build_parser
    from sim.options import scenario_overrides
    from swarm.children import agent_argv
    from swarm.launcher import SwarmOptions
    from swarm.options import start_pose, start_pose_text

    knobs = (("wind_mps", 8.0), ("gnss_schedule", ((2.0, 4.0, "lost"),)), ("radiometric", False))
    argv = agent_argv(SwarmOptions(scenario="calm", scenario_overrides=knobs), 1, "s", "tcp/x:1")
    pose = (-30.5, 12.25, 41.0, math.radians(30.0))  # ENU yaw 30 deg: heading 60 deg
    assert start_pose_text(pose).endswith(",60.000")
    argv.append(f"--start-pose={start_pose_text(pose)}")
    args = build_parser().parse_args(argv)
    assert scenario_overrides(args) == knobs
    assert args.start_pose == pytest.approx(pose)
    with pytest.raises(Exception, match="X,Y,Z,HDG"):
        start_pose("1,2,3")


def test_a_bad_knob_is_one_line_before_anything_starts(capsys):
    assert main(["swarm", "--inproc", "--set", "wind_mps=fast"]) == 2
    assert "bad value 'fast' for knob 'wind_mps'" in capsys.readouterr().err
    assert main(["swarm", "--set", "ffc_schedule=[[5,4]]"]) == 2
    assert "ffc_schedule[0]" in capsys.readouterr().err


def test_an_agent_process_builds_its_agent_config_from_its_options_and_overrides():
    from swarm.process import AgentProcessOptions

    opts = AgentProcessOptions(
        agent_id=2,
        n_agents=3,
        swarm="s1",
        connect=("tcp/127.0.0.1:1",),
        scenario="calm",
        seed=9,
        guidance_hz=3.0,
        beacon_hz=4.0,
        formation="perimeter-slot",
        key=b"k",
        agent_overrides=(("byte_budget", 200),),
    )
    config = opts.agent_config()
    got = (config.agent_id, config.n_agents, config.swarm, config.scenario, config.seed)
    assert got == (2, 3, "s1", "calm", 9)
    assert (config.guidance_hz, config.beacon_hz, config.formation) == (3.0, 4.0, "perimeter-slot")
    assert (config.key, config.byte_budget) == (b"k", 200)


def test_headings_a_person_reads_are_degrees_clockwise_from_north():
    import math

    from swarm.status import heading_deg

    assert heading_deg(0.0) == 90.0  # ENU yaw 0 points east
    assert heading_deg(math.pi / 2) == 0.0  # north
    assert heading_deg(math.pi) == 270.0  # west
    assert heading_deg(-math.pi / 2) == 180.0  # south


def test_the_agent_status_line_shows_its_cell_heading_age_formation_and_peers():
    from swarm.status import format_agent_status, format_agent_summary

    rec = {
        "role": "follower", "mode": "DEGRADED", "guidance_age_s": 0.25, "x": 3, "y": 4,
        "target": [0, 0], "yaw": 0.0, "leader": 0, "term": 2,
        "counters": {"sent": 5, "received": 9, "malformed": 1},
    }  # fmt: skip
    line = format_agent_status(12.3, 30, 1, rec, [0, 2], 3)
    assert line.startswith("t=  12.3s/30s  1:F/DEG  hdg  90")
    assert "age  0.25s" in line and "form   5.0m" in line and "peers 0,2 (2/2)" in line
    assert format_agent_status(1.0, None, 1, None, [], 3) == "t=   1.0s  1:?  peers - (0/2)"
    summary = format_agent_summary(30.0, 1, rec, [0], 3)
    assert summary.startswith("stopped at t=30.00s as follower in DEGRADED (leader 0), term 2")
    assert "sent 5, received 9, malformed 1" in summary


def test_swarm_help_explains_every_status_code_the_line_prints(capsys):
    from swarm.status import LEGEND

    with pytest.raises(SystemExit):
        main(["swarm", "--help"])
    out = capsys.readouterr().out
    assert LEGEND and LEGEND in out  # the table, as written
    for code in ("L ", "F ", "C ", "NOM", "DEG", "HND", "AVD", "SAF", "2:?", "3:x", "age", "form"):
        assert code in LEGEND


@pytest.mark.parametrize("command", ["swarm", "agent", "ground", "router"])
def test_every_long_running_command_says_how_a_signal_ends_it(command, capsys):
    from transport.console import STOP_HELP

    with pytest.raises(SystemExit):
        main([command, "--help"])
    assert " ".join(STOP_HELP.split()) in " ".join(capsys.readouterr().out.split())


def test_swarm_agent_and_ground_share_one_set_of_key_flags():
    from emberline.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")

    def shown(name):
        return {
            flag
            for action in sub.choices[name]._actions
            if action.help != "==SUPPRESS=="
            for flag in action.option_strings
            if flag.startswith(("--key", "--tls"))
        }

    assert shown("swarm") == shown("agent") == shown("ground") == {"--key-file", "--tls"}
