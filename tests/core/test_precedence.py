"""The precedence specification: the LP behind the defaults, the dense-grid checker, and the
scan that chose C_a, C_d, T_d."""

import math

import numpy as np
import pytest

from spibot.core.actions import SELECTABLE_ACTIONS
from spibot.core.mission_state import MissionState
from spibot.core.precedence import (
    SPEC,
    Shape,
    check_precedence,
    chosen_actions,
    derive_defaults,
    grid_priorities,
    interpretation,
    make_grid,
    required_actions,
    solve_max_margin,
)
from spibot.core.selection import DEFAULT_G, DEFAULT_LP_MARGIN, SelectionParams, Selector

P = SelectionParams()


def test_lp_on_default_shape_reproduces_committed_g_and_margin():
    res = solve_max_margin(Shape.of(P), n_theta=73, n_d=81)
    assert res.success
    assert res.margin > 0
    assert res.margin == pytest.approx(DEFAULT_LP_MARGIN, abs=5e-4)
    for name, value in DEFAULT_G.items():
        assert res.g[name] == pytest.approx(value, abs=1e-3)
    # the reference's finding: g_stabilizing is the largest weight, g is not monotone
    assert max(res.g, key=res.g.get) == "stabilizing"


def test_defaults_pass_the_dense_grid_check_with_positive_margin():
    result = check_precedence(P)
    assert result.ok, result.violations[:5]
    assert result.n_violations == 0
    assert result.margin > 0.02
    assert all(m > 0.02 for m in result.clause_margins.values())


def test_vectorised_grid_matches_the_scalar_rule():
    grid = make_grid(Shape.of(P), n_theta=19, n_d=21)
    pri = grid_priorities(grid, P)
    chosen = chosen_actions(pri)
    sel = Selector(P)
    rng = np.random.default_rng(0)
    for i in rng.choice(len(grid), 400, replace=False):
        state = MissionState(
            True,
            bool(grid.landed[i]),
            float(grid.theta[i]),
            float(grid.d[i]),
            bool(grid.over[i]),
            bool(grid.unstable[i]),
        )
        action, rec = sel.select(state)
        assert action == SELECTABLE_ACTIONS[chosen[i]]
        expect = [rec["priorities"][a.value] for a in SELECTABLE_ACTIONS]
        assert np.allclose(pri[i], expect)


def test_checker_reports_violations_of_a_bad_config():
    bad = SelectionParams(g=dict.fromkeys(DEFAULT_G, 1.0))
    result = check_precedence(bad, n_theta=91, n_d=101)
    assert not result.ok
    assert result.n_violations > 0
    v = result.violations[0]
    assert v.required != v.chosen
    assert result.margin <= 0


def test_hysteresis_is_checked_against_the_margin():
    assert check_precedence(SelectionParams(hysteresis=0.02), n_theta=91, n_d=101).ok
    assert not check_precedence(SelectionParams(hysteresis=0.03), n_theta=91, n_d=101).ok


def test_specification_regions_are_nonempty_and_disjoint_by_construction():
    grid = make_grid(Shape.of(P), n_theta=37, n_d=41)
    req = required_actions(grid, Shape.of(P))
    for i in range(6):
        assert (req == i).any(), SELECTABLE_ACTIONS[i]
    assert (req == -1).any()  # the don't-care bands exist


def test_physical_meaning_of_the_thresholds():
    phys = interpretation(P)
    assert phys["badly_aligned_lateral_miss_min_m"] <= SPEC.badly_aligned_miss_m
    assert phys["aligned_lateral_miss_max_m"] < phys["badly_aligned_lateral_miss_min_m"]
    assert phys["far_from_m"] <= 1.0  # a robot set down ~1 m away is 'far'


def test_scan_properties_smaller_c_a_and_larger_t_d_lose_margin():
    base = solve_max_margin(Shape.of(P), n_theta=25, n_d=41).margin
    # below the committed C_a the 0.2 m badly-aligned clause bites inside 0.5 < s_a
    assert solve_max_margin(Shape(4.3, P.C_d, P.T_d_m, P.D_m), n_theta=25).margin < base - 0.005
    # T_d = 0.5 with the forward approach held to the target and approach from 0.9 m: no g
    assert solve_max_margin(Shape(P.C_a, P.C_d, 0.5, P.D_m), n_theta=25).margin <= 1e-9


def test_derivation_reproduces_the_committed_shape():
    out = derive_defaults()
    shape = out["shape"]
    assert (shape.C_a, shape.C_d, shape.T_d_m, shape.D_m) == (P.C_a, P.C_d, P.T_d_m, P.D_m)
    assert out["lp"].margin == pytest.approx(DEFAULT_LP_MARGIN, abs=5e-4)
    assert math.isclose(max(r.margin for r in out["stage2"]), out["lp"].margin, abs_tol=2e-3)
