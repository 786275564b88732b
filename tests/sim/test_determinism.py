"""Same scenario and seed give bit-identical worlds and frames in any process."""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import textwrap

import pytest

import sim
from pipeline.camera import CameraPose

SCRIPT = textwrap.dedent(
    """
    import hashlib, sys
    import sim
    from pipeline.camera import CameraPose
    scn = sim.scenario("calm", spot_count=1, spot_window_s=(-60.0, 0.0))
    world = sim.World(scn, seed=11, cache=False)
    rig = sim.SensorRig(world, seed=11)
    x, y = scn.team_start_xy_m
    h = hashlib.sha256(world.arrival_s.tobytes())
    for t in (0.0, 7.5):
        fp = rig.render(CameraPose(x, y, 120.0, yaw_rad=0.3, pitch_rad=-1.4), t)
        for a in (fp.thermal_counts, fp.rgb, fp.truth_thermal, fp.truth_rgb):
            h.update(a.tobytes())
    print(h.hexdigest())
    """
)


def _digest_here(world):
    rig = sim.SensorRig(world, seed=11)
    x, y = world.scenario.team_start_xy_m
    h = hashlib.sha256(world.arrival_s.tobytes())
    for t in (0.0, 7.5):
        fp = rig.render(CameraPose(x, y, 120.0, yaw_rad=0.3, pitch_rad=-1.4), t)
        for a in (fp.thermal_counts, fp.rgb, fp.truth_thermal, fp.truth_rgb):
            h.update(a.tobytes())
    return h.hexdigest()


@pytest.mark.slow
@pytest.mark.xdist_group("determinism")  # a second process rendering: no real-time wait
def test_frames_are_bit_identical_across_processes_and_cache(tmp_path):
    env = dict(os.environ, EMBERLINE_CACHE=str(tmp_path / "other-cache"))
    cwd = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT],
        env=env,
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    theirs = out.stdout.strip()
    scn = sim.scenario("calm", spot_count=1, spot_window_s=(-60.0, 0.0))
    assert _digest_here(sim.World(scn, seed=11, cache=False)) == theirs
    # Through the disk cache (write, then memory-mapped read) the world is the same.
    os.environ["EMBERLINE_CACHE"] = str(tmp_path / "cache")
    try:
        first = sim.World(scn, seed=11)
        second = sim.World(scn, seed=11)
    finally:
        del os.environ["EMBERLINE_CACHE"]
    assert not first.cache_hit and second.cache_hit
    assert _digest_here(second) == theirs


def test_different_seeds_give_different_worlds():
    scn = sim.scenario("calm")
    a = sim.World(scn, seed=0)
    b = sim.World(scn, seed=1)
    assert a.key != b.key
    assert not (a.arrival_s == b.arrival_s).all()


def test_cache_keeps_only_the_most_recent_worlds(tmp_path, monkeypatch):
    from sim.world import _prune_cache

    monkeypatch.setenv("EMBERLINE_CACHE_KEEP", "2")
    for i, key in enumerate(("aaa", "bbb", "ccc", "ddd")):
        for part in ("fuel", "bgra", "ambient", "arrival"):
            f = tmp_path / f"{key}-{part}.npy"
            f.write_bytes(b"x")
            os.utime(f, (1000 + i, 1000 + i))
    _prune_cache(tmp_path, keep_key="aaa")
    left = sorted({p.name.split("-")[0] for p in tmp_path.iterdir()})
    assert left == ["aaa", "ddd"]  # the new world and the most recent other one
    # Building a world prunes too.
    monkeypatch.setenv("EMBERLINE_CACHE", str(tmp_path))
    monkeypatch.setenv("EMBERLINE_CACHE_KEEP", "1")
    world = sim.World(sim.scenario("calm"), seed=0)
    left = {p.name.split("-")[0].split(".")[0] for p in tmp_path.iterdir()}
    assert left == {world.key}
