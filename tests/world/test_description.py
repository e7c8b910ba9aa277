"""The episode's world as plain data: terrain with its registry properties, deck, placement."""

import numpy as np

from spibot.world.description import describe_world
from spibot.world.scenarios import sample_episode
from spibot.world.terrain import TERRAINS


def test_description_carries_the_terrain_kinds_contact_colour_and_the_episode():
    spec = sample_episode("coastal_mats", 4)
    world = describe_world(spec)
    kind = TERRAINS["coastal_mats"]
    assert world.contact == kind.contact and world.colour_rgba == kind.colour_rgba
    np.testing.assert_array_equal(world.terrain.heights, spec.build_terrain().heights)
    assert world.target == spec.target and world.landings == spec.landings
    assert world.wind == spec.wind
    assert world.ground_z == float(world.terrain.height_at(spec.target.x, spec.target.y))
    assert (world.name, world.seed) == ("coastal_mats", 4)


def test_only_moving_sea_states_get_a_deck():
    assert describe_world(sample_episode("grass", 0)).deck is None
    assert describe_world(sample_episode("flat", 0)).deck is None
    assert describe_world(sample_episode("pontoon", 0)).deck.sea_state == "pontoon"
    assert describe_world(sample_episode("ship_deck_ss4", 0)).deck.sea_state == "SS4"


def test_rock_of_the_uneven_landing_is_in_the_terrain():
    spec = sample_episode("uneven_landing", 2)
    world = describe_world(spec)
    x, y = spec.bump_xy
    assert float(world.terrain.height_at(x, y)) > 0.15
