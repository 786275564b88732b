"""The in-process mission's live status line and summary table tell the truth about simulated
time: the formation error is shown, and a zero 'latency' on simulated time is not a figure."""

from __future__ import annotations

from agents.inproc import MissionConfig, run_mission
from agents.status import format_status, format_summary_table
from tests.agents._fakes import FakePerception, fake_sim


def test_inproc_status_line_shows_the_formation_error_once_followers_have_targets():
    lines = []

    def progress(st: dict) -> None:
        latest = {a["id"]: a for a in st["agents"] if a.get("alive")}
        lines.append(format_status(st["t_s"], st["duration_s"], latest, 3))

    cfg = MissionConfig(n_agents=3, scenario="wind-driven", camera_hz=5.0, duration_s=6.0)
    run_mission(cfg, progress=progress, sim_api=fake_sim(), perception_factory=FakePerception)
    assert len(lines) >= 2
    assert "form   -" not in lines[-1], lines
    assert "m" in lines[-1].split("form")[-1]


def _summary(**kw) -> dict:
    return {"scenario": "calm", "seed": 0, "n_agents": 2, **kw}


def test_zero_latency_on_simulated_time_is_shown_as_not_applicable():
    zero = {"p50": 0.0, "p95": 0.0, "p99": 0.0}
    table = format_summary_table(_summary(transport="inproc", guidance_latency_ms=zero))
    assert "n/a (simulated time)" in table and "0.00 ms" not in table


def test_simulated_link_delay_is_shown_and_marked():
    lat = {"p50": 20.0, "p95": 25.0, "p99": 30.0}
    table = format_summary_table(_summary(transport="inproc", guidance_latency_ms=lat))
    assert "20.00 ms / 25.00 ms / 30.00 ms (simulated link delay)" in table


def test_process_missions_print_latency_as_measured():
    lat = {"p50": 0.0, "p95": 0.5, "p99": 1.0}
    table = format_summary_table(_summary(guidance_latency_ms=lat))
    assert "0.00 ms / 0.50 ms / 1.00 ms" in table and "n/a" not in table
