"""The flight recorder's cost and size: its CPU against an agent's on a team of agent
processes at N = 4 and 16, the launcher's CPU with and without it, and mission.mcap's size per
minute of mission with and without the leader's frames.

Overhead (``--sizes 4,16``, ``--duration`` s each): the same process mission is flown with the
recorder on and off (``SwarmOptions.record``) in the same run. With it on, the time spent inside
``MissionRecorder`` (``perf_counter``: protobuf, geodesy, zstd, writes, the truth perimeter;
its CPU plus any preemption, so an upper bound) is compared with each agent process's CPU over
the same wall time (psutil user + system): against one mean agent, and per agent recorded (the
recorder's time over N, against an agent: the goal of at most 5 %). The launcher process's
whole CPU with and without recording is the baseline the same run measures.

Size (``--size-agents``, ``--size-duration`` s, in-process on simulated time, no wall-clock
cost): mission.mcap's bytes per minute of mission without frames and with the leader's frames at
``--frames-hz``; and the recorder's CPU per simulated second there.

    python -m bench.record_bench [--sizes 4,16] [--duration 20] [--size-duration 30]
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time

from bench._cli import write_report

GOAL_PCT = 5.0


def _sizes(text: str) -> list[int]:
    return [int(v) for v in text.split(",") if v.strip()]


def measure_processes(n_agents: int, duration_s: float, scenario: str, record: bool) -> dict:
    import psutil

    from swarm.launcher import SwarmLauncher, SwarmOptions

    out = tempfile.mkdtemp(prefix=f"record-bench-{n_agents}-")
    launcher = SwarmLauncher(
        SwarmOptions(
            n_agents=n_agents,
            scenario=scenario,
            duration_s=duration_s,
            out_dir=out,
            record=record,
        )
    )
    me = psutil.Process(os.getpid())
    try:
        launcher.start()
        procs = {i: psutil.Process(c.pid) for i, c in launcher.agents.items()}
        cpu0 = {i: sum(p.cpu_times()[:2]) for i, p in procs.items()}
        me0 = sum(me.cpu_times()[:2])
        rec0 = launcher.recorder.busy_s if launcher.recorder else 0.0
        t0 = time.monotonic()
        launcher.watch()
        wall = time.monotonic() - t0
        agent_cpu = {i: (sum(p.cpu_times()[:2]) - cpu0[i]) / wall for i, p in procs.items()}
        launcher_cpu = (sum(me.cpu_times()[:2]) - me0) / wall
        rec_cpu = ((launcher.recorder.busy_s - rec0) / wall) if launcher.recorder else None
    finally:
        launcher.stop()
    launcher.finish()
    size = os.path.getsize(os.path.join(out, "mission.mcap")) if record else None
    mean_agent = statistics.fmean(agent_cpu.values())
    return {
        "n_agents": n_agents,
        "record": record,
        "wall_s": wall,
        "agent_cpu_pct_mean": 100.0 * mean_agent,
        "agent_cpu_pct_median": 100.0 * statistics.median(agent_cpu.values()),
        "launcher_cpu_pct": 100.0 * launcher_cpu,
        "recorder_cpu_pct": None if rec_cpu is None else 100.0 * rec_cpu,
        "recorder_pct_of_agent": None if rec_cpu is None else 100.0 * rec_cpu / mean_agent,
        # the recorder's cost per agent it records, against that agent's own CPU
        "recorder_pct_per_agent": None
        if rec_cpu is None
        else 100.0 * rec_cpu / (n_agents * mean_agent),
        "mcap_bytes": size,
    }


def measure_size(n_agents: int, duration_s: float, scenario: str, frames_hz: float) -> dict:
    from swarm.inproc import MissionConfig, run_mission

    out = tempfile.mkdtemp(prefix="record-bench-size-")
    result = run_mission(
        MissionConfig(
            n_agents=n_agents,
            scenario=scenario,
            duration_s=duration_s,
            out_dir=out,
            record_frames_hz=frames_hz,
        ),
        return_result=True,
    )
    size = os.path.getsize(os.path.join(out, "mission.mcap"))
    return {
        "n_agents": n_agents,
        "frames_hz": frames_hz,
        "duration_s": result.summary["duration_s"],
        "mcap_bytes": size,
        "mb_per_min": size / 1e6 * 60.0 / duration_s,
    }


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m bench.record_bench",
        description="The flight recorder's CPU against an agent process's at N = 4 and 16 "
        "(recording on and off in the same run) and mission.mcap's size per minute with and "
        "without the leader's frames.",
    )
    p.add_argument(
        "--sizes", type=_sizes, default=[4, 16], help="team sizes, processes (default: 4,16)"
    )
    p.add_argument(
        "--duration", type=float, default=20.0, help="each process mission, s (default: 20)"
    )
    p.add_argument("--scenario", default="calm", help="scenario (default: calm)")
    p.add_argument(
        "--size-agents", type=int, default=4, help="team of the size missions (default: 4)"
    )
    p.add_argument(
        "--size-duration",
        type=float,
        default=30.0,
        help="each in-process size mission, simulated s (default: 30)",
    )
    p.add_argument(
        "--frames-hz", type=float, default=1.0, help="frame rate of the size run (default: 1)"
    )
    p.add_argument("--out", default="runs/bench/record", help="output directory")
    return p


def _f(v, nd=1):
    return "-" if v is None else f"{v:.{nd}f}"


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    runs = []
    for n in args.sizes:
        for record in (False, True):  # the baseline first, then the same mission recorded
            runs.append(measure_processes(n, args.duration, args.scenario, record))
    sizes = [
        measure_size(args.size_agents, args.size_duration, args.scenario, hz)
        for hz in (0.0, args.frames_hz)
    ]
    load = os.getloadavg()[0]
    lines = [
        f"Flight recorder, {args.scenario}, process missions of {args.duration:g} s "
        f"(load average {load:.1f} at the end)",
        "",
        "| N | recording | agent CPU mean / median % | launcher CPU % | recorder busy % | "
        f"recorder / one agent % | recorder per agent / agent % (goal <= {GOAL_PCT:g}) | "
        "mcap MB |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in runs:
        share = r["recorder_pct_per_agent"]
        mark = "" if share is None else (" met" if share <= GOAL_PCT else " NOT met")
        lines.append(
            f"| {r['n_agents']} | {'on' if r['record'] else 'off'} | "
            f"{_f(r['agent_cpu_pct_mean'])} / {_f(r['agent_cpu_pct_median'])} | "
            f"{_f(r['launcher_cpu_pct'])} | {_f(r['recorder_cpu_pct'], 2)} | "
            f"{_f(r['recorder_pct_of_agent'])} | {_f(share, 2)}{mark} | "
            f"{_f(None if r['mcap_bytes'] is None else r['mcap_bytes'] / 1e6, 2)} |"
        )
    lines += [
        "",
        f"mission.mcap per minute of mission ({args.size_agents} agents in-process, "
        f"{args.size_duration:g} s):",
        "",
        "| frames | MB per minute |",
        "|---|---|",
    ]
    for s in sizes:
        what = "none" if not s["frames_hz"] else f"{s['frames_hz']:g} Hz (thermal + RGB JPEG)"
        lines.append(f"| {what} | {s['mb_per_min']:.2f} |")
    payload = {"args": vars(args), "processes": runs, "size": sizes, "load_avg": load}
    write_report(args.out, "record_bench", "\n".join(lines), payload)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
