"""The paper's action selection rule: a_t = argmax_i g_i * alpha_i(S_t), with its full breakdown.

State variables (paper, Sec. III-B): s_m mission started, s_l landed,
s_a = 1 - tanh(C_a * theta * d / D), s_d = 1 - tanh(C_d * |d - T_d|), s_o over target,
s_u unstable. Affordance alpha_i = sum_k w_k s_k with the paper's TABLE I; priority g_i alpha_i.

The paper gives no values for g, C_a, C_d, T_d, D or the tilt threshold; the defaults below were
derived from the written precedence specification in `spibot.core.precedence` (max-margin LP
for g, a scan for C_a, C_d, T_d) and are re-checked by tests. See docs/selection.md.

The hot path (`Selector.select`) uses plain floats and `math.tanh` only: no numpy per call.
"""

from __future__ import annotations

import math
from typing import Any

from pydantic import Field, field_validator

from spibot.config import ParamsModel
from spibot.core.actions import SELECTABLE_ACTIONS, Action
from spibot.core.mission_state import MissionState

# Keys of the state variables, in the column order of TABLE I.
STATE_KEYS: tuple[str, ...] = ("m", "l", "a", "d", "o", "u")

# TABLE I of the paper, exactly: weights w_k per action, columns (m, l, a, d, o, u).
WEIGHT_TABLE: dict[Action, tuple[int, int, int, int, int, int]] = {
    Action.STABILIZING: (1, 0, 0, 0, 0, 0),
    Action.ALIGNING: (1, 1, 0, 0, 0, 0),
    Action.APPROACHING: (1, 1, 1, 0, 0, 0),
    Action.FORWARD_APPROACHING: (1, 1, 1, 1, 0, 0),
    Action.GRASPING: (1, 1, 0, 0, 1, 0),
    Action.RETRY: (1, 0, 0, 0, 0, 1),
}

# Deterministic tie-break: among priorities within TIE_EPS of the best, the action that commits
# the least wins: abort (retry) < hang still (stabilizing) < turn in place (aligning) <
# closed-loop walk (approaching) < open-loop walk (forward_approaching) < close the legs
# (grasping, which ends the attempt). Exact ties only occur on measure-zero boundaries.
TIE_BREAK_ORDER: tuple[Action, ...] = (
    Action.RETRY,
    Action.STABILIZING,
    Action.ALIGNING,
    Action.APPROACHING,
    Action.FORWARD_APPROACHING,
    Action.GRASPING,
)
TIE_EPS = 1e-12

# Defaults derived by `spibot.core.precedence.derive_defaults()` (see docs/parameters.md).
DEFAULT_C_A = 5.5
DEFAULT_C_D = 0.5
DEFAULT_T_D_M = 0.25
DEFAULT_D_M = 2.0
# Max-margin LP solution (margin 0.0265 on priorities of order 1), rounded to 4 decimals.
DEFAULT_G: dict[str, float] = {
    "stabilizing": 1.0,
    "aligning": 0.5811,
    "approaching": 0.4104,
    "forward_approaching": 0.3245,
    "grasping": 0.4415,
    "retry": 0.6755,
}
DEFAULT_LP_MARGIN = 0.0265
# 25 deg: above the deck tilt of a small vessel in SS2-4 (roll <= 10 deg + pitch <= 5 deg,
# reference/simulation.md) plus gait sway, far below the static tip-over angle of a
# 410 mm wide stance with a ~0.1 m high centre of mass (~60 deg, est.).
DEFAULT_TILT_THRESHOLD_RAD = math.radians(25.0)


MAX_WEIGHT = 1e6


class SelectionParams(ParamsModel):
    """Parameters of the affordance x goal-proximity rule (none of them given by the paper)."""

    C_a: float = Field(
        DEFAULT_C_A,
        gt=0,
        le=1000.0,  # bound: beyond it s_a is a step and the rule has no band left to act in
        description="Alignment gain in s_a = 1 - tanh(C_a theta d / D). Chosen so s_a = 0.5 "
        "(edge of 'badly aligned') is a lateral miss theta*d of 0.2 m, beyond which turning "
        "in place beats steering while walking (precedence scan; docs/selection.md).",
    )
    C_d: float = Field(
        DEFAULT_C_D,
        gt=0,
        le=1000.0,
        description="Distance gain in s_d = 1 - tanh(C_d |d - T_d|), 1/m. Max-margin scan with "
        "forward approach held down to the target and approach required from 0.9 m.",
    )
    T_d_m: float = Field(
        DEFAULT_T_D_M,
        ge=0.25,
        le=0.5,
        description="Desired forward-approach distance T_d, m (brief: 0.25-0.5 m; the scan "
        "keeps only 0.25 m feasible, see docs/selection.md).",
    )
    D_m: float = Field(
        DEFAULT_D_M,
        ge=1.0,
        le=2.0,
        description="Maximum distance D, m: the largest start distance the rule is specified "
        "for (robot set down ~1 m away, paper; grid and sweep run to 2 m).",
    )
    g: dict[str, float] = Field(
        default_factory=lambda: dict(DEFAULT_G),
        description="Goal-proximity weights g_i per action, from the max-margin LP over the "
        "precedence specification (spibot.core.precedence).",
    )
    tilt_threshold_rad: float = Field(
        DEFAULT_TILT_THRESHOLD_RAD,
        gt=0,
        lt=math.pi / 2,
        description="Tilt from gravity beyond which s_u = 1 (applied by the estimator). 25 deg: "
        "above SS2-4 deck tilt plus sway, below static tip-over (~60 deg, est.).",
    )
    hysteresis: float = Field(
        0.0,
        ge=0.0,
        le=1.0,
        description="Optional bonus added to the previous action's priority (0 = the paper's "
        "rule). Keeps the specification only while below the LP margin.",
    )

    @field_validator("g")
    @classmethod
    def _all_six_positive(cls, value: dict[str, float]) -> dict[str, float]:
        names = [a.value for a in SELECTABLE_ACTIONS]
        missing = [n for n in names if n not in value]
        extra = [k for k in value if k not in names]
        if missing or extra:
            raise ValueError(
                f"g needs exactly the actions {', '.join(names)}"
                + (f"; missing: {', '.join(missing)}" if missing else "")
                + (f"; unknown: {', '.join(extra)}" if extra else "")
            )
        # The rule is scale-invariant in g; the upper bound keeps every priority g*alpha finite.
        bad = [k for k, v in value.items() if not (0 < v <= MAX_WEIGHT)]
        if bad:
            raise ValueError(f"g weights must be in (0, {MAX_WEIGHT:g}]; bad: {', '.join(bad)}")
        return {n: float(value[n]) for n in names}

    def report(self) -> dict[str, Any]:
        """The params block of every decision record (JSON-serialisable)."""
        return {
            "C_a": self.C_a,
            "C_d": self.C_d,
            "T_d_m": self.T_d_m,
            "D_m": self.D_m,
            "g": dict(self.g),
            "tilt_threshold_rad": self.tilt_threshold_rad,
            "hysteresis": self.hysteresis,
        }


