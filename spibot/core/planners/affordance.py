"""The paper's planner: argmax of goal-proximity weight x affordance, every tick, no memory
(except the previous action when the optional hysteresis is switched on)."""

from __future__ import annotations

from spibot.core.actions import Action
from spibot.core.mission_state import MissionState
from spibot.core.planners.base import Decision
from spibot.core.selection import SelectionParams, Selector


class AffordancePlanner:
    name = "affordance"

    def __init__(self, params: SelectionParams | None = None) -> None:
        self.params = params if params is not None else SelectionParams()
        self._selector = Selector(self.params)
        self._previous: Action | None = None

    def reset(self) -> None:
        self._previous = None

    def decide(self, state: MissionState, t: float) -> Decision:
        action, record = self._selector.select(state, self._previous)
        record["planner"] = "affordance"
        record["t"] = t
        self._previous = action
        return Decision(action, record)
