"""One whole agent on a clock it is given: ``AgentRuntime.step(now_s, deliveries, peer_events)``.

The runtime owns what a real UAV would own: its airframe (``sim.step_vehicle`` on the true
state), its navigation sensors (``sim.Gnss``, ``sim.Imu``) and filter (``agents.nav``), its
camera duty while leading (``swarm.camera``), and the radio codec with the per-sender
replay window. Decisions are the sans-I/O ``agents.agent.Agent``'s. Both the Zenoh agent
process and the in-memory runner drive exactly this object; neither reads truth from it
except through the ``truth/<id>`` JSON it publishes (out-of-band, never impaired, never read
by agent logic).

Time: ``now_s`` is mission time, seconds since the mission epoch. The runtime never reads a
clock; ``time.perf_counter`` is used only to measure the leader's processing time, a
diagnostic figure.
"""

from __future__ import annotations

import itertools
import math
import os
import time
from dataclasses import dataclass, field

import numpy as np

import codec
from agents import events as ev
from agents.agent import Agent
from agents.nav import NavFilter, NavParams, YawFilter
from agents.replay import ReplayVerdict, ReplayWindow
from swarm.camera import Perception
from swarm.config import AgentConfig, initial_layout
from swarm.telemetry import REJECTED_REASONS, advance, truth_record
from swarm.telemetry import mode_name as _mode_name
from swarm.telemetry import role_name as _role_name

__all__ = ["AgentRuntime", "StepOutput"]


@dataclass
class StepOutput:
    """What one ``step`` wants done: publications, log events, and when to call again."""

    publish: list[tuple[str, bytes]] = field(default_factory=list)
    events: list[dict] = field(default_factory=list)
    next_wake_s: float = 0.0


