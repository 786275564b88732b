"""Real processes: a Zenoh router, 3 agents and the ground bridge on a free loopback port, every
link mutual TLS with the router enforcing the access rules and every frame signed (``--tls``,
keys from ``transport.pki``); the leader is killed with SIGKILL mid-run; every survivor must
then receive a new leader's guidance; the bridge writes the fire map; nothing is left running
afterwards. Every wait is a bounded poll on a condition."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import psutil
import pytest

from swarm.launcher import SwarmLauncher, SwarmOptions
from transport.pki import init_keys

pytestmark = pytest.mark.slow

KILL_AT_S = 4.0
DURATION_S = 9.0


def _gone(pids) -> bool:
    for pid in pids:
        try:
            if psutil.Process(pid).status() != psutil.STATUS_ZOMBIE:
                return False
        except psutil.NoSuchProcess:
            continue
    return True


@pytest.fixture(scope="module")
def mission(tmp_path_factory):
    out = tmp_path_factory.mktemp("swarm")
    keys = out / "keys"
    init_keys(keys, 3, swarm="secure1")
    launcher = SwarmLauncher(
        SwarmOptions(
            n_agents=3,
            scenario="calm",
            duration_s=DURATION_S,
            kill_leader_at_s=KILL_AT_S,
            out_dir=str(out),
            key_file=str(keys / "swarm.key"),  # an authenticated swarm
            tls_dir=str(keys),
            ground_argv=("--geojson", str(out / "fire.geojson"), "--quiet"),
        )
    )
    summary = launcher.run()
    return launcher, summary, out


def _guidance_rx(launcher, agent_id):
    return [
        g for r in launcher.truth_records() if r["id"] == agent_id for g in r.get("guidance_rx", [])
    ]


def test_agents_run_as_separate_processes(mission):
    launcher, summary, _ = mission
    pids = [a["pid"] for a in summary["agents"]]
    assert len(set(pids)) == 3
    assert os.getpid() not in pids
    assert launcher.router.pid not in pids


def test_followers_receive_the_first_leaders_guidance(mission):
    launcher, summary, _ = mission
    assert summary["messages"]["malformed"] == 0  # every agent uses the swarm's key
    for follower in (1, 2):
        before_kill = [g for g in _guidance_rx(launcher, follower) if g[0] < KILL_AT_S]
        assert any(g[2] == 0 for g in before_kill), f"agent {follower} got no guidance from 0"


def test_a_killed_leader_is_replaced_and_every_survivor_hears_the_new_one(mission):
    launcher, summary, _ = mission
    assert launcher.killed["agent"] == 0
    new_leaders = {h["new"] for h in summary["handovers"] if h["t_s"] >= KILL_AT_S - 0.1}
    assert len(new_leaders) >= 1
    new = summary["kill"]["new_leader"]
    assert new in (1, 2)
    survivor = ({1, 2} - {new}).pop()
    after = [g for g in _guidance_rx(launcher, survivor) if g[0] > KILL_AT_S]
    assert any(g[2] == new and g[3] >= 1 for g in after)
    assert summary["kill"]["replaced_within_s"] is not None


def test_survivors_stop_cleanly_and_flush_final_counters(mission):
    launcher, _, _ = mission
    for i in (1, 2):
        assert launcher.agents[i].popen.returncode == 0
        assert launcher.finals[i]["final"] is True
        assert launcher.finals[i]["counters"]["received"] > 0
    assert launcher.agents[0].popen.returncode == -signal.SIGKILL


def test_the_bridge_beside_the_team_writes_the_fire_map_and_the_summary_has_its_figures(mission):
    import json

    launcher, summary, out = mission
    assert launcher.ground.popen.returncode in (0, -signal.SIGTERM, 128 + signal.SIGTERM)
    kinds = {
        f["properties"]["kind"] for f in json.loads((out / "fire.geojson").read_text())["features"]
    }
    assert {"fire_map", "uav"} <= kinds
    fire = summary["fire_map"]
    assert fire["fire_map_views"] > 0 and 0.0 < fire["coverage_5min"] <= 1.0
    assert (out / "coverage.png").exists()


def test_no_process_is_left_behind(mission):
    launcher, _, _ = mission
    assert _gone(launcher.pids().values())
    assert psutil.Process().children(recursive=True) == []


def test_outputs_are_written(mission):
    _, summary, out = mission
    for name in ("summary.json", "events.jsonl", "tracks.png"):
        assert (out / name).stat().st_size > 0
    assert summary["transport"] == "zenoh"
    assert summary["transport_latency_ms"]["n"] > 0


def test_stopping_early_leaves_no_process_behind(tmp_path):
    launcher = SwarmLauncher(SwarmOptions(n_agents=2, scenario="calm", out_dir=str(tmp_path)))
    launcher.start()
    pids = list(launcher.pids().values())
    assert all(psutil.pid_exists(p) for p in pids)
    launcher.stop()
    launcher.stop()  # idempotent
    assert _gone(pids)
    assert psutil.Process().children(recursive=True) == []


def test_ctrl_c_on_the_command_stops_everything_and_writes_outputs(tmp_path):
    cmd = [sys.executable, "-m", "emberline", "swarm", "--agents", "2", "--scenario", "calm"]
    cmd += ["--duration", "60", "--out", str(tmp_path), "--quiet"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        me = psutil.Process(proc.pid)
        deadline = time.monotonic() + 60
        # Wait until both agents are running (their logs say so), then interrupt.
        while time.monotonic() < deadline:
            logs = [tmp_path / "logs" / f"agent{i}.log" for i in (0, 1)]
            if all(p.exists() and b"running" in p.read_bytes() for p in logs):
                break
            time.sleep(0.05)
        children = [c.pid for c in me.children(recursive=True)]
        assert len(children) == 3
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err.decode()
    assert b"interrupted" in err
    assert b"formation RMS" in out
    assert _gone(children)
    assert (tmp_path / "summary.json").exists()


def test_the_process_summary_follows_the_one_schema(mission):
    from tests.swarm._schema import check_summary_file

    _launcher, _summary, out = mission
    written = check_summary_file(out / "summary.json")
    assert written["transport"] == "zenoh" and written["transport_latency_ms"]["p50"] is not None
    assert written["guidance_loss"] and written["guidance_loss_max"] is not None
