"""Scenarios: names, parameters, reproducible episode sampling within the configured ranges."""

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from spibot.config import ConfigError
from spibot.world.scenarios import (
    ScenarioParams,
    sample_episode,
    scenario_names,
    scenario_params,
)
from spibot.world.terrain import TERRAIN_KINDS, TERRAINS, resting_tilt_rad

EXPECTED = {
    "flat",
    "pontoon",
    "grass",
    "coastal_mats",
    "ship_deck",
    "uneven_landing",
    "ship_deck_ss2",
    "ship_deck_ss3",
    "ship_deck_ss4",
}


def test_names_and_unknown_name_lists_valid_ones():
    assert set(scenario_names()) == EXPECTED
    with pytest.raises(ConfigError) as info:
        sample_episode("moon", 0)
    for name in EXPECTED:
        assert name in str(info.value)


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_each_scenario_names_its_parts(name):
    p = scenario_params(name)
    assert p.name == name
    assert p.perception_preset in ("nominal", "high_noise")
    assert p.link_preset in ("nominal", "lossy")
    assert p.terrain.kind in TERRAIN_KINDS
    if not name.startswith("ship_deck_ss"):  # those pick their own sea state
        assert p.deck.sea_state == TERRAINS[p.terrain.kind].motion


def test_params_round_trip_through_a_dump_as_campaign_overrides_do():
    for name in sorted(EXPECTED):
        p = scenario_params(name)
        assert ScenarioParams.model_validate(p.model_dump()) == p
    dumped = scenario_params("grass").model_dump()
    dumped["terrain"]["grass_bump_rms_m"] = 0.02
    assert ScenarioParams.model_validate(dumped).terrain.grass_bump_rms_m == 0.02
    dumped["terrain"]["plank_width_m"] = 0.2  # a pontoon field on grass
    with pytest.raises(ValueError):
        ScenarioParams.model_validate(dumped)


def test_ship_deck_sea_states():
    assert scenario_params("ship_deck").deck.sea_state == "SS3"
    for ss in ("SS2", "SS3", "SS4"):
        assert scenario_params("ship_deck", sea_state=ss).deck.sea_state == ss
    with pytest.raises(ConfigError):
        scenario_params("ship_deck", sea_state="SS7")
    with pytest.raises(ConfigError):
        scenario_params("grass", sea_state="SS2")
    lo2 = scenario_params("ship_deck", sea_state="SS2").wind_speed_mps
    hi4 = scenario_params("ship_deck", sea_state="SS4").wind_speed_mps
    assert lo2[1] < hi4[1]


def test_land_sites_do_not_move_pontoon_does():
    assert scenario_params("grass").deck.sea_state == "SS0"
    assert scenario_params("pontoon").deck.sea_state == "pontoon"


@settings(max_examples=40, deadline=None)
@given(st.sampled_from(sorted(EXPECTED)), st.integers(0, 2**31 - 1))
def test_same_seed_same_episode_and_within_ranges(name, seed):
    a = sample_episode(name, seed)
    b = sample_episode(name, seed)
    assert a == b
    p = a.params
    assert a.target.x == 0.0 and a.target.y == 0.0 and -np.pi <= a.target.yaw <= np.pi
    assert len(a.landings) == p.attempts
    for land in a.landings:
        assert p.landing_distance_m[0] <= np.hypot(land.x, land.y) <= p.landing_distance_m[1]
        assert -np.pi <= land.yaw <= np.pi
    assert p.wind_speed_mps[0] <= a.wind.mean_speed_mps <= p.wind_speed_mps[1]
    ti = p.turbulence_intensity
    assert ti[0] <= a.wind.turbulence_intensity <= ti[1]
    seeds = dataclasses.astuple(a.seeds)
    assert len(set(seeds)) == len(seeds)  # independent streams


def test_different_seeds_differ_and_draws_cover_all_bearings():
    bearings = []
    headings = []
    for seed in range(300):
        e = sample_episode("grass", seed)
        bearings.append(np.arctan2(e.landings[0].y, e.landings[0].x))
        headings.append(e.landings[0].yaw)
    # Uniform over the circle: every 45-degree sector gets its share.
    counts, _ = np.histogram(bearings, bins=8, range=(-np.pi, np.pi))
    assert counts.min() > 15
    counts, _ = np.histogram(headings, bins=8, range=(-np.pi, np.pi))
    assert counts.min() > 15
    assert sample_episode("grass", 1).seeds != sample_episode("grass", 2).seeds


def test_same_seed_shares_landing_and_wind_across_land_scenarios():
    grass = sample_episode("grass", 42)
    uneven = sample_episode("uneven_landing", 42)
    assert grass.landings[0] == uneven.landings[0]
    assert grass.wind == uneven.wind


def test_uneven_landing_rock_under_first_landing_only():
    for seed in range(5):
        e = sample_episode("uneven_landing", seed)
        bump = e.params.bump
        first = e.landings[0]
        assert np.hypot(e.bump_xy[0] - first.x, e.bump_xy[1] - first.y) == pytest.approx(
            bump.offset_m
        )
        hf = e.build_terrain()
        assert np.rad2deg(resting_tilt_rad(hf, first.x, first.y, first.yaw)) > 30.0
        for retry in e.landings[1:]:
            clearance = np.hypot(retry.x - e.bump_xy[0], retry.y - e.bump_xy[1])
            assert clearance >= e.params.relanding_clearance_m
            assert np.rad2deg(resting_tilt_rad(hf, retry.x, retry.y, retry.yaw)) < 15.0


def test_uneven_landing_on_mats():
    p = scenario_params("uneven_landing", terrain_kind="coastal_mats")
    assert p.terrain.kind == "coastal_mats" and p.bump is not None
    with pytest.raises(ConfigError):
        scenario_params("grass", terrain_kind="coastal_mats")


def test_episode_builds_its_models_deterministically():
    e = sample_episode("ship_deck", 9)
    t = np.linspace(0.0, 10.0, 50)
    np.testing.assert_array_equal(
        e.build_deck_motion().pose(t)[1], e.build_deck_motion().pose(t)[1]
    )
    np.testing.assert_array_equal(e.build_wind().velocity(t), e.build_wind().velocity(t))
    hover = e.build_station_keeping()
    assert hover.drone_offset(t).shape == (50, 3)
    assert e.build_detector().params == e.perception
    assert e.perception.dropout_prob == 0.2  # ship deck uses the high-noise preset


def test_bad_ranges_rejected():
    with pytest.raises(ValueError):
        ScenarioParams(name="x", wind_speed_mps=(5.0, 2.0))
