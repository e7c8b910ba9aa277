"""`spibot tune`: CMA-ES over the selection parameters (spibot.experiments.tuning)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from spibot.cli import app
from spibot.core.precedence import check_precedence
from spibot.core.selection import SelectionParams
from spibot.experiments.campaign import load_suite
from spibot.experiments.mission.config import MissionConfig
from spibot.experiments.tuning import (
    INFEASIBLE,
    SEARCH_SPACE,
    campaign_score,
    params_from_unit,
    tune,
    unit_from_params,
)

FAKE = f"{__name__}:landscape_mission"
BEST_C_D = 1.0  # where the fake landscape's ground time is lowest


def landscape_mission(scenario, seed, planner, config, spec) -> dict:
    """A fake mission whose ground time depends on C_d (best at BEST_C_D) and a seeded noise."""
    rng = np.random.default_rng(seed)
    c_d = config.selection.C_d
    ground = 8.0 + abs(c_d - BEST_C_D) + 0.2 * rng.random()
    return {
        "scenario": spec.scenario,
        "seed": seed,
        "planner": planner,
        "success": bool(rng.random() < 0.95),
        "claimed_success": True,
        "attempts": 1,
        "retries": 0,
        "ground_time_s": ground,
        "mission_time_s": 60.0,
        "failure_reason": None,
        "action_switches": 3,
        "action_switches_per_s": 0.3,
        "ground_phase_s": ground,
        "sim_time_s": 70.0,
        "episode": {"target": {"x": 0.0, "y": 0.0, "yaw": 0.0}},
    }


def test_the_unit_cube_maps_to_the_shape_and_g_comes_from_the_lp():
    defaults = SelectionParams()
    again = params_from_unit(unit_from_params(defaults), defaults)
    for dim in SEARCH_SPACE:
        assert getattr(again, dim.name) == pytest.approx(getattr(defaults, dim.name))
    # the defaults' g were derived by this LP (on a finer grid): close, and within the spec
    for name, value in defaults.g.items():
        assert again.g[name] == pytest.approx(value, abs=0.05)
    assert check_precedence(again).ok


def test_success_comes_before_ground_time_in_the_score():
    fast_fail = [{"success": s, "ground_time_s": 5.0} for s in (True, False)]
    slow_ok = [{"success": True, "ground_time_s": 30.0}] * 2
    assert campaign_score(slow_ok)[0] < campaign_score(fast_fail)[0]


def test_the_search_improves_on_the_defaults_and_checks_every_candidate():
    suite = load_suite("smoke")
    result = tune(suite, n=4, budget=12, seed=1, mission_fn=FAKE, holdout_n=4)
    assert len(result.candidates) == 12
    for c in result.candidates:
        if c.feasible:
            assert c.score < INFEASIBLE and c.success_rate is not None
        else:  # broke the precedence spec: scored without running a mission
            assert c.score >= INFEASIBLE and c.success_rate is None and c.violations > 0
    default_gap = abs(SelectionParams().C_d - BEST_C_D)
    best_gap = abs(result.best.params["C_d"] - BEST_C_D)
    assert result.best.score <= result.defaults_train.score
    assert best_gap <= default_gap
    hold = result.holdout
    assert hold["paired_success"]["n_pairs"] == 4
    assert set(hold) >= {"tuned", "defaults", "paired_ground_time_diff_s", "tuned_beats_defaults"}


def test_the_command_writes_a_winner_that_config_accepts(tmp_path):
    out = tmp_path / "tune"
    result = CliRunner().invoke(
        app,
        [
            "tune",
            "--suite",
            "smoke",
            "--n",
            "2",
            "--budget",
            "3",
            "--out",
            str(out),
            "--mission-fn",
            FAKE,
        ],
    )
    assert result.exit_code == 0, result.output
    for name in ("tune.json", "winner.yaml", "summary.md", "tune.png"):
        assert (out / name).exists(), name
    config = MissionConfig.model_validate(yaml.safe_load((out / "winner.yaml").read_text()))
    saved = json.loads((out / "tune.json").read_text())
    assert config.selection.C_d == pytest.approx(saved["best"]["params"]["C_d"])
    assert "held-out seeds" in (out / "summary.md").read_text()


def test_bad_arguments_are_refused_with_the_option_named(tmp_path):
    result = CliRunner().invoke(app, ["tune", "--n", "0", "--out", str(tmp_path / "x")])
    assert result.exit_code != 0 and "--n" in result.output
    result = CliRunner().invoke(app, ["tune", "--planner", "nope", "--out", str(tmp_path / "y")])
    assert result.exit_code != 0 and "--planner" in result.output
    result = CliRunner().invoke(app, ["tune", "--backend", "slurm", "--out", str(tmp_path / "z")])
    assert result.exit_code != 0 and "--backend" in result.output