class AgentRuntime:
    """One agent: airframe, sensors, navigation, perception, codec and decisions.

    Parameters
    ----------
    config : AgentConfig
    epoch_s : float
        Mission time at which this runtime starts (0 for a mission started together; a
        replacement agent joining later passes the current mission time).
    """

    def __init__(
        self,
        config: AgentConfig,
        epoch_s: float = 0.0,
        *,
        sim_api=None,
        perception_factory=None,
        world=None,
    ) -> None:
        """``sim_api`` (default: the ``sim`` package) and ``perception_factory`` (default:
        ``swarm.camera.Perception``) exist so tests can drive the same runtime on small
        stand-ins; missions always use the real ones. ``world`` lets an in-process runner share
        one ``sim.World`` (identical for every agent) instead of building N copies."""
        if sim_api is None:
            import sim as sim_api
        sim = sim_api
        self._sim = sim_api
        self.config = config
        self.id = config.agent_id
        self.scenario = sim.scenario(
            config.scenario, seed=config.seed, **dict(config.scenario_overrides)
        )
        # The world is a pure function of (scenario, seed): a runner may share one copy.
        self.world = world if world is not None else sim.World(self.scenario, config.seed)
        poses, yaw0 = initial_layout(
            self.scenario, config.n_agents, config.start_leader, config.spacing_m, config.formation
        )
        layer_z = poses[self.id][2]
        x, y, z, yaw = poses[self.id] if config.start_pose is None else config.start_pose
        self.truth = sim.VehicleState(x, y, z, 0.0, 0.0, 0.0, yaw)
        self.limits = sim.VehicleLimits()
        self.gnss = sim.Gnss(self.scenario, _sub_seed(config.seed, self.id, 1))
        self.imu = sim.Imu(_sub_seed(config.seed, self.id, 2))
        self.nav = NavFilter(x, y, z, yaw, epoch_s, NavParams(tau_max_s=config.tau_max_s))
        self.yaw = YawFilter(yaw)
        self.yaw_est = yaw
        make_perception = perception_factory or Perception
        self.perception = make_perception(
            self.world, _sub_seed(config.seed, self.id, 3), config.pipeline_mode
        )
        # Each agent keeps its start altitude as its layer, whatever role it takes later.
        self.agent = Agent(config.agent_params(self.scenario, yaw0, layer_z), now_s=epoch_s)
        self.agent.frame_key = config.key  # budget fits size the signed frame
        self.replay = ReplayWindow()
        self.counters = {
            "sent": 0,
            "received": 0,
            "malformed": 0,
            "stale": 0,
            "duplicate": 0,
            "frames_repeated": 0,  # thermal frames held through an FFC freeze
        }
        # why radio frames were turned away, as counters["rejected_<reason>"] (REJECTED_REASONS)
        self.counters.update({f"rejected_{k}": 0 for k in REJECTED_REASONS})
        self.cmd_v = (0.0, 0.0, 0.0)
        self.t_s = float(epoch_s)
        self.pid = os.getpid()
        self.battery_frac = config.battery0_frac
        dt = 1.0 / config.physics_hz
        self._dt = dt
        first_s = epoch_s + config.tick_phase_s  # this agent's place in the control period
        self._next = {
            "control": first_s,
            "camera": first_s,
            "truth": first_s,
            "perimeter": first_s,
        }
        self._path_m = 0.0
        self._pending_loop_ms: list[float] = []
        self._pending_rx: list = []
        self._pending_sent: list[dict] = []
        self._roles_held: set[int] = {self.agent.role}
        self._nav_err_max = 0.0
        self._last_frame: dict | None = None
        # Loop-time bookkeeping (diagnostics): the newest frame's (t_s, ms) and the last tick's ms.
        self._frame_ms: tuple[float, float] | None = None
        self._tick_ms: float | None = None
        self._started = False  # the first step records the agent's initial state

    # ---- the one entry point ----------------------------------------------------------------

    def step(
        self,
        now_s: float,
        deliveries=(),
        peer_events=(),
        *,
        perceive: bool = True,
        receive_times_s=None,
    ) -> StepOutput:
        """Advance to mission time ``now_s``, consume deliveries and liveliness, act.

        Parameters
        ----------
        now_s : float
            Mission time; earlier than the last step is treated as the last step's time.
        deliveries : iterable of (key, sender_id, payload)
            What the bus delivered since the last step (``Bus.receive``).
        peer_events : iterable of (peer_id, alive)
            Liveliness changes (``bus.peer_events()``).
        perceive : bool
            Run the camera frame (when due, while leading) inside this step, before the
            control tick. ``False`` leaves it to :meth:`perceive`, which a driver calls after
            publishing this step's output: the guidance then leaves with the previous frame's
            perimeter (at most ``1 / camera_hz`` old) and its timestamp is not delayed by the
            frame's render and pipeline time.
        receive_times_s : sequence of float, optional
            The mission time each delivery arrived (default: ``now_s`` for all). A driver that
            holds deliveries for a later step passes them: a peer's clock offset is estimated
            from arrival − stamp (``agents.clock``), not from when the frame was handled.
        """
        out = StepOutput()
        now_s = max(float(now_s), self.t_s)
        if not self._started:  # the record starts with where and what each agent is
            self._started = True
            out.events.append(self._start_event(now_s))
        self._advance_physics(now_s)
        agent = self.agent
        actions: list = []
        sol = self.nav.solution(now_s)
        actions += agent.handle(sol, now_s)
        for peer_id, alive in peer_events:
            if int(peer_id) == self.id:
                continue
            e = ev.PeerFound(int(peer_id)) if alive else ev.PeerLost(int(peer_id))
            actions += agent.handle(e, now_s)
        times = itertools.repeat(now_s) if receive_times_s is None else receive_times_s
        for (key, sender, payload), recv_s in zip(deliveries, times, strict=False):
            msg = self._decode(key, int(sender), payload)
            if msg is not None:
                recv_s = min(float(recv_s), now_s)
                actions += agent.handle(ev.MessageReceived(int(sender), msg, recv_s), now_s)
        if perceive:
            actions += self._camera_if_due(now_s, out)
        self._tick_ms = None
        if now_s >= self._next["control"]:
            self._next["control"] = advance(self._next["control"], 1.0 / self.config.tick_hz, now_s)
            self._battery(now_s)
            t0 = time.perf_counter()  # diagnostics only: part of the loop-time figure
            actions += agent.handle(ev.Tick(now_s, self.battery_frac), now_s)
            self._tick_ms = (time.perf_counter() - t0) * 1000.0
        self._roles_held.add(agent.role)
        self._execute(actions, now_s, out)
        if now_s >= self._next["truth"]:
            self._next["truth"] = advance(self._next["truth"], 1.0 / self.config.truth_hz, now_s)
            out.publish.append((f"truth/{self.id}", self._truth_record(now_s)))
        out.next_wake_s = self._next_wake_s()
        return out

    def perceive(self, now_s: float) -> StepOutput:
        """Run the camera frame at mission time ``now_s`` if one is due (leader only).

        Exactly the camera part of ``step``: render, pipeline, hand the perimeter to the agent
        logic (the next guidance carries it). A follower stops its perception here. Call it
        after publishing the output of ``step(now_s, ..., perceive=False)``, with the freshest
        mission time (the same instant on simulated time).
        """
        out = StepOutput()
        now_s = max(float(now_s), self.t_s)
        self._advance_physics(now_s)
        actions = self._camera_if_due(now_s, out)
        self._roles_held.add(self.agent.role)
        self._execute(actions, now_s, out)
        out.next_wake_s = self._next_wake_s()
        return out

    # ---- internals ----------------------------------------------------------------------------

    def _next_wake_s(self) -> float:
        """When something is next due. Physics is not a reason to wake: ``_advance_physics``
        integrates whatever fixed sub-steps have passed when the agent next acts (the command
        holds between two control ticks), so a follower wakes at its control rate, not at
        ``physics_hz``. Nor is the perimeter's record: it rides in the truth record
        (``telemetry.truth_record`` advances it), so once a late step has put the two grids
        apart, waking for it found nothing due and the loop spun until the truth record."""
        nxt = self._next
        if not self.agent.is_leader:
            return min(nxt["control"], nxt["truth"])
        return min(nxt["control"], nxt["truth"], nxt["camera"])

    def _camera_if_due(self, now_s: float, out: StepOutput) -> list:
        if now_s < self._next["camera"]:
            return []
        self._next["camera"] = advance(self._next["camera"], 1.0 / self.config.camera_hz, now_s)
        if self.agent.is_leader:
            return self._camera(now_s, out)
        if self.perception.running:
            self.perception.stop()
        return []

    def _battery(self, now_s: float) -> None:
        c = self.config
        if c.battery_drop is not None and now_s >= c.battery_drop[0]:
            self.battery_frac = min(self.battery_frac, c.battery_drop[1])
            return
        self.battery_frac = max(0.0, c.battery0_frac - (now_s / c.endurance_s))

    def _advance_physics(self, now_s: float) -> None:
        sim = self._sim
        while self.t_s + self._dt <= now_s + 1e-9:
            dt = self._dt
            old = self.truth
            new = sim.step_vehicle(old, self.cmd_v, self.limits, dt)
            accel = (
                (new.vx_mps - old.vx_mps) / dt,
                (new.vy_mps - old.vy_mps) / dt,
                (new.vz_mps - old.vz_mps) / dt,
            )
            yaw_rate = _wrap(new.yaw_rad - old.yaw_rad) / dt
            # The IMU is strapped down: it reports in the body frame of the true attitude.
            sample = self.imu.measure(accel, yaw_rate, dt, yaw_rad=old.yaw_rad)
            f_body, gyro = _imu_body(sample)
            self.yaw.predict(gyro, dt)
            self.yaw_est = self.yaw.yaw_rad
            self.nav.predict(f_body, self.yaw_est, dt)
            self._path_m += math.dist((old.x_m, old.y_m, old.z_m), (new.x_m, new.y_m, new.z_m))
            self.truth = new
            self.t_s += dt
            fix = self.gnss.fix(new, self.t_s)
            if fix is None:
                self.nav.update_gnss(self.t_s, None, 2)
            else:
                xyz, status, sigma = _fix_fields(fix)
                self.nav.update_gnss(self.t_s, xyz, status, sigma)
                if hasattr(fix, "vx_mps"):
                    # Doppler velocity has no multipath bias: useful even when degraded.
                    sigma_v = 0.1 if status == 0 else 0.5
                    self.nav.update_velocity((fix.vx_mps, fix.vy_mps), sigma_v)
                    if status == 0:
                        self.yaw.update_course(fix.vx_mps, fix.vy_mps, sigma_v)
        # Sub-step remainder: keep t_s on the physics grid; the next step catches up.

    def _camera(self, now_s: float, out: StepOutput) -> list:
        tr = self.truth
        sol = self.nav.solution(now_s)
        try:
            res = self.perception.process(
                now_s,
                (tr.x_m, tr.y_m, tr.z_m, tr.yaw_rad),
                (sol.x_m, sol.y_m, sol.z_m, sol.yaw_rad),
            )
        except Exception as exc:  # a failed frame must not take the agent down
            self.counters["frame_errors"] = self.counters.get("frame_errors", 0) + 1
            if self.counters["frame_errors"] <= 3:
                out.events.append(
                    self._event(now_s, "perception_error", error=f"{type(exc).__name__}: {exc}")
                )
            return []
        if res is None:  # the thermal camera repeated its frame (FFC): nothing new to say
            self.counters["frames_repeated"] += 1
            return []
        t0 = time.perf_counter()
        actions = self.agent.handle(res.frame, now_s)
        # Frame-to-publish, first part: render + pipeline + handing the perimeter over. The
        # rest (the tick that builds the guidance carrying it, and its encode) is added when
        # that guidance is sent; a frame superseded before any guidance carries it counts not.
        self._frame_ms = (now_s, res.loop_ms + (time.perf_counter() - t0) * 1000.0)
        self._last_frame = {"t_s": now_s, "footprint_m": [list(p) for p in res.frame.footprint_m]}
        return actions

    def _reject(self, reason: str) -> None:
        self.counters[f"rejected_{reason}"] += 1

    def _decode(self, key: str, sender: int, payload: bytes):
        if key.startswith("truth/"):
            return None
        if key != "guidance" and not key.startswith("state/"):
            self.counters["malformed"] += 1
            self._reject("malformed")
            return None
        try:
            msg = codec.decode(payload, key=self.config.key)
        except codec.AuthError as exc:
            self.counters["malformed"] += 1
            self._reject(exc.reason)
            return None
        except codec.DecodeError:
            self.counters["malformed"] += 1
            self._reject("malformed")
            return None
        wrong = (
            msg.sender != sender
            or (key == "guidance") != isinstance(msg, codec.Guidance)
            or (key.startswith("state/") and key != f"state/{msg.sender}")
        )
        if wrong:
            self.counters["malformed"] += 1
            self._reject("malformed")
            return None
        verdict = self.replay.check(sender, msg.seq, msg.ts_ms, stream=key.split("/")[0])
        if verdict != ReplayVerdict.ACCEPT:
            self.counters["duplicate" if verdict == ReplayVerdict.DUPLICATE else "stale"] += 1
            self._reject("replay")
            return None
        self.counters["received"] += 1
        return msg

    def _execute(self, actions: list, now_s: float, out: StepOutput) -> None:
        for a in actions:
            if isinstance(a, ev.SetVelocity):
                self.cmd_v = (a.vx_mps, a.vy_mps, a.vz_mps)
            elif isinstance(a, ev.Publish):
                t0 = time.perf_counter()
                try:
                    data = codec.encode(a.message, key=self.config.key)
                except codec.EncodeError as exc:
                    out.events.append(self._event(now_s, "encode_error", error=str(exc)))
                    continue
                if a.key == "guidance":
                    self._note_loop_ms((time.perf_counter() - t0) * 1000.0)
                out.publish.append((a.key, data))
                self.counters["sent"] += 1
            elif isinstance(a, ev.ChangeState):
                out.events.append(
                    self._event(
                        now_s,
                        "mode",
                        old=_mode_name(a.old),
                        new=_mode_name(a.new),
                        trigger=a.trigger,
                    )
                )
            elif isinstance(a, ev.ChangeRole) and a.new_role == a.old_role:
                # the role stays; the leader or term it follows changed
                out.events.append(
                    self._event(
                        now_s,
                        "leader_adopted",
                        role=_role_name(a.new_role),
                        term=a.term,
                        leader=a.leader,
                        reason=a.reason,
                    )
                )
            elif isinstance(a, ev.ChangeRole):
                if a.new_role == 1 and a.old_role != 1:
                    self.perception.start()
                out.events.append(
                    self._event(
                        now_s,
                        "role",
                        old=_role_name(a.old_role),
                        new=_role_name(a.new_role),
                        term=a.term,
                        leader=a.leader,
                        reason=a.reason,
                    )
                )
            elif isinstance(a, ev.Log) and a.kind == "guidance_ignored":
                self._reject("stale_term")
            elif isinstance(a, ev.Log):
                out.events.append(self._event(now_s, a.kind, **a.fields))

    def _note_loop_ms(self, encode_ms: float) -> None:
        """Close the loop-time sample of the frame whose perimeter this guidance carries."""
        if self._frame_ms is None or self._tick_ms is None:
            return
        frame_t_s, frame_ms = self._frame_ms
        src = self.agent.perimeter_src
        if src.get("sender") != self.id or src.get("frame_t_s") != frame_t_s:
            return
        self._pending_loop_ms.append(frame_ms + self._tick_ms + encode_ms)
        self._frame_ms = None

    def _start_event(self, now_s: float) -> dict:
        """The agent's initial state: role, mode, term, leader, where it is (ENU m) and its
        heading in degrees from north, for the record's first line of each agent."""
        a, tr = self.agent, self.truth
        return self._event(
            now_s,
            "start",
            role=_role_name(a.role),
            mode=_mode_name(int(a.mode)),
            term=a.lead.term,
            leader=a.lead.leader,
            x_m=round(tr.x_m, 2),
            y_m=round(tr.y_m, 2),
            z_m=round(tr.z_m, 2),
            heading_deg=round((90.0 - math.degrees(tr.yaw_rad)) % 360.0, 1),
        )

    def _event(self, now_s: float, kind: str, **fields) -> dict:
        return {"t_s": round(now_s, 3), "agent": self.id, "kind": kind, **fields}

    def _truth_record(self, now_s: float) -> bytes:
        return truth_record(self, now_s)


