"""Swarm: one agent on a clock, agent processes, the in-process runner, the launcher, the report.

=========================  ====================================================================
``swarm.config``           ``AgentConfig`` (one agent's mission settings), limits, start layout
``swarm.runtime``          ``AgentRuntime``: an agent with its airframe, sensors and codec,
                           stepped at ``now_s``
``swarm.camera``           the leader's camera duty: sim frames through the pipeline
``swarm.telemetry``        truth records (out of band) and physics advance
``swarm.process``          ``emberline agent``: one runtime on a Zenoh bus, wall-clock time
``swarm.inproc``           ``run_mission``: every runtime on a ``MemoryNetwork``, simulated time
``swarm.launcher``         ``emberline swarm``: router + N agent processes, watched and stopped
``swarm.records``          truth.jsonl / events.jsonl streamed as they arrive
``swarm.recorder``         ``MissionRecorder``: mission.mcap, the flight recording, as it flies
``swarm.recorder_messages`` the recording's Foxglove messages (sans-I/O)
``swarm.rebuild``          summary.json rebuilt from a recording (``emberline report``)
``swarm.report_cli``       registers ``emberline report``; ``--no-record``, ``--record-frames``
``swarm.report``           ``summarize``: summary.json from truth records
``swarm.figures``          the report's figures: formation, separation, handovers, jitter
``swarm.tracks``           truth records as per-agent tracks
``swarm.perimeter_figures`` perimeter IoU, length and jitter against the sim's truth
``swarm.plot``             tracks.png
``swarm.status``           the live status line and the summary table
``swarm.options``          the mission options shared by ``swarm``, ``agent`` and ``trials``
``swarm.cli``              registers ``emberline swarm`` and ``emberline agent``
=========================  ====================================================================

Nothing here decides what an agent decides (that is ``agents``); this package runs agents on a
clock, on a bus from ``transport``, in a world from ``sim``, and measures them.
Names load on first use (PEP 562, through ``lazy_loader``).
"""

import lazy_loader

__getattr__, __dir__, __all__ = lazy_loader.attach(
    __name__,
    submod_attrs={
        "config": ["AgentConfig", "ConfigError"],
        "runtime": ["AgentRuntime", "StepOutput"],
        "inproc": ["MissionConfig", "MissionError", "run_mission"],
        "launcher": ["SwarmLauncher", "SwarmOptions", "LaunchError"],
        "report": ["summarize", "write_outputs"],
    },
)
