"""MissionStateEstimator: raw readings, poses, motion and mission events -> MissionState.

Feed every reading as it arrives (`on_range`, `on_force`, `on_imu`, `on_target_pose`), the
gait's commanded motion (`on_motion_command`), the grasp check (`on_grasp_check`) and mission
events (`on_event`); call `state(t)` once per control tick (it also advances the dwell timers)
and `status(t)` for logs. Every input carries its own time; there is no wall clock here.
"""

from __future__ import annotations

import math
from enum import StrEnum

from pydantic import Field

from spibot.config import ParamsModel
from spibot.core.dwell import Dwell
from spibot.core.estimation.target_tracker import PoseLike, TargetTracker, TrackerParams
from spibot.core.estimation.tether_load import (
    FallbackParams,
    ForceHealth,
    GroundContactFallback,
    LoadState,
    TetherLoadClassifier,
    TetherLoadParams,
)
from spibot.core.estimation.tilt import TiltEstimator, TiltParams
from spibot.core.estimation.ultrasonic import OverTargetDetector, UltrasonicParams
from spibot.core.messages import AbortMission, GraspConfirmed, RetryRequest, StartMission
from spibot.core.mission_state import MissionState
from spibot.devices import ForceReading, ImuReading, RangeReading


class MissionEvent(StrEnum):
    START = "start"  # StartMission received
    RETRY = "retry"  # RetryRequest sent
    ABORT = "abort"  # AbortMission received
    GRASP_CONFIRMED = "grasp_confirmed"  # GraspConfirmed sent: the drone will reel in
    LIFT_OFF = "lift_off"  # the runtime knows the robot left the ground
    HANGING = "hanging"  # the robot is known to hang now (stowed / lifted after a retry)


class EstimatorParams(ParamsModel):
    ultrasonic: UltrasonicParams = Field(default_factory=UltrasonicParams)
    load: TetherLoadParams = Field(default_factory=TetherLoadParams)
    fallback: FallbackParams = Field(default_factory=FallbackParams)
    tilt: TiltParams = Field(default_factory=TiltParams)
    tracker: TrackerParams = Field(default_factory=TrackerParams)
    tilt_threshold_rad: float = Field(
        math.radians(30.0),
        gt=0,
        description="Default only: the selection params own the tilt threshold; pass theirs "
        "to the constructor (brief: 25-35 deg, above a ~10 deg deck roll).",
    )
    liftoff_confirm_s: float = Field(
        1.0,
        gt=0,
        description="Ground contact ends only after this long without slack: a drone drifting "
        "can pull the wire taut for a moment while the robot walks.",
    )
    latch_unstable: bool = Field(
        True,
        description="Keep `unstable` once tripped until retry/abort/start/lift-off, so the "
        "retry is not abandoned when the tilt recovers for a moment.",
    )
    unknown_distance_m: float = Field(
        3.0,
        gt=0,
        description="distance_m before any target pose (beyond the ~1 m landing offset, paper); "
        "heading_error_rad is then 0. status()['target']['known'] tells the truth.",
    )
    touchdown_sigma_m: float = Field(
        0.5,
        gt=0,
        description="Target uncertainty set at touchdown: the drone moved the robot while it "
        "hung, which odometry cannot see (~0.5 m pendulum/drift, est.).",
    )
    moving_speed_mps: float = Field(0.005, ge=0, description="Commanded |v| above = moving.")
    moving_rate_radps: float = Field(0.02, ge=0, description="Commanded |omega| above = moving.")
    imu_stuck_s: float = Field(
        0.5, gt=0, description="Identical IMU samples this long = stuck (MPU6050 noise, HW)."
    )
    us_spacing_m: float = Field(
        0.2,
        gt=0,
        description="Front-to-rear ultrasonic spacing (robot MJCF sites at x = +-0.1 m): with "
        "the IMU dead or stuck, their range difference is the fallback pitch (roll unseen).",
    )


def _event_of(event: object) -> MissionEvent:
    if isinstance(event, MissionEvent):
        return event
    if isinstance(event, StartMission):
        return MissionEvent.START
    if isinstance(event, RetryRequest):
        return MissionEvent.RETRY
    if isinstance(event, AbortMission):
        return MissionEvent.ABORT
    if isinstance(event, GraspConfirmed):
        return MissionEvent.GRASP_CONFIRMED
    if isinstance(event, str):
        return MissionEvent(event)
    raise TypeError(f"not a mission event: {event!r}")


