"""The paper's selection rule: weight table, formulas, breakdown, tie-break, hysteresis,
params validation, and property tests of the precedence specification."""

import json
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from spibot.config import ConfigError, load_model
from spibot.core.actions import SELECTABLE_ACTIONS, Action
from spibot.core.mission_state import MissionState
from spibot.core.precedence import SPEC
from spibot.core.selection import (
    DEFAULT_G,
    STATE_KEYS,
    TIE_BREAK_ORDER,
    WEIGHT_TABLE,
    SelectionParams,
    Selector,
    state_variables,
)

P = SelectionParams()
SEL = Selector(P)


def ms(started=True, landed=True, theta=0.0, d=1.0, over=False, unstable=False):
    return MissionState(started, landed, theta, d, over, unstable)


# --- TABLE I, entry by entry -------------------------------------------------------------

PAPER_TABLE = {
    "stabilizing": {"m": 1, "l": 0, "a": 0, "d": 0, "o": 0, "u": 0},
    "aligning": {"m": 1, "l": 1, "a": 0, "d": 0, "o": 0, "u": 0},
    "approaching": {"m": 1, "l": 1, "a": 1, "d": 0, "o": 0, "u": 0},
    "forward_approaching": {"m": 1, "l": 1, "a": 1, "d": 1, "o": 0, "u": 0},
    "grasping": {"m": 1, "l": 1, "a": 0, "d": 0, "o": 1, "u": 0},
    "retry": {"m": 1, "l": 0, "a": 0, "d": 0, "o": 0, "u": 1},
}


@pytest.mark.parametrize("action", list(PAPER_TABLE))
@pytest.mark.parametrize("key", STATE_KEYS)
def test_weight_table_entry(action, key):
    assert WEIGHT_TABLE[Action(action)][STATE_KEYS.index(key)] == PAPER_TABLE[action][key]


def test_weight_table_has_exactly_the_six_actions():
    assert set(WEIGHT_TABLE) == set(SELECTABLE_ACTIONS)
    assert STATE_KEYS == ("m", "l", "a", "d", "o", "u")


# --- formulas and breakdown ----------------------------------------------------------------


def test_state_variables_follow_the_paper_formulas():
    s = ms(theta=-0.3, d=1.2)
    sv = state_variables(s, P)
    assert sv["a"] == pytest.approx(1 - math.tanh(P.C_a * 0.3 * 1.2 / P.D_m))
    assert sv["d"] == pytest.approx(1 - math.tanh(P.C_d * abs(1.2 - P.T_d_m)))
    _, rec = SEL.select(s)
    assert rec["state_vars"] == pytest.approx(sv)


@settings(max_examples=200, deadline=None)
@given(
    st.booleans(),
    st.booleans(),
    st.floats(-math.pi, math.pi),
    st.floats(0.0, 3.0),
    st.booleans(),
    st.booleans(),
)
def test_breakdown_is_the_weighted_sum_and_argmax(m, landed, theta, d, over, unstable):
    state = MissionState(m, landed, theta, d, over, unstable)
    action, rec = SEL.select(state)
    sv = rec["state_vars"]
    for a in SELECTABLE_ACTIONS:
        alpha = sum(w * sv[k] for w, k in zip(WEIGHT_TABLE[a], STATE_KEYS, strict=True))
        assert rec["affordances"][a.value] == pytest.approx(alpha)
        assert rec["priorities"][a.value] == pytest.approx(P.g[a.value] * alpha)
    if not m:
        assert action == Action.IDLE
    else:
        best = max(rec["priorities"].values())
        assert rec["priorities"][action.value] == pytest.approx(best)
    assert rec["action"] == action.value
    json.dumps(rec)


def test_idle_before_mission_still_gives_breakdown():
    action, rec = SEL.select(ms(started=False, unstable=True))
    assert action == Action.IDLE
    assert set(rec) >= {"state_vars", "affordances", "g", "priorities", "params", "action"}
    assert rec["state_vars"]["m"] == 0.0
    assert set(rec["params"]) == {
        "C_a",
        "C_d",
        "T_d_m",
        "D_m",
        "g",
        "tilt_threshold_rad",
        "hysteresis",
    }