# ---- helpers ------------------------------------------------------------------------------------


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def _sub_seed(seed: int, agent_id: int, stream: int) -> int:
    return (int(seed) * 1_000_003 + agent_id * 7919 + stream * 104_729) % (2**31 - 1)


def _imu_body(sample) -> tuple[np.ndarray, float]:
    """Body-frame kinematic acceleration (3,) (gravity removed) and yaw rate from an IMU sample."""
    f = np.asarray(sample.accel_mps2, dtype=np.float64).reshape(-1)
    if f.size == 2:
        f = np.array([f[0], f[1], _GRAVITY_MPS2])
    gyro = np.asarray(getattr(sample, "gyro_radps", getattr(sample, "gyro_z_radps", 0.0)))
    gyro_z = float(gyro.reshape(-1)[-1])
    return f - np.array([0.0, 0.0, _GRAVITY_MPS2]), gyro_z


_GRAVITY_MPS2 = 9.80665


def _fix_fields(fix) -> tuple[tuple[float, float, float], int, float | None]:
    xyz = (float(fix.x_m), float(fix.y_m), float(getattr(fix, "z_m", 0.0)))
    status = getattr(fix, "status", 0)
    if isinstance(status, str):
        status = {"nominal": 0, "degraded": 1, "lost": 2}.get(status, 1)
    sigma = getattr(fix, "sigma_m", None)
    return xyz, int(status), sigma
