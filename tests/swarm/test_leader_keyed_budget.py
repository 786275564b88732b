"""``byte_budget`` is the whole on-air Guidance frame: with a key, the key id and tag count,
and a keyed leader's frames stay within it."""

from __future__ import annotations

import pytest

import codec
from swarm.inproc import MissionConfig, run_mission
from tests.swarm._fakes import FakePerception, fake_sim

SECRET = bytes(range(16))


def _guidance_frame_sizes(monkeypatch, **kw) -> list[int]:
    sizes = []
    real_encode = codec.encode

    def encode(msg, *, key=None):
        data = real_encode(msg, key=key)
        if isinstance(msg, codec.Guidance):
            sizes.append(len(data))
        return data

    monkeypatch.setattr(codec, "encode", encode)
    cfg = MissionConfig(n_agents=2, scenario="calm", duration_s=6.0, camera_hz=5.0, **kw)
    run_mission(cfg, sim_api=fake_sim(), perception_factory=FakePerception)
    return sizes


@pytest.mark.parametrize("budget", [60, 250])
def test_a_keyed_leaders_guidance_frames_stay_within_the_byte_budget(budget, monkeypatch):
    sizes = _guidance_frame_sizes(monkeypatch, key=SECRET, byte_budget=budget)
    assert len(sizes) >= 10
    assert max(sizes) <= budget, sizes


def test_a_tight_budget_is_used_up_to_the_tag_not_short_of_it(monkeypatch):
    plain = _guidance_frame_sizes(monkeypatch, byte_budget=60)
    keyed = _guidance_frame_sizes(monkeypatch, key=SECRET, byte_budget=60)
    assert max(plain) <= 60 and max(keyed) <= 60
    # The keyed fit leaves room for the tag only: its frames are as big as the plain
    # ones (within what a coarser simplification step can lose), never 16 B short.
    assert max(keyed) > 60 - 16


def test_the_runtime_no_longer_reads_the_codecs_private_tag_size():
    import swarm.runtime

    assert not hasattr(swarm.runtime, "_auth_bytes")
