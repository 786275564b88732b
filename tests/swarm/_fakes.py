"""Small stand-ins for the sim's fire raster and for the perception, so mission tests run in
seconds: the world is the scenario's analytic fire ellipse (no raster to build), and the
"perception" returns the true fire region inside the camera footprint as one closed polygon
running along the footprint border (as the pipeline does), georeferenced with the estimated
pose. Scenarios, vehicle kinematics, GNSS and IMU are the real ``sim`` ones.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import cv2
import numpy as np

from agents import events as ev
from pipeline.camera import BOSON_640, CameraPose, footprint_m, gsd_m
from swarm.camera import PerceptionResult


def ellipse_polygon_m(scenario, t_s: float, n: int = 240) -> np.ndarray:
    """The scenario's analytic uniform-fuel fire ellipse at mission time ``t_s``, (n, 2)."""
    cx, cy, a, b, th = scenario.ellipse_m(scenario.preburn_s + t_s)
    u = np.linspace(0, 2 * np.pi, n, endpoint=False)
    x, y = a * np.cos(u), b * np.sin(u)
    c, s = math.cos(th), math.sin(th)
    return np.column_stack([cx + c * x - s * y, cy + s * x + c * y])


class FakeWorld:
    """The analytic fire ellipse instead of the fire raster (builds in microseconds)."""

    def __init__(self, scenario, seed=0):
        self.scenario = scenario
        self.seed = seed

    def truth_polygons_m(self, t_s):
        return [ellipse_polygon_m(self.scenario, t_s)]

    def truth_mask_world(self, t_s, bounds_m, cell_m):
        x0, y0, x1, y1 = bounds_m
        cols = math.ceil((x1 - x0) / cell_m)
        rows = math.ceil((y1 - y0) / cell_m)
        cx, cy, a, b, th = self.scenario.ellipse_m(self.scenario.preburn_s + t_s)
        xs = x0 + (np.arange(cols) + 0.5) * cell_m - cx
        ys = y1 - (np.arange(rows) + 0.5) * cell_m - cy
        X, Y = np.meshgrid(xs, ys)
        c, s = math.cos(th), math.sin(th)
        u = c * X + s * Y
        v = -s * X + c * Y
        return (u / a) ** 2 + (v / b) ** 2 <= 1.0


def fake_sim():
    """The real ``sim`` names (scenarios, vehicle, GNSS, IMU) with the analytic world."""
    import sim

    return SimpleNamespace(
        scenario=sim.scenario,
        World=FakeWorld,
        VehicleState=sim.VehicleState,
        VehicleLimits=sim.VehicleLimits,
        step_vehicle=sim.step_vehicle,
        Gnss=sim.Gnss,
        Imu=sim.Imu,
    )


class FakePerception:
    """The true disk inside the footprint, as one closed polygon along the border."""

    def __init__(self, world, seed=0, mode="fusion"):
        self.world = world
        self._running = False

    def start(self):
        self._running = True

    def stop(self):
        self._running = False

    @property
    def running(self):
        return self._running

    def process(self, t_s, true_pose, est_pose):
        self._running = True
        x, y, alt, yaw = true_pose
        pose = CameraPose(x, y, alt, yaw, -math.pi / 2)
        fp = footprint_m(BOSON_640, pose)
        x0, y0 = fp.min(axis=0)
        x1, y1 = fp.max(axis=0)
        cell = 0.5
        disk = self.world.truth_mask_world(t_s, (x0, y0, x1, y1), cell)
        foot = np.zeros(disk.shape, np.uint8)
        fpx = np.column_stack([(fp[:, 0] - x0) / cell - 0.5, (y1 - fp[:, 1]) / cell - 0.5])
        cv2.fillPoly(foot, [np.round(fpx).astype(np.int32)], 1)
        m = (disk & foot.astype(bool)).astype(np.uint8)
        contours, _ = cv2.findContours(m, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        dx, dy = est_pose[0] - x, est_pose[1] - y
        polys = []
        for c in contours:
            if len(c) < 3:
                continue
            c = cv2.approxPolyDP(c, 1.0, True)[:, 0, :].astype(float)
            wx = x0 + (c[:, 0] + 0.5) * cell + dx
            wy = y1 - (c[:, 1] + 0.5) * cell + dy
            polys.append(tuple(zip(wx.tolist(), wy.tolist(), strict=True)))
        fpe = fp + np.array([dx, dy])
        sf = ev.SensorFrame(
            t_s=t_s,
            polylines_m=tuple(polys),
            closed=tuple(True for _ in polys),
            confidence=0.9,
            gsd_m=gsd_m(BOSON_640, alt),
            footprint_m=tuple(map(tuple, fpe.tolist())),
            process_ms=0.5,
            eps_m=1.0 * cell,  # approxPolyDP's 1-cell tolerance
        )
        return PerceptionResult(sf, 0.5, est_pose)
