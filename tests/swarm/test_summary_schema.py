"""One summary.json shape for both modes: the in-process mission writes what the process
launcher writes (per-link netem counters keyed "sender->receiver", each follower's guidance
loss, null where simulated time measures nothing), and the schema turns away a wrong shape.
The process mode is validated by the real-process mission tests (chaos, launcher)."""

from __future__ import annotations

import copy

import jsonschema
import pytest

from swarm.inproc import MissionConfig, run_mission
from tests.swarm._schema import SCHEMA, check_summary_file


@pytest.fixture(scope="module")
def inproc_summary(tmp_path_factory):
    out = tmp_path_factory.mktemp("schema")
    cfg = MissionConfig(
        n_agents=3,
        scenario="calm",
        duration_s=6.0,
        camera_hz=2.0,
        link_spec="loss=0.1",
        out_dir=str(out),
    )
    run_mission(cfg)
    return check_summary_file(out / "summary.json")


def test_the_in_process_summary_has_the_process_shape(inproc_summary):
    s = inproc_summary
    assert s["transport"] == "inproc"
    agents_links = {f"{a}->{b}" for a in range(3) for b in range(3) if a != b}
    assert agents_links <= set(s["link_stats"])  # and the ground station's (id 254) links
    assert all("dropped" in v and "offered" in v for v in s["link_stats"].values())
    assert set(s["guidance_loss"]) == {"1", "2"} and s["guidance_loss_max"] is not None
    assert s["guidance_latency_ms"] is None and s["transport_latency_ms"] is None
    assert s["collision_definition"].startswith("10 Hz samples")


def test_figures_are_rounded_at_the_source(inproc_summary):
    def floats(obj):
        if isinstance(obj, dict):
            for v in obj.values():
                yield from floats(v)
        elif isinstance(obj, list):
            for v in obj:
                yield from floats(v)
        elif isinstance(obj, float):
            yield obj

    assert all(abs(v) >= 1e-6 or v == 0.0 for v in floats(inproc_summary))
    assert inproc_summary["min_separation_m"] == round(inproc_summary["min_separation_m"], 3)


@pytest.mark.parametrize(
    ("change", "field"),
    [
        (lambda s: s.pop("guidance_loss"), "guidance_loss"),
        (lambda s: s.update(link_stats={"total": {"dropped": 1}}), "total"),
        (lambda s: s["messages"].update(sent=-1), "-1"),
        (lambda s: s.update(transport="udp"), "udp"),
    ],
)
def test_the_schema_turns_away_a_summary_of_another_shape(inproc_summary, change, field):
    bad = copy.deepcopy(inproc_summary)
    change(bad)
    with pytest.raises(jsonschema.ValidationError, match=field):
        jsonschema.validate(bad, SCHEMA)
