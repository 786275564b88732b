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


def test_events_start_with_each_agents_initial_state_and_record_changes_only(tmp_path):
    import json

    cfg = MissionConfig(
        n_agents=3, scenario="calm", duration_s=8.0, camera_hz=2.0, kill_leader_at_s=3.0,
        out_dir=str(tmp_path),
    )  # fmt: skip
    run_mission(cfg)
    events = [json.loads(x) for x in (tmp_path / "events.jsonl").read_text().splitlines()]
    starts = {e["agent"]: e for e in events if e["kind"] == "start"}
    assert set(starts) == {0, 1, 2}
    assert starts[0]["role"] == "leader" and starts[1]["role"] == "follower"
    assert all(0.0 <= e["heading_deg"] < 360.0 and "x_m" in e for e in starts.values())
    for agent in range(3):  # the first line of each agent is its start
        assert next(e for e in events if e.get("agent") == agent)["kind"] == "start"
    roles = [e for e in events if e["kind"] == "role"]
    assert roles and all(e["old"] != e["new"] for e in roles)
    assert any(e["kind"] == "leader_adopted" for e in events)  # followers took the new leader


def test_origin_moves_the_missions_wgs84_frame(tmp_path):
    from emberline.cli import build_parser
    from sim.options import scenario_overrides

    args = build_parser().parse_args(["swarm", "--origin", "45.5,6.1,300", "--set", "wind_mps=2"])
    knobs = dict(scenario_overrides(args))
    assert knobs == {
        "wind_mps": 2.0, "origin_lat_deg": 45.5, "origin_lon_deg": 6.1, "origin_alt_m": 300.0,
    }  # fmt: skip
    args = build_parser().parse_args(["trials", "--origin", "45.5,6.1"])
    assert dict(scenario_overrides(args))["origin_alt_m"] == 0.0
