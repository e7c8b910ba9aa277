"""Baseline policies for `spibot/Retrieve-v0`: the paper's selection rule on the observation."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from spibot.core.actions import SELECTABLE_ACTIONS
from spibot.core.mission_state import MissionState
from spibot.core.planners import make_planner


def state_from_observation(obs: np.ndarray) -> MissionState:
    """The MissionState the robot's planner would have read (RetrieveEnv's observation)."""
    return MissionState(
        mission_started=True,
        landed=bool(obs[4] > 0.5),
        heading_error_rad=float(obs[0]),
        distance_m=float(obs[1]),
        over_target=bool(obs[2] > 0.5),
        unstable=bool(obs[3] > 0.5),
    )


def planner_policy(planner: str = "affordance") -> Callable[[np.ndarray], int]:
    """A Discrete-action policy: `planner` (affordance | fsm | bt) deciding on each observation.

    The observation's last entry is the time on the ground, which the planners' clocks use.
    """
    chosen = make_planner(planner)
    chosen.reset()

    def policy(obs: np.ndarray) -> int:
        decision = chosen.decide(state_from_observation(obs), float(obs[7]))
        return SELECTABLE_ACTIONS.index(decision.action)

    return policy
