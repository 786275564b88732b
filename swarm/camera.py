"""The leader's camera duty: render its own frames from the sim and run the pipeline.

Each agent process builds its own ``sim.World`` (a pure function of scenario, seed and time)
and, while it leads, a ``sim.SensorRig`` and a ``pipeline.Pipeline``. The frame is rendered
from the vehicle's *true* pose (where the camera really is) but georeferenced with the
*navigation estimate* (all the agent knows), so navigation error shows up in the perimeter
as it would in flight.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from agents import events as ev

__all__ = ["Perception", "PerceptionResult"]


@dataclass(frozen=True)
class PerceptionResult:
    """One processed frame: the agent event plus diagnostics for truth telemetry.

    ``loop_ms`` is the wall time from the rendered frame to the agent event (pipeline +
    conversion; rendering stands in for the camera's capture and is left out);
    ``frame.process_ms`` the pipeline alone.
    """

    frame: ev.SensorFrame
    loop_ms: float
    est_pose: tuple[float, float, float, float]


class Perception:
    """Lazily built renderer + pipeline (heavy imports happen on first use)."""

    def __init__(self, world, seed: int, pipeline_mode: str = "fusion") -> None:
        self.world = world
        self.seed = int(seed)
        self.pipeline_mode = pipeline_mode
        self._rig = None
        self._pipe = None

    def _eps_m(self, gsd_m: float) -> float:
        """The pipeline's RDP tolerance ε = k·GSD in metres (0 for the unsimplified mode)."""
        if self.pipeline_mode == "fusion-no-rdp":
            return 0.0
        return float(self._pipe.config.rdp_eps_gsd) * gsd_m

    def start(self) -> None:
        """Build the rig and a fresh pipeline (a new leader starts its own perception)."""
        import pipeline
        import sim

        if self._rig is None:
            self._rig = sim.SensorRig(self.world, self.seed)
        self._pipe = pipeline.Pipeline(mode=self.pipeline_mode)

    def stop(self) -> None:
        self._pipe = None

    @property
    def running(self) -> bool:
        return self._pipe is not None

    def process(
        self,
        t_s: float,
        true_pose: tuple[float, float, float, float],
        est_pose: tuple[float, float, float, float],
    ) -> PerceptionResult | None:
        """Render at the true pose (x, y, alt, yaw), georeference at the estimated one. None
        for a thermal frame the camera repeated (an FFC freeze): no new observation, and the
        agent keeps the perimeter of the last real frame."""
        from pipeline.camera import CameraPose, footprint_m

        if self._pipe is None:
            self.start()
        x, y, alt, yaw = true_pose
        frame = self._rig.render(CameraPose(x, y, alt, yaw, -math.pi / 2), t_s)
        # The loop starts when the frame exists: rendering stands in for the camera's capture,
        # which on a UAV costs the sensor, not the compute the loop figure is about.
        t_frame = time.perf_counter()  # diagnostics only: the loop time figure, not logic
        ex, ey, ealt, eyaw = est_pose
        pose_est = CameraPose(ex, ey, max(ealt, 1.0), eyaw, -math.pi / 2)
        t0 = time.perf_counter()
        per = self._pipe.process_frame(frame, t_s=t_s, pose=pose_est)
        t1 = time.perf_counter()
        if per.repeated:
            return None
        process_ms = (t1 - t0) * 1000.0
        fp = footprint_m(frame.thermal_intrinsics, pose_est)
        polys = per.polylines_m or ()
        sf = ev.SensorFrame(
            t_s=t_s,
            polylines_m=tuple(
                tuple((float(a), float(b)) for a, b in np.asarray(p).reshape(-1, 2)) for p in polys
            ),
            closed=tuple(bool(c) for c in per.closed[: len(polys)]),
            confidence=float(per.confidence),
            gsd_m=float(per.gsd_m),
            footprint_m=tuple((float(a), float(b)) for a, b in np.asarray(fp).reshape(-1, 2)),
            process_ms=process_ms,
            eps_m=self._eps_m(float(per.gsd_m)),
        )
        loop_ms = (time.perf_counter() - t_frame) * 1000.0
        return PerceptionResult(sf, loop_ms, est_pose)
