"""The spec's conditions (aligned, badly aligned, near T_d) in s-space, shared by fsm and bt so
the baselines test exactly what the precedence specification names."""

from __future__ import annotations

import math

from spibot.core.mission_state import MissionState
from spibot.core.precedence import SPEC
from spibot.core.selection import SelectionParams


def s_a_s_d(state: MissionState, params: SelectionParams) -> tuple[float, float]:
    """s_a and s_d of the paper for this state (plain floats, as in Selector)."""
    theta = abs(state.heading_error_rad)
    d = state.distance_m
    s_a = 1.0 - math.tanh(params.C_a * theta * d / params.D_m)
    s_d = 1.0 - math.tanh(params.C_d * abs(d - params.T_d_m))
    return s_a, s_d


def is_near(s_d: float, d: float, params: SelectionParams, near_s_d: float) -> bool:
    """Near T_d as in the spec: s_d above the threshold (short of the start distance), or
    closer than T_d (the forward approach holds down to the target)."""
    return (s_d >= near_s_d and d < SPEC.start_far_m) or d <= params.T_d_m
