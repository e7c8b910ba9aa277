"""The robot's actions, as named by the paper (plus `idle` before the mission starts)."""

from enum import StrEnum


class Action(StrEnum):
    IDLE = "idle"
    STABILIZING = "stabilizing"
    ALIGNING = "aligning"
    APPROACHING = "approaching"
    FORWARD_APPROACHING = "forward_approaching"
    GRASPING = "grasping"
    RETRY = "retry"


# The six actions the selection rule chooses among, in the paper's TABLE I order.
SELECTABLE_ACTIONS: tuple[Action, ...] = (
    Action.STABILIZING,
    Action.ALIGNING,
    Action.APPROACHING,
    Action.FORWARD_APPROACHING,
    Action.GRASPING,
    Action.RETRY,
)
