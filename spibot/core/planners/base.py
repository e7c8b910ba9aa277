"""The planner interface every action-selection strategy implements (affordance, fsm, bt)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

from spibot.core.actions import Action
from spibot.core.mission_state import MissionState


@dataclass(frozen=True)
class Decision:
    """One decision: the action and a JSON-serialisable record of why (logged every tick)."""

    action: Action
    record: dict[str, Any] = field(default_factory=dict)


@runtime_checkable
class Planner(Protocol):
    """reset() before a mission; decide() once per control tick with the clock `t` (s)."""

    name: str

    def reset(self) -> None: ...

    def decide(self, state: MissionState, t: float) -> Decision: ...
