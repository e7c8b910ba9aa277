"""Baseline: a sequential finite-state machine, as a competent engineer would write it.

stabilizing -> aligning -> approaching -> forward_approaching -> grasping, with:
- the spec's thresholds as transition conditions, with hysteresis: approach once s_a >= 0.9,
  fall back to aligning only if s_a <= 0.5 (the heading error grew a lot);
- the forward approach is committed (no fall-back: it is the blind final walk);
- over the target while landed in any ground phase -> grasping;
- a debounce on `landed` before leaving stabilizing; a ground phase that loses `landed`
  goes back to stabilizing;
- a timeout per phase -> retry; instability in any active phase -> retry (except while
  being reeled in holding the target);
- after retry it waits for the drone to restart the mission: `mission_started` going false
  (-> idle), or `landed` changing (the drone lifted or re-landed the robot) -> stabilizing.
Idle until the mission starts. A fresh FSM whose mission has started is in its first phase,
stabilizing. Timeouts use `t` (s), never the wall clock.
"""

from __future__ import annotations

from typing import Any

from pydantic import Field

from spibot.config import ParamsModel
from spibot.core.actions import Action
from spibot.core.dwell import Dwell
from spibot.core.mission_state import MissionState
from spibot.core.planners.base import Decision
from spibot.core.planners.conditions import is_near, s_a_s_d
from spibot.core.precedence import SPEC
from spibot.core.selection import SelectionParams


class FsmParams(ParamsModel):
    selection: SelectionParams = Field(
        default_factory=SelectionParams, description="C_a, C_d, T_d, D used for s_a, s_d."
    )
    aligned_s_a: float = Field(
        SPEC.aligned_s_a, gt=0, le=1, description="aligning -> approaching (spec 'aligned')."
    )
    realign_s_a: float = Field(
        SPEC.badly_aligned_s_a,
        ge=0,
        lt=1,
        description="approaching -> aligning (spec 'badly aligned'); the gap is the hysteresis.",
    )
    near_s_d: float = Field(
        SPEC.near_s_d, gt=0, le=1, description="approaching -> forward (spec 'near T_d')."
    )
    landed_dwell_s: float = Field(
        0.2, ge=0, description="landed must hold this long before aligning (debounce, est.)."
    )
    stabilizing_timeout_s: float = Field(
        40.0, gt=0, description="descent of ~2.5 m at ~0.09 m/s winch line speed (~28 s) + margin."
    )
    aligning_timeout_s: float = Field(
        15.0, gt=0, description="half a turn at >= 17 deg/s (~11 s, hardware.md) + margin."
    )
    approaching_timeout_s: float = Field(
        25.0, gt=0, description="~1.5 m at >= 0.08 m/s (~19 s, hardware.md) + margin."
    )
    forward_timeout_s: float = Field(
        15.0, gt=0, description="<= 0.7 m at >= 0.08 m/s (~9 s) + margin."
    )
    grasping_timeout_s: float = Field(
        10.0, gt=0, description="still on the ground this long after grasping: grasp failed."
    )

    @property
    def tilt_threshold_rad(self) -> float:
        """The selection params' tilt threshold (read by the runtime for the estimator)."""
        return self.selection.tilt_threshold_rad


_GROUND = (Action.ALIGNING, Action.APPROACHING, Action.FORWARD_APPROACHING)


class FsmPlanner:
    name = "fsm"

    def __init__(self, params: FsmParams | None = None) -> None:
        self.params = params if params is not None else FsmParams()
        p = self.params
        self._timeouts = {
            Action.STABILIZING: p.stabilizing_timeout_s,
            Action.ALIGNING: p.aligning_timeout_s,
            Action.APPROACHING: p.approaching_timeout_s,
            Action.FORWARD_APPROACHING: p.forward_timeout_s,
            Action.GRASPING: p.grasping_timeout_s,
        }
        self.reset()

    def reset(self) -> None:
        self.phase = Action.IDLE
        self._entered_t = 0.0
        self._landed = Dwell(self.params.landed_dwell_s)
        self._retry_landed: bool | None = None

    def _enter(self, phase: Action, t: float, state: MissionState) -> None:
        self.phase = phase
        self._entered_t = t
        if phase == Action.RETRY:
            self._retry_landed = state.landed

    def decide(self, state: MissionState, t: float) -> Decision:
        sel = self.params.selection
        s_a, s_d = s_a_s_d(state, sel)
        event = self._step(state, t, s_a, s_d)
        record: dict[str, Any] = {
            "planner": "fsm",
            "t": t,
            "action": self.phase.value,
            "phase": self.phase.value,
            "phase_entered_t": self._entered_t,
            "time_in_phase_s": t - self._entered_t,
            "event": event,
            "s_a": s_a,
            "s_d": s_d,
        }
        return Decision(self.phase, record)

    def _step(self, state: MissionState, t: float, s_a: float, s_d: float) -> str | None:
        p = self.params
        if not state.mission_started:
            if self.phase != Action.IDLE:
                self._enter(Action.IDLE, t, state)
                return "mission stopped"
            return None
        # Advanced on every started tick, whatever the phase, so stabilizing sees how long
        # `landed` has held, not how long it has held since stabilizing began.
        landed_long_enough = self._landed.update(t, state.landed)
        phase = self.phase
        if phase == Action.IDLE:
            self._enter(Action.STABILIZING, t, state)
            return "mission started"
        if phase == Action.RETRY:
            if state.landed != self._retry_landed:
                self._enter(Action.STABILIZING, t, state)
                return "restart (landed changed)"
            return None
        retrieving = phase == Action.GRASPING and not state.landed
        if state.unstable and not retrieving:
            self._enter(Action.RETRY, t, state)
            return "unstable"
        if retrieving:
            return None  # holding the target while the drone reels in: no timeout
        if t - self._entered_t > self._timeouts[phase]:
            self._enter(Action.RETRY, t, state)
            return f"{phase.value} timeout"
        if phase in _GROUND:
            if not state.landed:
                self._enter(Action.STABILIZING, t, state)
                return "lost ground contact"
            if state.over_target:
                self._enter(Action.GRASPING, t, state)
                return "over target"
        if phase == Action.STABILIZING:
            if landed_long_enough:
                self._enter(Action.ALIGNING, t, state)
                return "landed"
        elif phase == Action.ALIGNING:
            if s_a >= p.aligned_s_a:
                self._enter(Action.APPROACHING, t, state)
                return "aligned"
        elif phase == Action.APPROACHING:
            if s_a <= p.realign_s_a:
                self._enter(Action.ALIGNING, t, state)
                return "heading error grew"
            if is_near(s_d, state.distance_m, p.selection, p.near_s_d):
                self._enter(Action.FORWARD_APPROACHING, t, state)
                return "near T_d"
        return None