def state_variables(state: MissionState, params: SelectionParams) -> dict[str, float]:
    """The six state variables of the paper for `state` (keys m, l, a, d, o, u)."""
    theta = abs(state.heading_error_rad)
    d = state.distance_m
    return {
        "m": 1.0 if state.mission_started else 0.0,
        "l": 1.0 if state.landed else 0.0,
        "a": 1.0 - math.tanh(params.C_a * theta * d / params.D_m),
        "d": 1.0 - math.tanh(params.C_d * abs(d - params.T_d_m)),
        "o": 1.0 if state.over_target else 0.0,
        "u": 1.0 if state.unstable else 0.0,
    }


_NAMES = tuple(a.value for a in SELECTABLE_ACTIONS)
# Index of each action of TIE_BREAK_ORDER within SELECTABLE_ACTIONS.
_TIE_INDEX = tuple(SELECTABLE_ACTIONS.index(a) for a in TIE_BREAK_ORDER)


class Selector:
    """The rule with its constants unpacked once, so one decision costs a few microseconds."""

    def __init__(self, params: SelectionParams | None = None) -> None:
        self.params = params if params is not None else SelectionParams()
        p = self.params
        self._k_a = p.C_a / p.D_m
        self._c_d = p.C_d
        self._t_d = p.T_d_m
        self._g = tuple(p.g[n] for n in _NAMES)
        self._eps = p.hysteresis
        self._report = p.report()

    def select(
        self, state: MissionState, previous: Action | None = None
    ) -> tuple[Action, dict[str, Any]]:
        """One decision: the chosen action and its full, JSON-serialisable breakdown.

        `previous` matters only when hysteresis > 0 (its priority gets the bonus).
        """
        theta = abs(state.heading_error_rad)
        d = state.distance_m
        if not (0.0 <= d < math.inf and theta < math.inf):
            raise ValueError(f"distance_m must be finite and >= 0, heading finite; got {state}")
        m = 1.0 if state.mission_started else 0.0
        lnd = 1.0 if state.landed else 0.0
        o = 1.0 if state.over_target else 0.0
        u = 1.0 if state.unstable else 0.0
        s_a = 1.0 - math.tanh(self._k_a * theta * d)
        s_d = 1.0 - math.tanh(self._c_d * abs(d - self._t_d))
        # TABLE I rows, in SELECTABLE_ACTIONS order.
        ml = m + lnd
        aff = (m, ml, ml + s_a, ml + s_a + s_d, ml + o, m + u)
        g = self._g
        pri: tuple[float, ...] = (
            g[0] * aff[0],
            g[1] * aff[1],
            g[2] * aff[2],
            g[3] * aff[3],
            g[4] * aff[4],
        )
        pri = (*pri, g[5] * aff[5])
        record: dict[str, Any] = {
            "state_vars": {"m": m, "l": lnd, "a": s_a, "d": s_d, "o": o, "u": u},
            "affordances": dict(zip(_NAMES, aff, strict=True)),
            "g": dict(zip(_NAMES, g, strict=True)),
            "priorities": dict(zip(_NAMES, pri, strict=True)),
            # A fresh copy per record (costs ~0.3 us): a log consumer may mutate it safely.
            "params": {**self._report, "g": dict(self._report["g"])},
        }
        if m == 0.0:
            record["action"] = Action.IDLE.value
            return Action.IDLE, record
        eff = pri
        if self._eps > 0.0 and previous is not None and previous in WEIGHT_TABLE:
            k = SELECTABLE_ACTIONS.index(previous)
            eff = tuple(v + self._eps if i == k else v for i, v in enumerate(pri))
            record["hysteresis_bonus_for"] = previous.value
        best_i = _TIE_INDEX[0]
        best = eff[best_i]
        for i in _TIE_INDEX[1:]:
            if eff[i] > best + TIE_EPS:
                best_i, best = i, eff[i]
        action = SELECTABLE_ACTIONS[best_i]
        record["action"] = action.value
        return action, record
