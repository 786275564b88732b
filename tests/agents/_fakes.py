"""Small stand-ins for the sim and the perception so agent tests run in seconds.

A circular fire of slowly growing radius centred on the origin; GNSS with white noise at 5 Hz
and a schedule of lost intervals; an IMU with white noise and a constant bias; a "perception"
that returns the true fire region inside the camera footprint as one closed polygon running
along the footprint border (as the pipeline does), georeferenced with the estimated pose.
The vehicle model is the real ``sim.vehicle`` (pure kinematics).
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass
from types import SimpleNamespace

import cv2
import numpy as np

from agents import events as ev
from agents.perception import PerceptionResult
from pipeline.camera import BOSON_640, CameraPose, footprint_m, gsd_m
from sim.vehicle import VehicleLimits, VehicleState, step_vehicle

R0_M = 250.0
GROWTH_MPS = 0.3


@dataclass(frozen=True)
class FakeScenario:
    name: str = "fake"
    preburn_s: float = 100.0
    leader_alt_m: float = 120.0
    follower_alt_m: float = 100.0
    alt_separation_m: float = 8.0
    gnss_schedule: tuple = ()
    gnss_sigma_m: float = 1.2
    team_start_xy_m: tuple = (R0_M + 15.0, 0.0)

    def ellipse_m(self, burn_s):
        return (0.0, 0.0, R0_M, R0_M, 0.0)

    def gnss_status_name(self, t_s):
        for a, b, kind in self.gnss_schedule:
            if a <= t_s < b:
                return kind
        return "nominal"


def radius_m(t_s: float) -> float:
    return R0_M + GROWTH_MPS * t_s


class FakeWorld:
    def __init__(self, scenario, seed=0):
        self.scenario = scenario
        self.seed = seed

    def truth_polygons_m(self, t_s):
        a = np.linspace(0, 2 * np.pi, 360, endpoint=False)
        r = radius_m(t_s)
        return [np.column_stack([r * np.cos(a), r * np.sin(a)])]

    def truth_mask_world(self, t_s, bounds_m, cell_m):
        x0, y0, x1, y1 = bounds_m
        cols = math.ceil((x1 - x0) / cell_m)
        rows = math.ceil((y1 - y0) / cell_m)
        xs = x0 + (np.arange(cols) + 0.5) * cell_m
        ys = y1 - (np.arange(rows) + 0.5) * cell_m
        return (xs[None, :] ** 2 + ys[:, None] ** 2) <= radius_m(t_s) ** 2


@dataclass(frozen=True)
class FakeFix:
    x_m: float
    y_m: float
    z_m: float
    status: str


class FakeGnss:
    def __init__(self, scenario, seed=0, rate_hz=5.0):
        self.sc = scenario
        self.rng = random.Random(seed)
        self.period = 1.0 / rate_hz
        self.next_t = 0.0

    def fix(self, state, t_s):
        if t_s + 1e-9 < self.next_t:
            return None
        self.next_t += self.period
        status = self.sc.gnss_status_name(t_s)
        if status == "lost":
            return None
        s = self.sc.gnss_sigma_m * (3 if status == "degraded" else 1)
        return FakeFix(
            state.x_m + self.rng.gauss(0, s),
            state.y_m + self.rng.gauss(0, s),
            state.z_m + self.rng.gauss(0, 2 * s),
            status,
        )


@dataclass(frozen=True)
class FakeImuSample:
    accel_mps2: tuple
    gyro_z_radps: float


class FakeImu:
    """Body-frame specific force in (gravity removed), white noise and a constant bias."""

    def __init__(self, seed=0, params=None, noise=0.03, bias=(0.04, -0.03, 0.02)):
        self.rng = np.random.default_rng(seed)
        self.noise = noise
        self.bias = np.asarray(bias)

    def measure(self, accel_body, yaw_rate, dt):
        f = np.asarray(accel_body, dtype=float) + self.bias + self.rng.normal(0, self.noise, 3)
        return FakeImuSample(tuple(f), float(yaw_rate + self.rng.normal(0, 0.002)))


def fake_sim(**scenario_overrides):
    """A module-like namespace with the names AgentRuntime uses from ``sim``."""

    def scenario(name, **ov):
        return FakeScenario(name=name, **{**scenario_overrides, **ov})

    return SimpleNamespace(
        scenario=scenario,
        World=FakeWorld,
        VehicleState=VehicleState,
        VehicleLimits=VehicleLimits,
        step_vehicle=step_vehicle,
        Gnss=FakeGnss,
        Imu=FakeImu,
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
        )
        return PerceptionResult(sf, 0.5, est_pose)