def test_records_do_not_share_mutable_params():
    _, r1 = SEL.select(ms())
    r1["params"]["g"]["retry"] = 99.0
    _, r2 = SEL.select(ms())
    assert r2["params"]["g"]["retry"] == DEFAULT_G["retry"]


def test_non_finite_inputs_are_rejected():
    with pytest.raises(ValueError):
        SEL.select(ms(d=math.nan))
    with pytest.raises(ValueError):
        SEL.select(ms(theta=math.inf))
    with pytest.raises(ValueError):
        SEL.select(ms(d=-0.1))


# --- tie-break -----------------------------------------------------------------------------


def _params_with(**g):
    base = dict.fromkeys((a.value for a in SELECTABLE_ACTIONS), 0.1)
    base.update(g)
    return SelectionParams(g=base)


def test_tie_break_order_is_least_committal_first():
    assert TIE_BREAK_ORDER[0] == Action.RETRY and TIE_BREAK_ORDER[-1] == Action.GRASPING
    assert set(TIE_BREAK_ORDER) == set(SELECTABLE_ACTIONS)


def test_exact_tie_retry_vs_stabilizing_goes_to_retry():
    sel = Selector(_params_with(stabilizing=1.0, retry=1.0))
    # airborne, stable: stabilizing = g*1, retry = g*(1+0): an exact tie
    action, rec = sel.select(ms(landed=False))
    assert rec["priorities"]["retry"] == rec["priorities"]["stabilizing"]
    assert action == Action.RETRY


def test_tie_within_1e12_aligning_vs_grasping_goes_to_aligning():
    sel = Selector(_params_with(aligning=1.0, grasping=1.0 + 1e-13))
    action, rec = sel.select(ms(theta=3.0, d=2.0))  # s_a ~ 0, not over: both alpha = 2
    assert abs(rec["priorities"]["grasping"] - rec["priorities"]["aligning"]) < 1e-12
    assert action == Action.ALIGNING
    sel = Selector(_params_with(aligning=1.0, grasping=1.0 + 1e-9))
    assert sel.select(ms(theta=3.0, d=2.0))[0] == Action.GRASPING


# --- hysteresis option ------------------------------------------------------------------------


def test_hysteresis_is_off_by_default_and_favours_previous_when_on():
    # theta where aligning barely wins at 1 m (just past the switch point)
    state = ms(theta=math.radians(1.6 * 12.8 / 5.5), d=1.0)
    assert SEL.select(state, previous=Action.APPROACHING)[0] == Action.ALIGNING
    assert "hysteresis_bonus_for" not in SEL.select(state, previous=Action.APPROACHING)[1]
    sel = Selector(SelectionParams(hysteresis=0.02))
    action, rec = sel.select(state, previous=Action.APPROACHING)
    assert action == Action.APPROACHING
    assert rec["hysteresis_bonus_for"] == "approaching"
    assert sel.select(state, previous=None)[0] == Action.ALIGNING


# --- params validation ---------------------------------------------------------------------


@pytest.mark.parametrize(
    "text, field",
    [
        ("T_d_m: 3\n", "T_d_m"),
        ("T_d_m: 0.2\n", "T_d_m"),
        ("D_m: 0.5\n", "D_m"),
        ("C_a: -1\n", "C_a"),
        ("tilt_threshold_rad: 2.0\n", "tilt_threshold_rad"),
        ("g: {stabilizing: 1.0}\n", "g"),
        (
            "g: {stabilizing: 1, aligning: 1, approaching: 1, forward_approaching: 1, "
            "grasping: 1, retry: -1}\n",
            "g",
        ),
        ("hysteresis: -0.1\n", "hysteresis"),
        ("C_aa: 1\n", "C_aa"),
    ],
)
def test_bad_config_names_the_field(tmp_path, text, field):
    path = tmp_path / "sel.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=field):
        load_model(SelectionParams, path)


