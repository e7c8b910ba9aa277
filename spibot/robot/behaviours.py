"""Behaviours: what each selected action does with the legs, tick by tick.

A behaviour turns (action, mission state) into 12 joint targets with a move time, plus the
forward speed and yaw rate the gait executes (the estimator's odometry input). Pure: no devices.
The planner decides *which* action; these decide *how*.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from pydantic import Field

from spibot.config import ParamsModel
from spibot.core.actions import Action
from spibot.core.gait import GaitParams, TripodGait
from spibot.core.grasp_check import GraspCheck, GraspCheckParams, check_grasp
from spibot.core.mission_state import MissionState
from spibot.core.postures import Posture, PostureParams, posture_joints

# Grasp phases in which the legs are closed (or closing) on the case: nothing may open them.
CLOSED_GRASP_PHASES = ("closing", "judging", "holding")


class BehaviourParams(ParamsModel):
    gait: GaitParams = Field(default_factory=GaitParams)
    postures: PostureParams = Field(default_factory=PostureParams)
    grasp_check: GraspCheckParams = Field(default_factory=GraspCheckParams)
    turn_gain_per_s: float = Field(
        2.0, gt=0, description="Yaw-rate command per rad of heading error (P control, est.)."
    )
    min_turn_rate_radps: float = Field(
        0.25,
        ge=0,
        description="Aligning never commands a slower turn: tiny strides only flex the feet "
        "on soft ground (grass) and the robot stalls a few degrees off (seen in simulation).",
    )
    approach_heading_slowdown_rad: float = Field(
        0.6,
        gt=0,
        description="Forward speed scales with cos of the heading error, and is zero beyond this.",
    )
    forward_hold_radius_m: float = Field(
        0.15,
        gt=0,
        description="Inside this distance the bearing to the target is ill-defined (the target "
        "is under the body): hold the current heading instead of steering.",
    )
    posture_move_time_s: float = Field(
        0.4, gt=0, description="Move time to a posture (joints well under the servo speed)."
    )
    grasp_close_time_s: float = Field(
        0.6, gt=0, description="Move time of the closing stroke (HX-35H: ~0.18 s/60 deg)."
    )
    grasp_settle_s: float = Field(
        0.5, ge=0, description="Wait after the closing move before judging the grip."
    )
    grasp_confirm_reads: int = Field(
        2, ge=1, description="Position reads that must all show the grip (POS_READ ~70 ms)."
    )
    grasp_confirm_interval_s: float = Field(
        0.2,
        ge=0,
        description="Time between those reads: legs freed by a slipping case move "
        "~1 rad in 0.2 s at the servo's speed, far past the stall threshold.",
    )
    grasp_judge_timeout_s: float = Field(
        3.0,
        gt=0,
        description="A grasp still not judged this long after the closing stroke (no usable "
        "position reads: servo bus silent or garbled) counts as failed, so the robot asks for "
        "a retry instead of waiting for ever. Judging takes ~0.3 s in simulation and ~0.75 s "
        "on the bus (two 12-tick round-robin sweeps 0.2 s apart): 3 s never cuts a real one.",
    )
    grasp_max_tries: int = Field(
        2,
        ge=1,
        description="Closing strokes per landing before the grasp counts as failed (then "
        "retry); between strokes the robot backs off and comes over the case again.",
    )
    grasp_backoff_s: float = Field(
        3.0, ge=0, description="How long to walk back after an off-centre grasp."
    )
    grasp_backoff_speed_mps: float = Field(
        0.15,
        gt=0,
        description="Backing-off speed: 0.45 m back, so the case leaves the sensors and the "
        "drone sees it again past the robot's body (a 0.22 m back-off re-approached on the same "
        "dead-reckoned error).",
    )
    stop_before_grasp_s: float = Field(
        0.3, ge=0, description="Let the gait settle into the open stance before closing."
    )


@dataclass
class BehaviourCommand:
    joints: np.ndarray
    move_time_s: float
    v_mps: float = 0.0
    omega_radps: float = 0.0
    read_positions: bool = False  # ask the runtime for measured joints next tick (slow on HW)


@dataclass
class GraspProgress:
    """The grasp sub-sequence: settle in the open stance, close, wait, judge."""

    t_start: float
    phase: str = "settle"  # settle -> closing -> judging -> holding | failed
    t_phase: float = 0.0
    tries: int = 0
    reads: int = 0  # consecutive position reads that showed a grip
    t_next_read: float | None = None
    result: GraspCheck | None = None
    unjudged: bool = False  # failed because no position reads came (grasp_judge_timeout_s)
    history: list[str] = field(default_factory=list)


class Behaviours:
    """One instance per robot; keeps the gait phase and the grasp sub-sequence."""

    def __init__(self, params: BehaviourParams | None = None) -> None:
        self.p = params or BehaviourParams()
        self.gait = TripodGait(self.p.gait)
        self.grasp: GraspProgress | None = None
        self.grasp_attempts = 0  # closing strokes since the last landing
        self._last_action: Action | None = None
        self._held_heading_joints: np.ndarray | None = None
        # A learning interface's walk command (spibot.learning, Box actions): while set,
        # `approaching` walks at exactly this (v m/s, omega rad/s), clipped by the gait.
        self.walk_override: tuple[float, float] | None = None

    # -- helpers ---------------------------------------------------------------------------
    def posture(self, name: Posture) -> np.ndarray:
        return posture_joints(name, self.p.postures)

    def _walk(self, v: float, omega: float) -> BehaviourCommand:
        joints = self.gait.step(v, omega)
        v_exec, omega_exec = self.gait.executed_command()
        return BehaviourCommand(joints, self.p.gait.tick_s, v_exec, omega_exec)

    def _turn_command(self, heading: float) -> float:
        return self.p.turn_gain_per_s * heading

    def reset(self) -> None:
        """A new landing: fresh gait, no grasp in progress, grasp attempts counted anew."""
        self.gait.reset()
        self.grasp = None
        self.grasp_attempts = 0
        self._last_action = None

    # -- the actions -----------------------------------------------------------------------
    def step(
        self, action: Action, state: MissionState, t: float, measured: np.ndarray | None
    ) -> BehaviourCommand:
        if action != Action.GRASPING and self._last_action == Action.GRASPING:
            self.grasp = None
        if action != self._last_action and action not in (
            Action.ALIGNING,
            Action.APPROACHING,
            Action.FORWARD_APPROACHING,
        ):
            self.gait.reset()
        self._last_action = action
        if action in (Action.IDLE, Action.STABILIZING, Action.RETRY):
            # Legs extended and low while hanging/landing (paper, Fig. 4-A); the same fold for a
            # retry, so the robot lands well on the next attempt.
            return BehaviourCommand(self.posture(Posture.STABILIZING), self.p.posture_move_time_s)
        if action == Action.ALIGNING:
            omega = self._turn_command(state.heading_error_rad)
            omega = math.copysign(max(abs(omega), self.p.min_turn_rate_radps), omega)
            return self._walk(0.0, omega)
        if action == Action.APPROACHING and self.walk_override is not None:
            return self._walk(*self.walk_override)
        if action == Action.APPROACHING:
            return self._walk(
                self._approach_speed(state), self._turn_command(state.heading_error_rad)
            )
        if action == Action.FORWARD_APPROACHING:
            omega = 0.0
            if state.distance_m > self.p.forward_hold_radius_m:
                omega = self._turn_command(state.heading_error_rad)
            return self._walk(self.gait.max_forward_speed_mps, omega)
        if action == Action.GRASPING:
            return self._grasp_step(t, measured)
        raise ValueError(f"no behaviour for action {action!r}")

    def _approach_speed(self, state: MissionState) -> float:
        heading = abs(state.heading_error_rad)
        if heading >= self.p.approach_heading_slowdown_rad:
            return 0.0
        scale = math.cos(heading * (math.pi / 2) / self.p.approach_heading_slowdown_rad)
        return self.gait.max_forward_speed_mps * scale

    def _grasp_step(self, t: float, measured: np.ndarray | None) -> BehaviourCommand:
        p = self.p
        g = self.grasp
        if g is None:
            g = self.grasp = GraspProgress(t_start=t, t_phase=t)
        open_stance = self.posture(Posture.OPEN)
        closed = self.posture(Posture.GRASP)
        if g.phase == "settle":
            if t - g.t_phase >= p.stop_before_grasp_s:
                g.phase, g.t_phase, g.tries = "closing", t, g.tries + 1
                self.grasp_attempts += 1
                g.history.append(f"close@{t:.2f}")
                return BehaviourCommand(closed, p.grasp_close_time_s)
            return BehaviourCommand(open_stance, p.posture_move_time_s)
        if g.phase == "closing":
            if t - g.t_phase >= p.grasp_close_time_s + p.grasp_settle_s:
                g.phase, g.t_phase = "judging", t
                return BehaviourCommand(closed, p.grasp_close_time_s, read_positions=True)
            return BehaviourCommand(closed, p.grasp_close_time_s)
        if g.phase == "judging" and t - g.t_phase > p.grasp_judge_timeout_s:
            # No verdict in time: the positions never came. Give up on this landing.
            g.phase, g.unjudged, g.t_phase = "failed", True, t
            g.history.append(f"unjudged@{t:.2f}")
        if g.phase == "judging":
            if g.t_next_read is not None:
                if t < g.t_next_read:
                    return BehaviourCommand(closed, p.grasp_close_time_s)
                g.t_next_read = None
                return BehaviourCommand(closed, p.grasp_close_time_s, read_positions=True)
            if measured is None:
                return BehaviourCommand(closed, p.grasp_close_time_s, read_positions=True)
            g.result = check_grasp(closed, measured, p.grasp_check)
            if g.result.confirmed and g.reads < p.grasp_confirm_reads:
                # Stalled once is not enough: read again a moment later, so a case that is
                # slipping away right now (legs still catching up) is not taken for a grip.
                g.reads += 1
                if g.reads < p.grasp_confirm_reads:
                    g.t_next_read = t + p.grasp_confirm_interval_s
                    return BehaviourCommand(closed, p.grasp_close_time_s)
            if g.result.confirmed and g.reads >= p.grasp_confirm_reads:
                g.phase = "holding"
            elif self.grasp_attempts < p.grasp_max_tries:
                # Not all legs on the case: it sits off-centre (the robot cannot step sideways).
                # Open, back off and let the planner bring the robot over it again.
                g.phase = "backoff"
                self.gait.reset()
            else:
                g.phase = "failed"
            g.history.append(f"{g.phase}@{t:.2f}")
            g.t_phase = t
        if g.phase == "backoff":
            if t - g.t_phase < p.grasp_backoff_s:
                return self._walk(-p.grasp_backoff_speed_mps, 0.0)
            # Still over the case after backing off: close again from here.
            self.grasp = GraspProgress(t_start=t, t_phase=t)
            return BehaviourCommand(open_stance, p.posture_move_time_s)
        if g.phase == "failed":
            return BehaviourCommand(open_stance, p.posture_move_time_s)
        return BehaviourCommand(closed, p.grasp_close_time_s)  # holding

    def hold_grasp(self) -> BehaviourCommand:
        """While being reeled in with the target: keep squeezing, whatever is selected."""
        return BehaviourCommand(self.posture(Posture.GRASP), self.p.grasp_close_time_s)

    @property
    def legs_closed_on_case(self) -> bool:
        """A closing stroke is under way or holds: opening now could drop the case."""
        return self.grasp is not None and self.grasp.phase in CLOSED_GRASP_PHASES

    def hold_still(self, last_joints: np.ndarray) -> BehaviourCommand:
        """Link failsafe: stop walking and hold the posture the legs are in.

        The stride ramps down as at any stop (the feet settle onto all six, no leg left in
        the air), then the last joints are held. Legs closed on a case stay closed. The
        grasp sub-sequence and the gait keep their state, so the action resumes from here.
        """
        if self.legs_closed_on_case:
            return self.hold_grasp()
        if self.gait.moving:
            return self._walk(0.0, 0.0)
        return BehaviourCommand(np.array(last_joints, dtype=float), self.p.posture_move_time_s)
