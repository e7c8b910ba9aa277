"""Action-selection planners behind one interface: the paper's rule and two baselines.

make_planner("affordance" | "fsm" | "bt", params=None). `params` may be the planner's own
model (SelectionParams, FsmParams, BtParams), or a SelectionParams for any planner (the
baselines then use its C_a, C_d, T_d, D), or None for the defaults.
"""

from __future__ import annotations

from pydantic import BaseModel

from spibot.core.planners.base import Decision, Planner
from spibot.core.selection import SelectionParams

PLANNER_NAMES = ("affordance", "fsm", "bt")

__all__ = ["PLANNER_NAMES", "Decision", "Planner", "make_planner"]


def make_planner(name: str, params: BaseModel | None = None) -> Planner:
    if name == "affordance":
        from spibot.core.planners.affordance import AffordancePlanner

        if params is not None and not isinstance(params, SelectionParams):
            raise TypeError(
                f"affordance planner takes SelectionParams, not {type(params).__name__}"
            )
        return AffordancePlanner(params)
    if name == "fsm":
        from spibot.core.planners.fsm import FsmParams, FsmPlanner

        if isinstance(params, SelectionParams):
            params = FsmParams(selection=params)
        if params is not None and not isinstance(params, FsmParams):
            raise TypeError(
                f"fsm planner takes FsmParams or SelectionParams, not {type(params).__name__}"
            )
        return FsmPlanner(params)
    if name == "bt":
        from spibot.core.planners.bt import BtParams, BtPlanner

        if isinstance(params, SelectionParams):
            params = BtParams(selection=params)
        if params is not None and not isinstance(params, BtParams):
            raise TypeError(
                f"bt planner takes BtParams or SelectionParams, not {type(params).__name__}"
            )
        return BtPlanner(params)
    raise ValueError(f"unknown planner {name!r}; choose one of {', '.join(PLANNER_NAMES)}")
