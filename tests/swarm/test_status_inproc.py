"""The in-process mission's live status line and summary table tell the truth about simulated
time: the formation error is shown, and a zero 'latency' on simulated time is not a figure."""

from __future__ import annotations

from swarm.inproc import MissionConfig, run_mission
from swarm.status import format_status, format_summary_table
from tests.swarm._fakes import FakePerception, fake_sim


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


def test_outputs_line_gives_the_full_path_of_every_file_written(tmp_path, capsys, monkeypatch):
    from emberline.cli import main

    monkeypatch.chdir(tmp_path)
    assert main(["swarm", "--inproc", "--agents", "2", "--duration", "3", "--out", "run"]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("outputs: "))
    paths = line.removeprefix("outputs: ").split(", ")
    run = tmp_path.resolve() / "run"
    assert paths[:3] == [str(run / n) for n in ("summary.json", "events.jsonl", "tracks.png")]
    assert all(p.startswith("/") for p in paths)


def test_output_paths_list_truth_and_logs_of_a_process_mission(tmp_path):
    from swarm.console import output_paths

    for name in ("summary.json", "events.jsonl", "tracks.png", "truth.jsonl"):
        (tmp_path / name).write_text("")
    (tmp_path / "logs").mkdir()
    out = tmp_path.resolve()
    assert output_paths(tmp_path) == [
        *(str(out / n) for n in ("summary.json", "events.jsonl", "tracks.png", "truth.jsonl")),
        f"{out / 'logs'}/",
    ]


def test_the_collision_figure_says_its_definition_and_the_agents_alarms():
    table = format_summary_table(
        _summary(
            collision_violations=0,
            collision_buffer_m=8.0,
            collision_layer_m=6.0,
            buffer_breach_events=2,
        )
    )
    line = next(x for x in table.splitlines() if x.startswith("collision violations"))
    assert "0 (samples closer than 8 m horizontally and 6 m vertically)" in line
    assert "2 buffer alarm(s) -> AVOID" in line