class MissionStateEstimator:
    """All mission-state estimation in one object (see module docstring for the feed)."""

    def __init__(
        self, params: EstimatorParams | None = None, tilt_threshold_rad: float | None = None
    ) -> None:
        self.p = params or EstimatorParams()
        thr = self.p.tilt_threshold_rad if tilt_threshold_rad is None else tilt_threshold_rad
        self.detector = OverTargetDetector(self.p.ultrasonic)
        self.load = TetherLoadClassifier(self.p.load)
        self.fallback = GroundContactFallback(self.p.fallback)
        self.tilt = TiltEstimator(thr, self.p.tilt)
        self.tracker = TargetTracker(self.p.tracker)
        self.mission_started = False
        self.ground_contact = False
        self.contact_source = "none"
        self._load_not_slack = Dwell(self.p.liftoff_confirm_s)  # on the ground, = lifted off
        self._unstable_latched = False
        self.grasp_failed = False  # this attempt's grasp failed: part of s_u until the next start
        self._lift_expected = False
        self._v = 0.0
        self._omega = 0.0
        self._t_imu: float | None = None
        self._imu_last: tuple | None = None
        self._imu_repeating = Dwell(self.p.imu_stuck_s)  # identical consecutive samples
        self._proxy_tilted = Dwell(self.p.tilt.persistence_s)  # fallback pitch above threshold
        self._tilt_threshold = thr
        self._t_now: float | None = None
        self.events: list[tuple[float, str]] = []
        self.attempt = 0

    # -- inputs ------------------------------------------------------------------------------
    def _moving(self) -> bool:
        return abs(self._v) > self.p.moving_speed_mps or abs(self._omega) > self.p.moving_rate_radps

    def _note(self, t: float) -> None:
        if self._t_now is None or t > self._t_now:
            self._t_now = t

    def on_range(self, r: RangeReading) -> None:
        self._note(r.t)
        self.detector.on_range(r, moving=self._moving())
        self.fallback.on_range(r.sensor, r.t, r.distance_m)

    def on_force(self, f: ForceReading) -> None:
        self._note(f.t)
        self.load.on_force(f)

    def on_imu(self, i: ImuReading) -> None:
        self._note(i.t)
        sample = (*i.accel_mps2, *i.gyro_radps)
        self._imu_repeating.update(i.t, sample == self._imu_last)
        self._imu_last = sample
        self._t_imu = i.t
        self.tilt.on_imu(i)
        self.fallback.on_imu(i)
        # Heading: rate about the world vertical; bias learnt only while standing on the ground
        # (hanging, the robot twists on the wire even when commanded still).
        self.tracker.on_yaw_rate(
            i.t, self.tilt.yaw_rate_world(i.gyro_radps), learn_bias=self.ground_contact
        )

    def on_target_pose(self, pose: PoseLike, t_received: float | None = None) -> bool:
        """A TargetPose (or TargetObservation); returns True if accepted."""
        t = t_received if t_received is not None else (self._t_now or pose.t_capture)
        self._note(t)
        return self.tracker.on_target_pose(pose, t, replace=not self.ground_contact)

    def on_motion_command(self, v_mps: float, omega_radps: float, t: float) -> None:
        """The forward speed and yaw rate the gait is executing from time t on."""
        self._note(t)
        self._v, self._omega = float(v_mps), float(omega_radps)
        self.tracker.on_motion_command(t, v_mps, omega_radps)

    def on_grasp_stroke(self, active: bool, t: float) -> None:
        """The legs are opening/closing around the target (see OverTargetDetector.set_hold)."""
        self._note(t)
        self.detector.set_hold(active)

    def on_grasp_check(self, legs_stalled_on_target: bool, t: float) -> None:
        self._note(t)
        self.fallback.legs_stalled = bool(legs_stalled_on_target)

    def on_grasp_failed(self, t: float) -> None:
        """The grasp check failed: a retry is needed (s_u) until the next StartMission."""
        self._note(t)
        self.grasp_failed = True

    def on_event(self, event: object, t: float) -> None:
        """StartMission / RetryRequest / AbortMission / GraspConfirmed or a MissionEvent."""
        self._note(t)
        ev = _event_of(event)
        self.events.append((t, str(ev)))
        if ev == MissionEvent.START:
            self.mission_started = True
            self._unstable_latched = False
            self.grasp_failed = False
            self._lift_expected = False
            self.attempt += 1
        elif ev in (MissionEvent.RETRY, MissionEvent.ABORT, MissionEvent.LIFT_OFF):
            self._end_mission()
            if ev != MissionEvent.LIFT_OFF:
                self.tracker.reset_target()
            self._lift_expected = ev != MissionEvent.ABORT
        elif ev == MissionEvent.GRASP_CONFIRMED:
            self._lift_expected = True
        elif ev == MissionEvent.HANGING:
            self.load.begin_hanging_calibration()
            self.fallback.reset()
            self._set_contact(False)

    def _end_mission(self) -> None:
        self.mission_started = False
        self._unstable_latched = False

    # -- fusion ------------------------------------------------------------------------------
    def fsr_usable(self, t: float) -> bool:
        return self.load.health(t) == ForceHealth.OK and self.load.state != LoadState.UNKNOWN

    def _set_contact(self, contact: bool) -> None:
        if contact == self.ground_contact:
            return
        self.ground_contact = contact
        if contact:
            self.detector.start_baseline()
            # Poses fused while hanging used an unknown translation: keep the guess, but let
            # the next pose replace it (wide gate, gain ~1).
            self.tracker.inflate(self.p.touchdown_sigma_m)
            self._lift_expected = False
        else:
            self.detector.reset()
            if self.mission_started:
                self.events.append((self._t_now or 0.0, "lift_off_detected"))
                self._end_mission()

    def _update(self, t: float) -> None:
        self.load.note_time(t)  # a sensor that never speaks must still turn 'dead'
        healthy = self.detector.healthy(t)
        fb_landed = self.fallback.update(t, healthy)
        if self.fsr_usable(t):
            self.contact_source = "fsr"
            slack = self.load.state == LoadState.SLACK
        else:
            self.contact_source = "fallback"
            slack = fb_landed
        if slack:
            self._load_not_slack.reset()
            self._set_contact(True)
        elif self.ground_contact:
            not_slack_long_enough = self._load_not_slack.update(t, True)
            if not_slack_long_enough or (self.contact_source == "fallback" and not fb_landed):
                self._load_not_slack.reset()
                self._set_contact(False)
        if self.ground_contact:
            self.tracker.advance(t)
            self.detector.update(t, travel_m=self.tracker.travel_m)
        if self.mission_started and self._tilt_unstable(t):
            self._unstable_latched = True

    def _tilt_unstable(self, t: float) -> bool:
        """The tilt rule, or with the IMU dead / stuck its fallback: the pitch the ultrasonic
        pair sees on the ground (both healthy, neither over the case)."""
        if self.imu_health(t) == "ok":
            return self.tilt.unstable(t)
        pitch = self.fallback_pitch_rad(t)
        return self._proxy_tilted.update(t, pitch is not None and pitch > self._tilt_threshold)

    def fallback_pitch_rad(self, t: float) -> float | None:
        """|pitch| from the front and rear ranges, or None when they cannot tell."""
        sensors = self.detector.sensors
        front, rear = sensors.get("front"), sensors.get("rear")
        if not self.ground_contact or front is None or rear is None:
            return None
        if len(self.detector.healthy(t)) < 2 or front.on or rear.on:
            return None
        f, r = front.last_m, rear.last_m
        if f is None or r is None:
            return None
        return abs(math.atan2(r - f, self.p.us_spacing_m))

    def load_state(self, t: float) -> LoadState:
        if self.fsr_usable(t):
            return self.load.state
        return self.fallback.load_state(t, self.detector.healthy(t), self._lift_expected)

    def state(self, t: float) -> MissionState:
        """The mission state at time t (call every control tick)."""
        self._note(t)
        self._update(t)
        rel = self.tracker.relative(t)
        distance, heading = (self.p.unknown_distance_m, 0.0) if rel is None else rel
        unstable_now = self._tilt_unstable(t)
        if self.p.latch_unstable:
            unstable = self.mission_started and (self._unstable_latched or unstable_now)
        else:
            unstable = self.mission_started and unstable_now
        # s_u = "a retry is needed" (paper): the tilt rule OR a failed grasp.
        unstable = unstable or (self.mission_started and self.grasp_failed)
        return MissionState(
            mission_started=self.mission_started,
            landed=self.mission_started and self.ground_contact,
            heading_error_rad=float(heading),
            distance_m=float(distance),
            over_target=self.ground_contact and self.detector.over_target,
            unstable=bool(unstable),
        )

    def imu_health(self, t: float) -> str:
        if self._t_imu is None or t - self._t_imu > self.p.tilt.stale_after_s:
            return "dead"
        if self._imu_repeating.has_held(t):
            return "stuck"
        return "ok"

    def target_lost(self, t: float) -> bool:
        """No accepted pose for lost_s while the mission runs and we are not over the target."""
        return (
            self.mission_started
            and not (self.ground_contact and self.detector.over_target)
            and self.tracker.lost(t)
        )

    def status(self, t: float | None = None) -> dict:
        """JSON-serialisable breakdown for logs."""
        t = self._t_now if t is None else t
        t = 0.0 if t is None else t
        healthy = self.detector.healthy(t)
        return {
            "t": t,
            "mission_started": self.mission_started,
            "attempt": self.attempt,
            "ground_contact": self.ground_contact,
            "contact_source": self.contact_source,
            "load_state": str(self.load_state(t)),
            "load": self.load.status(t),
            "fallback": {
                "landed": self.fallback.landed,
                "reason": self.fallback.reason,
                "grip_secure": self.fallback.grip_secure(t, healthy),
                "legs_stalled": self.fallback.legs_stalled,
            },
            "ultrasonic": self.detector.status(t),
            "imu_health": self.imu_health(t),
            "tilt": self.tilt.status(t),
            "unstable_latched": self._unstable_latched,
            "target": self.tracker.status(t),
            "target_lost": self.target_lost(t),
            "events": [list(e) for e in self.events[-10:]],
        }
