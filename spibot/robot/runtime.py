"""The onboard robot runtime: one fixed-rate tick = devices -> estimate -> planner -> behaviour.

The same class runs on the Jetson (hardware devices, serial radio) and in simulation (MuJoCo
devices, simulated SiK channel): it only sees the protocols of `spibot.devices`, a link
endpoint with send/poll/tick, and the time `t` the caller passes in.

Mission modes around the paper's per-tick selection:
- waiting: hanging or folded, no mission (the planner answers `idle`);
- ground: StartMission received; every tick a_t = argmax g_i alpha_i(S_t) chooses the action;
- retrieving: GraspConfirmed sent; the legs keep squeezing whatever the planner says, because
  the ground phase is over (the paper's "Retrieving", Fig. 4-F, is the drone's action);
  its ultrasonics watch the case under the body, and a case gone is reported (RetryRequest
  target_dropped; spibot.robot.case_watch) while the legs go on squeezing;
- retry_wait: RetryRequest sent; folded until the drone starts the next attempt.
s_u is "a retry is needed": the IMU tilt rule OR a failed grasp (paper: "If an unstable state is
detected or the robot fails to grasp the target, the retrying action initiates"). The
estimator owns it: the runtime reports a failed grasp (`on_grasp_failed`) and reads s_u back
from `estimator.state(t)` like every other state variable.

Commands are scoped (`spibot.robot.command_scope`): the robot adopts (mission_id, attempt) from
the StartMission it acts on, ignores repeats and stale starts, ignores (and counts) an
AbortMission of another scope, and sends GraspConfirmed / RetryRequest with its own scope.

Link failsafe (`link_failsafe_s` without a frame from the drone): in the ground mode the robot
stops walking and holds its posture (legs closed on a case stay closed); the planner still
runs (its record is logged) but nothing it decides is acted on: no motion, no grasp judged,
no retry asked. When the drone is heard
again it resumes, tells the drone how long it was cut off (STATUSTEXT) and sends its last
report again (GraspConfirmed / RetryRequest) in case the first copy died in the silence.
Whatever the link does: legs closed on a case that leave the ground stay closed (retrieving).

Device faults (`spibot.robot.fault_watch`): every tick the watch looks at the estimator's
sensor health and, on a bus that answers whole sweeps (the simulation's), at a POS_READ every
0.1 s; each new fault goes to the drone as STATUSTEXT ("fault imu dead") and into
`faults_detected`. A servo bus that stops answering on the ground (legs not closed on a case)
ends the attempt: RetryRequest(device_fault), which the drone answers by reeling the robot in
and ending the mission. Closed legs stay closed: a bus-servo holds its last target. A sagging
pack (VIN under fault_watch's supply_sag_v) ends the attempt the same way while the robot is on
the ground, legs closed or not: the legs open there rather than lift a case on a grip the
pack can brown out.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from enum import StrEnum
from typing import Protocol

import numpy as np
from pydantic import BaseModel, Field, model_validator

from spibot.config import ParamsModel
from spibot.core.actions import Action
from spibot.core.constants import CONTROL_PERIOD_S
from spibot.core.estimation.estimator import EstimatorParams, MissionEvent, MissionStateEstimator
from spibot.core.estimation.link_watch import LinkChange, LinkLossEvent, LinkWatch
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
from spibot.core.mission_state import MissionState
from spibot.core.planners import make_planner
from spibot.core.planners.base import Planner
from spibot.core.postures import Posture
from spibot.robot.behaviours import (
    CLOSED_GRASP_PHASES,
    BehaviourCommand,
    BehaviourParams,
    Behaviours,
)
from spibot.robot.case_watch import CaseWatch, CaseWatchParams
from spibot.robot.command_scope import CommandScope, StartVerdict
from spibot.robot.devices import RobotDevices
from spibot.robot.fault_watch import FaultWatchParams, RobotFaultWatch

__all__ = [
    "LinkLossEvent",
    "Mode",
    "RobotDevices",
    "RobotLink",
    "RobotRuntime",
    "RuntimeParams",
    "TickRecord",
]

log = logging.getLogger(__name__)

LINK_FAILSAFE_LABEL = "link_failsafe"  # RobotStatus action while the failsafe holds


class RobotLink(Protocol):
    """The MAVLink endpoint as the runtime uses it (`spibot.link.endpoint.LinkEndpoint`)."""

    last_peer_heartbeat_t: float | None  # when the drone's last HEARTBEAT arrived

    def send(self, msg: AppMessage, t: float) -> object: ...

    def send_text(self, text: str, t: float) -> None: ...

    def poll(self, t: float) -> list[AppMessage]: ...

    def tick(self, t: float) -> None: ...


class Mode(StrEnum):
    WAITING = "waiting"
    GROUND = "ground"
    RETRIEVING = "retrieving"
    RETRY_WAIT = "retry_wait"


class RuntimeParams(ParamsModel):
    tick_s: float = Field(
        CONTROL_PERIOD_S, gt=0, description="50 Hz, as the JetHexa's own control loop."
    )
    status_period_s: float = Field(
        0.5, gt=0, description="RobotStatus to the drone at 2 Hz (the drone wants >= 1 Hz)."
    )
    link_failsafe_s: float = Field(
        3.0,
        gt=0,
        description="Nothing heard from the drone (HEARTBEAT 1 Hz, poses 10 Hz) this long = "
        "link lost: stop walking and hold. Shorter than the drone's 5 s (ArduPilot's GCS "
        "failsafe, LINK) because the robot walks blind on dead reckoning meanwhile (<= 0.63 m "
        "at 0.21 m/s) and a stop costs little and is undone when the link returns. On the "
        "ground poses come at 10 Hz: the longest gap in the six test_mission seeds was 1.1 s; "
        "off the ground only heartbeats (longest gap 2.2 s, one lost), where a false loss "
        "changes nothing (the robot is folded or holding the case).",
    )
    behaviours: BehaviourParams = Field(default_factory=BehaviourParams)
    estimator: EstimatorParams = Field(default_factory=EstimatorParams)
    faults: FaultWatchParams = Field(default_factory=FaultWatchParams)
    case_watch: CaseWatchParams = Field(default_factory=CaseWatchParams)

    @model_validator(mode="after")
    def _one_tick(self) -> RuntimeParams:
        # The gait advances its phase by its own tick_s each call: the loop must run at it.
        if self.behaviours.gait.tick_s != self.tick_s:
            raise ValueError(
                f"tick_s {self.tick_s} must equal behaviours.gait.tick_s "
                f"{self.behaviours.gait.tick_s} (the gait steps once per tick)"
            )
        return self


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
    link_failsafe: bool = False  # the drone was not heard for link_failsafe_s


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
        self.scope = CommandScope()
        self.link_watch = LinkWatch(self.p.link_failsafe_s)
        self._retry_sent = False
        self._last_report: GraspConfirmed | RetryRequest | None = None  # to send again
        self._t_link_back = -np.inf  # when the drone was heard again after a loss
        self._t_status: float | None = None
        self._want_positions = False
        self._last_joints: np.ndarray | None = None
        self._booted = False
        self.t_start = 0.0
        self.last_action = Action.IDLE
        self.fault_watch = RobotFaultWatch(self.p.faults)
        self.case_watch = CaseWatch(self.p.case_watch)
        # Only a bus that answers all 12 servos per call is polled for the watch (the
        # simulation's); the real PolledServoBus sweeps one servo a tick and has its health().
        self._poll_servos = bool(getattr(devices.servos, "full_sweep_reads", False))

    @property
    def attempt(self) -> int:
        """The attempt of the StartMission the robot acts on (0 before any)."""
        return self.scope.attempt

    @property
    def mission_id(self) -> int:
        """The drone's mission id from that StartMission (0 = unscoped or none yet)."""
        return self.scope.mission_id

    @property
    def ignored_commands(self) -> dict[str, int]:
        """Stale StartMission / out-of-scope AbortMission commands ignored, by type."""
        return dict(self.scope.ignored)

    @property
    def link_failsafe(self) -> bool:
        """The drone has not been heard for link_failsafe_s: the robot holds still."""
        return self.link_watch.lost

    @property
    def link_losses(self) -> list[LinkLossEvent]:
        """One event per link loss (`to_dict()` for the report), oldest first."""
        return self.link_watch.events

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
                self.case_watch.on_range(r)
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

    def _poll_link(self, t: float) -> list[str]:
        """Messages from the drone, handled in arrival order; the link watch hears them."""
        received = []
        for msg in self.link.poll(t):
            received.append(type(msg).__name__)
            self.link_watch.heard(t)
            self._handle(msg, t)
        heartbeat_t = self.link.last_peer_heartbeat_t
        if heartbeat_t is not None:
            self.link_watch.heard(heartbeat_t)
        return received

    def _handle(self, msg: AppMessage, t: float) -> None:
        if isinstance(msg, TargetPose):
            self.estimator.on_target_pose(msg, t)
        elif isinstance(msg, StartMission):
            self._on_start(msg, t)
        elif isinstance(msg, AbortMission):
            if not self.scope.accepts_abort(msg):
                log.warning("t=%.2f ignored %r (scope %s)", t, msg, self.scope.scope)
            elif self.mode == Mode.GROUND and self.behaviours.legs_closed_on_case:
                # The legs may hold the case: keep them closed and let the drone's load check
                # tell (it lifts a robot that holds the target; opening could drop it).
                self.mode = Mode.RETRIEVING
            elif self.mode in (Mode.GROUND, Mode.RETRY_WAIT):
                self.mode = Mode.WAITING
                self.behaviours.reset()
                self.estimator.on_event(msg, t)

    def _on_start(self, msg: StartMission, t: float) -> None:
        verdict = self.scope.judge_start(msg)
        if verdict is StartVerdict.STALE:
            log.warning("t=%.2f ignored stale %r (scope %s)", t, msg, self.scope.scope)
        if verdict is not StartVerdict.NEW:
            return  # a repeat of the start we act on, or an old one
        self.scope.adopt(msg)
        self.t_start = t
        self.case_watch.stop()
        self.mode = Mode.GROUND
        self._retry_sent = False
        self._last_report = None
        self.behaviours.reset()
        self.planner.reset()
        self.estimator.on_event(msg, t)

    def _send_report(
        self, msg: GraspConfirmed | RetryRequest, t: float, sent: list[str], again: bool = False
    ) -> None:
        """A report to the drone, in the current scope (kept to send again after a loss)."""
        self.link.send(msg, t)
        self._last_report = msg
        label = type(msg).__name__
        if isinstance(msg, RetryRequest):
            label += f":{msg.reason}"
        sent.append(label + (":again" if again else ""))

    # -- link failsafe ---------------------------------------------------------------------
    def _watch_link(self, t: float, sent: list[str]) -> None:
        doing = self._grasp_phase() if self.behaviours.legs_closed_on_case else self.last_action
        state = f"{self.mode}/{doing}"
        change = self.link_watch.update(t, state)
        current = self.link_watch.current
        if change is LinkChange.LOST and current is not None:
            current.response = self._failsafe_response()
            log.warning("t=%.2f link lost (%s): %s", t, state, current.response)
        elif change is LinkChange.RESTORED:
            self._on_link_restored(t, sent)

    def _failsafe_response(self) -> str:
        if self.mode == Mode.RETRIEVING or self.behaviours.legs_closed_on_case:
            return "keep_grasp"
        if self.mode == Mode.GROUND:
            return "stop_and_hold"
        return "stay_folded"

    def _on_link_restored(self, t: float, sent: list[str]) -> None:
        event = self.link_watch.events[-1]
        silence = event.silence_s or 0.0
        self.link.send_text(f"link lost {silence:.1f} s ({event.state_lost})", t)
        sent.append("STATUSTEXT:link_lost")
        self._t_link_back = t
        # The report may have died in the silence (the endpoint gives up after ~5 s): again,
        # in its own scope; a drone already past it ignores it.
        if self._last_report is not None and self.mode in (Mode.RETRIEVING, Mode.RETRY_WAIT):
            self._send_report(self._last_report, t, sent, again=True)

    # -- the tick --------------------------------------------------------------------------
    def tick(self, t: float) -> TickRecord:
        if not self._booted:
            # Before the first descent the robot hangs stowed under the drone: calibrate the
            # tether-load 'hanging' level now.
            self.estimator.on_event(MissionEvent.HANGING, t)
            self._booted = True
        readings = self._read_devices()
        received = self._poll_link(t)
        sent: list[str] = []
        self._watch_link(t, sent)
        state = self.estimator.state(t)
        decision = self.planner.decide(state, t)
        action = decision.action
        measured, watched = self._read_servos(t)
        self._watch_faults(t, watched, sent)
        command = self._command(action, state, t, measured, sent)
        self._want_positions = command.read_positions
        self._last_joints = command.joints
        self.estimator.on_grasp_stroke(
            self.mode == Mode.GROUND and self._grasp_phase() in ("settle", *CLOSED_GRASP_PHASES),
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
            grasp_phase=self._grasp_phase(),
            link_failsafe=self.link_failsafe,
        )

    def _read_servos(self, t: float) -> tuple[np.ndarray | None, np.ndarray | None | bool]:
        """(positions for the behaviours if they asked, positions for the watch or False)."""
        watch = self._poll_servos and self.fault_watch.wants_positions(t)
        if not (self._want_positions or watch):
            return None, False
        positions = self.devices.servos.read_positions()
        return (positions if self._want_positions else None), (positions if watch else False)

    def _watch_faults(self, t: float, positions: np.ndarray | None | bool, sent: list[str]) -> None:
        """New device faults -> STATUSTEXT; a silent servo bus on the ground ends the attempt."""
        tracking = self.mode in (Mode.GROUND, Mode.WAITING) and not (
            self.behaviours.legs_closed_on_case
        )
        watch = self.fault_watch
        found = watch.update(t, self.estimator, positions, self._last_joints, tracking)
        found += watch.supply(t, self.devices.servos.read_supply_v())
        for report in found:
            log.warning("t=%.2f %s", t, report.text)
            self.link.send_text(report.text, t)
            sent.append(f"STATUSTEXT:fault:{report.device}:{report.kind}")
        legs_closed = self.behaviours.legs_closed_on_case
        # A sagging pack ends the attempt even with the legs closed on the case, while it is
        # still on the ground: opening them there drops nothing, lifting it could (the
        # squeeze's stall current browns the servos out in the air).
        if (
            self.mode == Mode.GROUND
            and not self._retry_sent
            and (
                (watch.bus_silent(t) and not legs_closed)
                or (watch.supply_sags and self.estimator.ground_contact)
            )
        ):
            mission_id, attempt = self.scope.scope
            reason = RetryReason.DEVICE_FAULT
            self._send_report(RetryRequest(reason, mission_id, attempt), t, sent)
            self._retry_sent = True
            self.estimator.on_event(MissionEvent.RETRY, t)
            self.mode = Mode.RETRY_WAIT
            self.behaviours.reset()

    def _grasp_phase(self) -> str | None:
        grasp = self.behaviours.grasp
        return grasp.phase if grasp is not None else None

    def _command(
        self,
        action: Action,
        state: MissionState,
        t: float,
        measured: np.ndarray | None,
        sent: list[str],
    ) -> BehaviourCommand:
        """What the legs do this tick, by mode; the failsafe and a held case come first."""
        if (
            self.mode == Mode.GROUND
            and self.behaviours.legs_closed_on_case
            and not self.estimator.ground_contact
        ):
            # Lifted with the legs closed (the drone reeled in without a confirmed grasp, e.g.
            # after a link loss): opening now would drop a case from height. Keep squeezing.
            log.warning("t=%.2f lifted with the legs closed: keep the grasp", t)
            self.mode = Mode.RETRIEVING
        if self.mode == Mode.RETRIEVING:
            self._watch_case(t, sent)
            return self.behaviours.hold_grasp()
        if self.mode == Mode.GROUND and self.link_failsafe:
            last = self._last_joints
            if last is None:
                last = self.behaviours.posture(Posture.STABILIZING)
            return self.behaviours.hold_still(last)
        if self.mode == Mode.GROUND:
            command = self.behaviours.step(action, state, t, measured)
            self._after_behaviour(action, t, sent)
            return command
        return self.behaviours.step(Action.IDLE, state, t, None)

    def _watch_case(self, t: float, sent: list[str]) -> None:
        """Lifted after a confirmed grasp: tell the drone once if the case is no longer held.

        The legs keep squeezing either way (a wrong verdict must not drop a held case); the
        drone decides (spibot.robot.case_watch).
        """
        if not self.case_watch.lost(t):
            return
        self.case_watch.stop()
        mission_id, attempt = self.scope.scope
        log.warning("t=%.2f the held case is gone from under the body", t)
        self._send_report(RetryRequest(RetryReason.TARGET_DROPPED, mission_id, attempt), t, sent)

    def _after_behaviour(self, action: Action, t: float, sent: list[str]) -> None:
        grasp = self.behaviours.grasp
        mission_id, attempt = self.scope.scope
        if action == Action.GRASPING and grasp is not None:
            if grasp.result is not None:
                self.estimator.on_grasp_check(grasp.result.n_stalled > 0, t)
            if grasp.phase == "holding":
                self._send_report(GraspConfirmed(mission_id, attempt), t, sent)
                self.estimator.on_event(MissionEvent.GRASP_CONFIRMED, t)
                self.mode = Mode.RETRIEVING
                self.case_watch.start(t)
            elif grasp.phase == "failed":
                if grasp.unjudged and not self.estimator.grasp_failed:
                    self.link.send_text("grasp not judged: no servo position reads", t)
                    sent.append("STATUSTEXT:grasp_unjudged")
                self.estimator.on_grasp_failed(t)
        if action == Action.RETRY and not self._retry_sent:
            reason = RetryReason.GRASP_FAILED if self.grasp_failed else RetryReason.UNSTABLE
            self._send_report(RetryRequest(reason, mission_id, attempt), t, sent)
            self._retry_sent = True
            self.estimator.on_event(MissionEvent.RETRY, t)
            self.mode = Mode.RETRY_WAIT
            self.behaviours.reset()
        elif (
            action != Action.GRASPING
            and t - max(self.t_start, self._t_link_back) > self.estimator.tracker.p.lost_s
            and self.estimator.target_lost(t)
            and not self._retry_sent
        ):
            # No pose for lost_s (the start counts as one, and so does the link's return: the
            # drone could not send any while it was cut off): the drone cannot see the target
            # any more, so a new landing is the way out.
            self._send_report(RetryRequest(RetryReason.TARGET_LOST, mission_id, attempt), t, sent)
            self._retry_sent = True
            self.estimator.on_event(MissionEvent.RETRY, t)
            self.mode = Mode.RETRY_WAIT

    def _send_status(self, t: float, action: Action, sent: list[str]) -> None:
        if self._t_status is not None and t - self._t_status < self.p.status_period_s:
            return
        self._t_status = t
        tilt = self.estimator.tilt.tilt_rad
        if self.link_failsafe:
            label = LINK_FAILSAFE_LABEL
        elif self.mode == Mode.RETRIEVING:
            label = "retrieving"
        else:
            label = str(action)
        self.link.send(RobotStatus(label, str(self.estimator.load_state(t)), tilt), t)
        sent.append("RobotStatus")
