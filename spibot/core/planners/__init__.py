"""Action-selection planners behind one interface: the paper's rule and two baselines.

`make_planner(name, params=None)`. `params` may be the planner's own model (SelectionParams,
FsmParams, BtParams), or a SelectionParams for any planner (the baselines then use its C_a,
C_d, T_d, D), or None for the defaults.

Adding a planner: a module with a class implementing `Planner` (base.py), a factory below and
one line in `_FACTORIES`. `PLANNER_NAMES` (used by the CLI and the campaigns) follows.
"""

from __future__ import annotations

from collections.abc import Callable

from pydantic import BaseModel

from spibot.core.planners.base import Decision, Planner
from spibot.core.selection import SelectionParams

__all__ = ["PLANNER_NAMES", "Decision", "Planner", "make_planner"]


def _check(name: str, params: BaseModel | None, *accepted: type) -> None:
    if params is not None and not isinstance(params, accepted):
        wanted = " or ".join(kind.__name__ for kind in accepted)
        raise TypeError(f"{name} planner takes {wanted}, not {type(params).__name__}")


def _affordance(params: BaseModel | None) -> Planner:
    from spibot.core.planners.affordance import AffordancePlanner

    _check("affordance", params, SelectionParams)
    return AffordancePlanner(params)  # type: ignore[arg-type]


def _fsm(params: BaseModel | None) -> Planner:
    # Imported here: each planner's dependencies load only when it is used (bt: py_trees).
    from spibot.core.planners.fsm import FsmParams, FsmPlanner

    if isinstance(params, SelectionParams):
        params = FsmParams(selection=params)
    _check("fsm", params, FsmParams, SelectionParams)
    return FsmPlanner(params)  # type: ignore[arg-type]


def _bt(params: BaseModel | None) -> Planner:
    from spibot.core.planners.bt import BtParams, BtPlanner

    if isinstance(params, SelectionParams):
        params = BtParams(selection=params)
    _check("bt", params, BtParams, SelectionParams)
    return BtPlanner(params)  # type: ignore[arg-type]


_FACTORIES: dict[str, Callable[[BaseModel | None], Planner]] = {
    "affordance": _affordance,
    "fsm": _fsm,
    "bt": _bt,
}

PLANNER_NAMES: tuple[str, ...] = tuple(_FACTORIES)


def make_planner(name: str, params: BaseModel | None = None) -> Planner:
    """The planner called `name`, configured with `params` (None: its defaults)."""
    factory = _FACTORIES.get(name)
    if factory is None:
        raise ValueError(f"unknown planner {name!r}; choose one of {', '.join(PLANNER_NAMES)}")
    return factory(params)
