"""Baseline: a reactive behaviour tree (py_trees 2.x) ticked once per decision.

Root Selector (no memory) of guarded Sequences, in priority order:
mission not started -> idle; unstable -> retry; not landed -> stabilizing;
over target -> grasping; badly aligned -> aligning; near T_d -> forward_approaching;
else approaching. A guard reads a small context holding the latest state and s_a, s_d.
Unlike the FSM it has no phases: like the affordance rule it re-decides from scratch every
tick, but with crisp thresholds (one switch point each, at the middle of the spec's
don't-care bands) instead of weighted sums.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import py_trees
from pydantic import Field

from spibot.config import ParamsModel
from spibot.core.actions import Action
from spibot.core.mission_state import MissionState
from spibot.core.planners.base import Decision
from spibot.core.planners.conditions import is_near, s_a_s_d
from spibot.core.precedence import SPEC
from spibot.core.selection import SelectionParams

Status = py_trees.common.Status


class BtParams(ParamsModel):
    selection: SelectionParams = Field(
        default_factory=SelectionParams, description="C_a, C_d, T_d, D used for s_a, s_d."
    )
    badly_aligned_below_s_a: float = Field(
        (SPEC.aligned_s_a + SPEC.badly_aligned_s_a) / 2,
        gt=0,
        lt=1,
        description="aligning when s_a is below this: middle of the spec's 0.5-0.9 band.",
    )
    near_s_d: float = Field(
        (SPEC.near_s_d + SPEC.far_s_d) / 2,
        gt=0,
        lt=1,
        description="forward approach when s_d is at least this (or d <= T_d): middle of the "
        "spec's 0.5-0.9 band.",
    )

    @property
    def tilt_threshold_rad(self) -> float:
        """The selection params' tilt threshold (read by the runtime for the estimator)."""
        return self.selection.tilt_threshold_rad


class _Context:
    __slots__ = ("state", "s_a", "s_d", "action")

    def __init__(self) -> None:
        # Overwritten by decide() before the tree is ticked; a neutral 'no mission' state
        # instead of None keeps the guards' type simple.
        self.state = MissionState(False, False, 0.0, 0.0, False, False)
        self.s_a = 0.0
        self.s_d = 0.0
        self.action = Action.IDLE


class _Guard(py_trees.behaviour.Behaviour):
    def __init__(self, name: str, ctx: _Context, test: Callable[[_Context], bool]) -> None:
        super().__init__(name)
        self._ctx = ctx
        self._test = test

    def update(self) -> Status:
        return Status.SUCCESS if self._test(self._ctx) else Status.FAILURE


class _Act(py_trees.behaviour.Behaviour):
    def __init__(self, action: Action, ctx: _Context) -> None:
        super().__init__(action.value)
        self._ctx = ctx
        self._action = action

    def update(self) -> Status:
        self._ctx.action = self._action
        return Status.RUNNING


def build_tree(ctx: _Context, params: BtParams) -> py_trees.behaviour.Behaviour:
    sel = params.selection

    def near(c: _Context) -> bool:
        return is_near(c.s_d, c.state.distance_m, sel, params.near_s_d)

    branches: list[tuple[str, Callable[[_Context], bool], Action]] = [
        ("mission not started?", lambda c: not c.state.mission_started, Action.IDLE),
        ("unstable?", lambda c: c.state.unstable, Action.RETRY),
        ("not landed?", lambda c: not c.state.landed, Action.STABILIZING),
        ("over target?", lambda c: c.state.over_target, Action.GRASPING),
        (
            "badly aligned?",
            lambda c: c.s_a < params.badly_aligned_below_s_a,
            Action.ALIGNING,
        ),
        ("near T_d?", near, Action.FORWARD_APPROACHING),
    ]
    children: list[py_trees.behaviour.Behaviour] = [
        py_trees.composites.Sequence(
            f"{action.value} branch",
            memory=False,
            children=[_Guard(q, ctx, test), _Act(action, ctx)],
        )
        for q, test, action in branches
    ]
    children.append(_Act(Action.APPROACHING, ctx))
    return py_trees.composites.Selector("select action", memory=False, children=children)


class BtPlanner:
    name = "bt"

    def __init__(self, params: BtParams | None = None) -> None:
        self.params = params if params is not None else BtParams()
        self._ctx = _Context()
        self.root = build_tree(self._ctx, self.params)

    def reset(self) -> None:
        self.root.stop(Status.INVALID)
        self._ctx.action = Action.IDLE

    def decide(self, state: MissionState, t: float) -> Decision:
        ctx = self._ctx
        ctx.state = state
        ctx.s_a, ctx.s_d = s_a_s_d(state, self.params.selection)
        self.root.tick_once()
        tip = self.root.tip()
        record: dict[str, Any] = {
            "planner": "bt",
            "t": t,
            "action": ctx.action.value,
            "tip": tip.name if tip is not None else None,
            "root_status": self.root.status.value,
            "s_a": ctx.s_a,
            "s_d": ctx.s_d,
        }
        return Decision(ctx.action, record)
