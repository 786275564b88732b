"""Authentication from the product: ``--key-file`` (hex or raw secret) on swarm, agent and
ground reaches every codec call; a keyed team delivers guidance, a wrong key makes frames
malformed (agent and ground bridge alike)."""

from __future__ import annotations

import pytest

import codec
from emberline.cli import main
from ground.picture import TeamPicture
from swarm.inproc import MissionConfig, run_mission
from tests.swarm._fakes import FakePerception, fake_sim

SECRET = bytes(range(16))


@pytest.fixture
def key_file(tmp_path):
    path = tmp_path / "swarm.key"
    path.write_text(SECRET.hex() + "\n")
    return path


@pytest.mark.parametrize("command", ["swarm", "agent", "ground"])
def test_a_missing_or_empty_key_file_is_bad_input(command, tmp_path, capsys):
    argv = {
        "swarm": ["swarm", "--inproc"],
        "agent": ["agent", "--id", "0", "--agents", "2", "--connect", "tcp/127.0.0.1:1"],
        "ground": [
            "ground",
            "--connect",
            "tcp/127.0.0.1:1",
            "--origin",
            "1,2,3",
            "--out",
            "f.geojson",
        ],
    }[command]
    assert main([*argv, "--key-file", str(tmp_path / "nope.key")]) == 2
    assert "--key-file" in capsys.readouterr().err
    (tmp_path / "empty.key").write_bytes(b"")
    assert main([*argv, "--key-file", str(tmp_path / "empty.key")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"emberline {command}: error: ") and "empty" in err


def test_swarm_inproc_passes_the_key_to_the_mission(key_file, tmp_path, monkeypatch):
    import swarm.inproc

    seen = []
    monkeypatch.setattr(
        swarm.inproc,
        "run_mission",
        lambda cfg, progress=None, return_result=False: (
            seen.append(cfg) or swarm.inproc.MissionResult({})
        ),
    )
    argv = ["swarm", "--inproc", "--quiet", "--duration", "1", "--out", str(tmp_path)]
    assert main([*argv, "--key-file", str(key_file)]) == 0
    assert seen[0].key == SECRET


def test_swarm_passes_the_key_file_path_to_every_agent_process(key_file, tmp_path, monkeypatch):
    import swarm.launcher

    seen = []
    monkeypatch.setattr(
        swarm.launcher.SwarmLauncher, "run", lambda self: seen.append(self.opts) or {}
    )
    argv = ["swarm", "--quiet", "--duration", "1", "--out", str(tmp_path)]
    assert main([*argv, "--key-file", str(key_file)]) == 0
    launcher = swarm.launcher.SwarmLauncher(seen[0])
    spawned = []
    monkeypatch.setattr(launcher, "_popen", lambda name, argv, **kw: spawned.append(argv))
    launcher._spawn_agent(1)
    i = spawned[0].index("--key-file")
    assert spawned[0][i + 1] == str(key_file.resolve())


def test_agent_builds_its_runtime_with_the_key(key_file, monkeypatch):
    import swarm.process
    import swarm.runtime

    seen = []
    monkeypatch.setattr(swarm.process, "run_agent", lambda opts: seen.append(opts) or 0)
    argv = ["agent", "--id", "1", "--agents", "2", "--connect", "tcp/127.0.0.1:1"]
    assert main([*argv, "--key-file", str(key_file)]) == 0
    assert seen[0].key == SECRET
    monkeypatch.setattr(swarm.runtime, "AgentRuntime", lambda config, start_s: config)
    assert swarm.process._runtime_for(seen[0], 0.0).key == SECRET


def test_ground_passes_the_key_to_the_bridge(key_file, monkeypatch):
    import ground.bridge

    seen = []
    monkeypatch.setattr(ground.bridge, "run_bridge", lambda opts: seen.append(opts.key) or 0)
    argv = ["ground", "--connect", "tcp/127.0.0.1:1", "--origin", "1,2,3", "--out", "f.geojson"]
    assert main([*argv, "--key-file", str(key_file)]) == 0
    assert main([*argv, "--key", SECRET.hex()]) == 0
    assert seen == [SECRET, SECRET]
    assert main([*argv, "--key", "x", "--key-file", str(key_file)]) == 2


def test_a_ground_bridge_with_the_wrong_key_counts_the_guidance_unauthenticated():
    msg = codec.Guidance(
        sender=0,
        seq=1,
        ts_ms=0,
        term=1,
        gsd_m=0.15,
        eps_m=0.45,
        pose=codec.Pose(0.0, 0.0, 80.0, 0.0),
        v_mps=10.0,
        polylines=(codec.Polyline(((0.0, 0.0), (50.0, 0.0), (50.0, 50.0)), True),),
    )
    frame = codec.encode(msg, key=SECRET)
    wrong, right = (TeamPicture(key) for key in (b"other", SECRET))
    wrong.offer("guidance", 0, frame, 0.0)
    assert wrong.guidance is None and wrong.counts["unauthenticated"] == 1
    right.offer("guidance", 0, frame, 0.0)
    assert right.guidance.seq == msg.seq and right.counts["guidance"] == 1


def _keyed_mission(**kw):
    cfg = MissionConfig(n_agents=3, scenario="calm", duration_s=6.0, camera_hz=5.0, **kw)
    return run_mission(
        cfg, sim_api=fake_sim(), perception_factory=FakePerception, return_result=True
    )


def test_a_keyed_team_delivers_guidance():
    res = _keyed_mission(key=SECRET)
    assert res.summary["messages"]["malformed"] == 0
    for a in res.summary["agents"][1:]:
        assert a["guidance_rx"] >= 2.0 * 6 - 3


def test_an_agent_with_another_key_hears_nothing_and_counts_it_malformed():
    res = _keyed_mission(key=SECRET, per_agent=((2, (("key", b"a different secret"),)),))
    agents = {a["id"]: a for a in res.summary["agents"]}
    assert agents[1]["guidance_rx"] >= 2.0 * 6 - 3
    assert agents[2]["guidance_rx"] == 0
    assert res.runtimes[2].counters["malformed"] > 0
