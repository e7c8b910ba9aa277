"""The onboard robot runtime: one fixed-rate tick = devices -> estimate -> planner -> behaviour.

The same class runs on the Jetson (hardware devices, serial radio) and in simulation (MuJoCo
devices, simulated SiK channel): it only sees the protocols of `spibot.devices`, a link
endpoint with send/poll/tick, and the time `t` the caller passes in.

Mission modes around the paper's per-tick selection:
- waiting: hanging or folded, no mission (the planner answers `idle`);
- ground: StartMission received; every tick a_t = argmax g_i alpha_i(S_t) chooses the action;
- retrieving: GraspConfirmed sent; the legs keep squeezing whatever the planner says, because
  the ground phase is over (the paper's "Retrieving", Fig. 4-F, is the drone's action);
- retry_wait: RetryRequest sent; folded until the drone starts the next attempt.
s_u is "a retry is needed": the IMU tilt rule OR a failed grasp (paper: "If an unstable state is
detected or the robot fails to grasp the target, the retrying action initiates"). The
estimator owns it: the runtime reports a failed grasp (`on_grasp_failed`) and reads s_u back
from `estimator.state(t)` like every other state variable.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from typing import Protocol

from pydantic import BaseModel, ConfigDict, Field

from spibot.config import ParamsModel
from spibot.core.actions import Action
from spibot.core.constants import CONTROL_PERIOD_S
from spibot.core.estimation.estimator import EstimatorParams, MissionEvent, MissionStateEstimator
from spibot.core.messages import (
    AbortMission,
    AppMessage,
    GraspConfirmed,
    RetryReason,
    RetryRequest,
    RobotStatus,
    StartMission,
    TargetPose,
)
from spibot.core.planners import make_planner
from spibot.core.planners.base import Planner
from spibot.robot.behaviours import BehaviourParams, Behaviours
from spibot.robot.devices import RobotDevices

__all__ = ["Mode", "RobotDevices", "RobotLink", "RobotRuntime", "RuntimeParams", "TickRecord"]


class RobotLink(Protocol):
    def send(self, msg: AppMessage, t: float) -> object: ...

    def poll(self, t: float) -> list[AppMessage]: ...

    def tick(self, t: float) -> None: ...


class Mode(StrEnum):
    WAITING = "waiting"
    GROUND = "ground"
    RETRIEVING = "retrieving"
    RETRY_WAIT = "retry_wait"


class RuntimeParams(ParamsModel):
    model_config = ConfigDict(extra="forbid")

    tick_s: float = Field(
        CONTROL_PERIOD_S, gt=0, description="50 Hz, as the JetHexa's own control loop."
    )
    status_period_s: float = Field(
        0.5, gt=0, description="RobotStatus to the drone at 2 Hz (the drone wants >= 1 Hz)."
    )
    behaviours: BehaviourParams = Field(default_factory=BehaviourParams)
    estimator: EstimatorParams = Field(default_factory=EstimatorParams)


@dataclass
class TickRecord:
    """What one tick did and why (spibot.robot.tick_log writes it to the MCAP log)."""

    t: float
    mode: str
    action: str
    state: dict
    decision: dict
    joints: list[float]
    v_mps: float
    omega_radps: float
    sent: list[str]
    received: list[str]
    readings: dict
    grasp_phase: str | None = None


class RobotRuntime:
    """Call `tick(t)` every `params.tick_s`."""

    def __init__(
        self,
        devices: RobotDevices,
        link: RobotLink,
        planner: str | Planner = "affordance",
        params: RuntimeParams | None = None,
        selection_params: BaseModel | None = None,
    ) -> None:
        self.p = params or RuntimeParams()
        self.devices = devices
        self.link = link
        self.planner = (
            make_planner(planner, selection_params) if isinstance(planner, str) else planner
        )
        tilt_threshold = getattr(getattr(self.planner, "params", None), "tilt_threshold_rad", None)
        self.estimator = MissionStateEstimator(self.p.estimator, tilt_threshold_rad=tilt_threshold)
        self.behaviours = Behaviours(self.p.behaviours)
        self.mode = Mode.WAITING
        self.attempt = 0
        self._retry_sent = False
        self._t_status: float | None = None
        self._want_positions = False
        self._booted = False
        self.t_start = 0.0
        self.last_action = Action.IDLE

    @property
    def grasp_failed(self) -> bool:
        """This attempt's grasp failed (the estimator keeps it, as part of s_u)."""
        return self.estimator.grasp_failed

    # -- inputs ----------------------------------------------------------------------------
    def _read_devices(self) -> dict:
        readings: dict = {"ranges": [], "force": None, "imu": None}
        for sensor in self.devices.ranges:
            r = sensor.read()
            if r is not None:
                self.estimator.on_range(r)
                readings["ranges"].append([r.sensor, r.t, r.distance_m])
        f = self.devices.force.read()
        if f is not None:
            self.estimator.on_force(f)
            readings["force"] = [f.t, f.adc_counts]
        i = self.devices.imu.read()
        if i is not None:
            self.estimator.on_imu(i)
            readings["imu"] = [i.t, *i.accel_mps2, *i.gyro_radps]
        return readings

    def _handle(self, msg: AppMessage, t: float) -> None:
        if isinstance(msg, TargetPose):
            self.estimator.on_target_pose(msg, t)
        elif isinstance(msg, StartMission):
            if msg.attempt == self.attempt and self.mode == Mode.GROUND:
                return  # a repeated copy of the start we already act on
            self.attempt = msg.attempt
            self.t_start = t
            self.mode = Mode.GROUND
            self._retry_sent = False
            self.behaviours.reset()
            self.planner.reset()
            self.estimator.on_event(msg, t)
        elif isinstance(msg, AbortMission) and self.mode in (Mode.GROUND, Mode.RETRY_WAIT):
            self.mode = Mode.WAITING
            self.behaviours.reset()
            self.estimator.on_event(msg, t)

    # -- the tick --------------------------------------------------------------------------
    def tick(self, t: float) -> TickRecord:
        if not self._booted:
            # Before the first descent the robot hangs stowed under the drone: calibrate the
            # tether-load 'hanging' level now.
            self.estimator.on_event(MissionEvent.HANGING, t)
            self._booted = True
        readings = self._read_devices()
        received = []
        for msg in self.link.poll(t):
            received.append(type(msg).__name__)
            self._handle(msg, t)
        state = self.estimator.state(t)
        decision = self.planner.decide(state, t)
        action = decision.action
        measured = None
        if self._want_positions:
            measured = self.devices.servos.read_positions()
        sent: list[str] = []
        if self.mode == Mode.RETRIEVING:
            command = self.behaviours.hold_grasp()
        elif self.mode == Mode.GROUND:
            command = self.behaviours.step(action, state, t, measured)
            self._after_behaviour(action, t, sent)
        else:
            command = self.behaviours.step(Action.IDLE, state, t, None)
        self._want_positions = command.read_positions
        grasp = self.behaviours.grasp
        self.estimator.on_grasp_stroke(
            self.mode == Mode.GROUND
            and grasp is not None
            and grasp.phase in ("settle", "closing", "judging", "holding"),
            t,
        )
        self.devices.servos.move(command.joints, command.move_time_s)
        self.estimator.on_motion_command(command.v_mps, command.omega_radps, t)
        self._send_status(t, action, sent)
        self.link.tick(t)
        self.last_action = action
        return TickRecord(
            t=t,
            mode=str(self.mode),
            action=str(action),
            state=state.to_dict(),
            decision=decision.record,
            joints=[float(q) for q in command.joints],
            v_mps=float(command.v_mps),
            omega_radps=float(command.omega_radps),
            sent=sent,
            received=received,
            readings=readings,
            grasp_phase=self.behaviours.grasp.phase if self.behaviours.grasp else None,
        )

    def _after_behaviour(self, action: Action, t: float, sent: list[str]) -> None:
        grasp = self.behaviours.grasp
        if action == Action.GRASPING and grasp is not None:
            if grasp.result is not None:
                self.estimator.on_grasp_check(grasp.result.n_stalled > 0, t)
            if grasp.phase == "holding":
                self.link.send(GraspConfirmed(), t)
                sent.append("GraspConfirmed")
                self.estimator.on_event(MissionEvent.GRASP_CONFIRMED, t)
                self.mode = Mode.RETRIEVING
            elif grasp.phase == "failed":
                self.estimator.on_grasp_failed(t)
        if action == Action.RETRY and not self._retry_sent:
            reason = RetryReason.GRASP_FAILED if self.grasp_failed else RetryReason.UNSTABLE
            self.link.send(RetryRequest(reason), t)
            sent.append(f"RetryRequest:{reason}")
            self._retry_sent = True
            self.estimator.on_event(MissionEvent.RETRY, t)
            self.mode = Mode.RETRY_WAIT
            self.behaviours.reset()
        elif (
            action != Action.GRASPING
            and t - self.t_start > self.estimator.tracker.p.lost_s
            and self.estimator.target_lost(t)
            and not self._retry_sent
        ):
            # No pose for lost_s (the start counts as one): the drone cannot see the target
            # any more, so a new landing is the way out.
            self.link.send(RetryRequest(RetryReason.TARGET_LOST), t)
            sent.append("RetryRequest:target_lost")
            self._retry_sent = True
            self.estimator.on_event(MissionEvent.RETRY, t)
            self.mode = Mode.RETRY_WAIT

    def _send_status(self, t: float, action: Action, sent: list[str]) -> None:
        if self._t_status is not None and t - self._t_status < self.p.status_period_s:
            return
        self._t_status = t
        tilt = float(self.estimator.tilt.status(t).get("tilt_rad", 0.0))
        label = "retrieving" if self.mode == Mode.RETRIEVING else str(action)
        self.link.send(RobotStatus(label, str(self.estimator.load_state(t)), tilt), t)
        sent.append("RobotStatus")
