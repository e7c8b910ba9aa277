"""Walking is physics: the tripod gait pushes the body forward and turns it at credible speeds."""

from __future__ import annotations

import numpy as np
import pytest

from spibot.commands.walk import run_walk
from spibot.config import ConfigError
from spibot.core.gait import GaitParams, max_forward_speed_mps


def test_walks_forward_at_servo_limited_speed():
    r = run_walk("flat", v=0.15, omega=0.0, seconds=3.0, seed=0)
    assert not r["fell"]
    assert 0.10 <= r["forward_speed_mps"] <= 0.2
    assert abs(r["yaw_rate_radps"]) < 0.05
    assert abs(r["lateral_drift_m"]) < 0.03


def test_overspeed_command_is_clipped_below_credible_limit():
    r = run_walk("flat", v=1.0, omega=0.0, seconds=3.0, seed=0)
    assert r["clipped_v_mps"] == pytest.approx(max_forward_speed_mps(GaitParams()))
    assert 0.1 < r["forward_speed_mps"] < 0.3  # hardware.md: > 0.3 m/s is not credible


def test_turns_in_place_both_ways():
    left = run_walk("flat", v=0.0, omega=0.6, seconds=3.0, seed=0)
    right = run_walk("flat", v=0.0, omega=-0.6, seconds=3.0, seed=0)
    assert 0.4 < left["yaw_rate_radps"] < 0.8
    assert -0.8 < right["yaw_rate_radps"] < -0.4
    for r in (left, right):
        assert abs(r["forward_speed_mps"]) < 0.02 and not r["fell"]


def test_standing_still_stays_put():
    r = run_walk("flat", v=0.0, omega=0.0, seconds=2.0, seed=0)
    assert abs(r["forward_speed_mps"]) < 0.005 and abs(r["yaw_rate_radps"]) < 0.01
    assert np.isfinite(r["max_tilt_deg"]) and not r["fell"]


def test_unknown_terrain_is_a_config_error():
    with pytest.raises(ConfigError):
        run_walk("lava", v=0.1, omega=0.0, seconds=1.0, seed=0)


@pytest.mark.parametrize("terrain", ["grass", "ship_deck"])
def test_walking_on_world_terrains_is_slower_than_on_flat_but_works(terrain):
    from spibot.commands.walk import run_walk

    result = run_walk(terrain=terrain, v=0.2, omega=0.0, seconds=4.0, seed=0)
    assert not result["fell"]
    assert 0.08 < result["forward_speed_mps"] < 0.21  # never faster than the gait allows
    assert abs(result["lateral_drift_m"]) < 0.1
