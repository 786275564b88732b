"""Attackers on the bus: a team of real processes signing its frames over plain TCP (the
insecure mode: anyone can reach the router), and ``python -m swarm.attacker`` beside it,
claiming the leader's id. Every forged, unsigned, replayed, bit-flipped and flooded frame must be
rejected and counted, with no handover and the followers still on the real leader.

The flood here runs at 1000 frames/s, not the attacker's default 5000: on this host the
attacker and the router forwarding its flood share the team's two cores (with the rest of the
suite and, in CI, a busy core), which a radio attacker never does; starved of CPU, the leader
went silent for up to 1.9 s at 5000/s (0.5-1.05 s at 1000/s). What a 5000/s flood costs the
team is measured by ``python -m bench.attack_bench``."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from swarm.launcher import SwarmLauncher, SwarmOptions

pytestmark = pytest.mark.slow

DURATION_S = 11.0


@pytest.fixture(scope="module")
def attacked(tmp_path_factory):
    out = tmp_path_factory.mktemp("attacked")
    key_file = out / "swarm.key"
    key_file.write_text("8899aabbccddeeff0011223344556677\n")
    launcher = SwarmLauncher(
        SwarmOptions(
            n_agents=3,
            scenario="calm",
            duration_s=DURATION_S,
            out_dir=str(out),
            key_file=str(key_file),
        )
    )
    attacker = None
    try:
        launcher.start()
        argv = ["--connect", launcher.endpoint, "--swarm", launcher.swarm, "--as", "0"]
        argv += ["--listen-s", "2.5", "--flood-s", "2", "--flood-hz", "1000"]
        attacker = subprocess.Popen(
            [sys.executable, "-m", "swarm.attacker", *argv], stdout=subprocess.PIPE, text=True
        )
        summary = launcher.run()
        report_line, _ = attacker.communicate(timeout=30)
    finally:
        launcher.stop()
        if attacker is not None and attacker.poll() is None:
            attacker.kill()
    return launcher, summary, json.loads(report_line.strip().splitlines()[-1])


def test_the_attacker_heard_the_team_and_sent_every_attack(attacked):
    _launcher, summary, report = attacked
    assert report["heard"] > 0, report
    assert all(report["sent"][k] > 0 for k in report["sent"]), report
    assert report["flood_hz"] >= 800, report  # the flood ran at (about) its rate
    # what the router let through under the leader's id was dropped by the leader's own bus
    assert summary["bus"]["0"]["self"] > 0, summary["bus"]["0"]


def test_every_attack_is_rejected_and_counted_by_reason(attacked):
    _launcher, summary, _report = attacked
    rejected = summary["rejected"]
    assert rejected["bad_tag"] > 0  # forged with a made-up key, and flipped with the CRC fixed
    assert rejected["unsigned"] > 0
    assert rejected["replay"] > 0
    assert rejected["malformed"] > 0  # flipped: the CRC fails


def test_no_forgery_is_accepted_and_no_handover_happens(attacked):
    launcher, summary, _report = attacked
    assert summary["handovers"] == []
    terms = {
        g[3] for r in launcher.truth_records() if r["id"] != 0 for g in r.get("guidance_rx", [])
    }
    assert len(terms) == 1  # the real leader's term only: a forged one is 5 higher or more
    for follower in (1, 2):
        late = [
            g
            for r in launcher.truth_records()
            if r["id"] == follower
            for g in r.get("guidance_rx", [])
            if g[0] > DURATION_S - 2.0
        ]
        assert late and all(g[2] == 0 for g in late), f"agent {follower} lost its leader"
