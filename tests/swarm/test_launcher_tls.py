"""``--tls DIR`` from the product: each command takes its own certificate and the directory's
secret, the swarm name comes from the keys, and what cannot work is refused before anything
starts. (The team over TLS with the router's access rules runs in test_launcher_processes.)"""

from __future__ import annotations

import pytest

from codec.keys import read_key_file
from emberline.cli import main
from transport.pki import init_keys


@pytest.fixture(scope="module")
def keys(tmp_path_factory):
    d = tmp_path_factory.mktemp("keys")
    init_keys(d, 3, swarm="field1")
    return d


AGENT = ["agent", "--agents", "3", "--connect", "tcp/127.0.0.1:1"]
GROUND = ["ground", "--connect", "tcp/127.0.0.1:1", "--origin", "1,2,3", "--out", "f.geojson"]


def test_agent_takes_its_own_certificate_the_secret_and_the_swarm(keys, monkeypatch):
    import swarm.process

    seen = []
    monkeypatch.setattr(swarm.process, "run_agent", lambda opts: seen.append(opts) or 0)
    assert main([*AGENT, "--id", "2", "--tls", str(keys)]) == 0
    opts = seen[0]
    assert opts.tls.common_name == "agent-2" and opts.tls.key_path.endswith("agent-2.key")
    assert opts.key == read_key_file(keys / "swarm.key")  # --tls signs every frame
    assert opts.swarm == "field1"


def test_an_explicit_key_file_wins_over_the_directorys_secret(keys, tmp_path, monkeypatch):
    import swarm.process

    seen = []
    monkeypatch.setattr(swarm.process, "run_agent", lambda opts: seen.append(opts) or 0)
    other = tmp_path / "other.key"
    other.write_text("00" * 16)
    assert main([*AGENT, "--id", "0", "--tls", str(keys), "--key-file", str(other)]) == 0
    assert seen[0].key == bytes(16)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--id", "0", "--swarm", "other"], "are for swarm 'field1'"),
        (["--id", "0", "--mode", "peer", "--listen", "tcp/127.0.0.1:0"], "drop --mode peer"),
    ],
)
def test_agent_refuses_what_the_keys_cannot_serve(keys, extra, message, capsys):
    assert main([*AGENT, *extra, "--tls", str(keys)]) == 2
    assert message in capsys.readouterr().err


def test_a_missing_directory_or_certificate_is_named(keys, tmp_path, capsys):
    assert main([*AGENT, "--id", "0", "--tls", str(tmp_path / "none")]) == 2
    assert "keys init" in capsys.readouterr().err
    (keys / "agent-1.pem").rename(keys / "agent-1.pem.bak")
    try:
        assert main([*AGENT, "--id", "1", "--tls", str(keys)]) == 2
        assert "agent-1.pem is missing" in capsys.readouterr().err
    finally:
        (keys / "agent-1.pem.bak").rename(keys / "agent-1.pem")


def test_ground_takes_the_ground_certificate(keys, monkeypatch):
    import ground.bridge

    seen = []
    monkeypatch.setattr(ground.bridge, "run_bridge", lambda opts: seen.append(opts) or 0)
    assert main([*GROUND, "--tls", str(keys)]) == 0
    assert seen[0].tls.common_name == "ground" and seen[0].swarm == "field1"
    assert seen[0].key == read_key_file(keys / "swarm.key")


def test_swarm_passes_the_directory_to_the_router_every_agent_and_the_bridge(
    keys, tmp_path, monkeypatch
):
    import swarm.launcher

    seen = []
    monkeypatch.setattr(
        swarm.launcher.SwarmLauncher, "run", lambda self: seen.append(self.opts) or {}
    )
    argv = ["swarm", "--agents", "3", "--quiet", "--duration", "1", "--out", str(tmp_path)]
    assert main([*argv, "--tls", str(keys), "--ground", "--geojson", str(tmp_path / "f.json")]) == 0
    launcher = swarm.launcher.SwarmLauncher(seen[0])
    assert launcher.swarm == "field1" and launcher.endpoint.startswith("tls/")
    spawned = []
    monkeypatch.setattr(launcher, "_popen", lambda name, argv, **kw: spawned.append(argv))
    launcher._spawn_agent(1)
    from swarm.children import ground_argv

    spawned.append(ground_argv(launcher.opts, launcher.swarm, launcher.endpoint))
    for argv in spawned:
        assert argv[argv.index("--tls") + 1] == str(keys.resolve())


def test_swarm_refuses_more_agents_than_certificates_and_tls_inproc(keys, tmp_path, capsys):
    argv = ["swarm", "--quiet", "--duration", "1", "--out", str(tmp_path), "--tls", str(keys)]
    assert main([*argv, "--agents", "4"]) == 2
    assert "for 3 agents" in capsys.readouterr().err
    assert main([*argv, "--agents", "2", "--inproc"]) == 2
    assert "--inproc" in capsys.readouterr().err


def test_keys_init_from_the_command_line(tmp_path, capsys):
    d = tmp_path / "k"
    assert main(["keys", "init", str(d), "--agents", "2", "--host", "10.0.0.5"]) == 0
    assert (d / "agent-1.pem").exists() and not (d / "agent-2.pem").exists()
    assert main(["keys", "init", str(d), "--agents", "2"]) == 2
    assert "--force" in capsys.readouterr().err
    assert main(["keys", "init", str(d), "--agents", "2", "--force"]) == 0
    assert main(["keys", "init", str(tmp_path / "x"), "--agents", "0"]) == 2