def test_config_loads_overrides(tmp_path):
    path = tmp_path / "sel.yaml"
    path.write_text("T_d_m: 0.3\nhysteresis: 0.01\n")
    p = load_model(SelectionParams, path)
    assert p.T_d_m == 0.3 and p.hysteresis == 0.01 and p.g == DEFAULT_G


def test_missing_g_entry_message_lists_it():
    with pytest.raises(ValueError, match="missing: retry"):
        SelectionParams(g={k: v for k, v in DEFAULT_G.items() if k != "retry"})


# --- the precedence specification, property-based, on the default planner -------------------

K_A = P.C_a / P.D_m
ALIGNED_MISS = math.atanh(1 - SPEC.aligned_s_a) / K_A  # theta*d at s_a = 0.9
BAD_MISS = min(math.atanh(1 - SPEC.badly_aligned_s_a) / K_A, SPEC.badly_aligned_miss_m)
NEAR_OFF = math.atanh(1 - SPEC.near_s_d) / P.C_d
angles = st.floats(-math.pi, math.pi)
dists = st.floats(0.0, 2.0)


@settings(max_examples=300, deadline=None)
@given(st.booleans(), st.booleans(), angles, dists)
def test_unstable_gives_retry(landed, over, theta, d):
    assert SEL.select(ms(landed=landed, theta=theta, d=d, over=over, unstable=True))[0] == (
        Action.RETRY
    )


@settings(max_examples=300, deadline=None)
@given(st.booleans(), angles, dists)
def test_not_landed_gives_stabilizing(over, theta, d):
    assert SEL.select(ms(landed=False, theta=theta, d=d, over=over))[0] == Action.STABILIZING


@settings(max_examples=300, deadline=None)
@given(angles, st.floats(0.0, 5.0))
def test_landed_over_target_gives_grasping_whatever_heading_and_distance(theta, d):
    assert SEL.select(ms(theta=theta, d=d, over=True))[0] == Action.GRASPING


@settings(max_examples=300, deadline=None)
@given(st.floats(0.001, 2.0), st.floats(0.0, 1.0), st.booleans())
def test_badly_aligned_gives_aligning(d, frac, sign):
    # lateral miss theta*d from the badly-aligned edge up to theta = pi
    lo, hi = BAD_MISS / d, math.pi
    if lo > hi:
        return
    theta = lo + frac * (hi - lo)
    theta = -theta if sign else theta
    assert SEL.select(ms(theta=theta, d=d))[0] == Action.ALIGNING


@settings(max_examples=300, deadline=None)
@given(st.floats(0.0, 1.0), st.floats(0.0, 1.0))
def test_aligned_and_near_gives_forward_approaching(frac_d, frac_miss):
    d = frac_d * (P.T_d_m + NEAR_OFF)  # d <= T_d, or s_d >= 0.9 above T_d
    theta = 0.0 if d == 0 else min(math.pi, frac_miss * ALIGNED_MISS / d)
    assert SEL.select(ms(theta=theta, d=d))[0] == Action.FORWARD_APPROACHING


@settings(max_examples=300, deadline=None)
@given(st.floats(SPEC.start_far_m, 2.0), st.floats(0.0, 1.0))
def test_aligned_and_far_gives_approaching(d, frac_miss):
    theta = frac_miss * ALIGNED_MISS / d
    assert SEL.select(ms(theta=theta, d=d))[0] == Action.APPROACHING


def test_spec_thresholds_in_physical_units():
    # badly aligned edge = a lateral miss that steering while walking no longer takes out
    assert BAD_MISS <= 0.2 + 1e-9
    # the robot set down ~1 m away starts far; the forward approach holds down to d = 0
    assert SEL.select(ms(d=1.0))[0] == Action.APPROACHING
    assert SEL.select(ms(d=0.0))[0] == Action.FORWARD_APPROACHING
