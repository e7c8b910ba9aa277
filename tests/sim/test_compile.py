"""A world description compiles into a loadable scene: terrain, contact, colour, deck body."""

import mujoco
import numpy as np
import pytest

from spibot.sim.compile import compile_world, terrain_file
from spibot.world.description import describe_world
from spibot.world.scenarios import sample_episode


@pytest.mark.parametrize("scenario", ["grass", "pontoon"])
def test_compiled_world_loads_with_the_described_terrain(scenario):
    world = describe_world(sample_episode(scenario, 5))
    scene = compile_world(world, tether_length_m=0.15)
    assert list(scene.files) == [terrain_file(world)]
    model = scene.load_model()
    geom = model.geom("terrain")
    np.testing.assert_allclose(model.geom_friction[geom.id], world.contact.friction)
    np.testing.assert_allclose(model.geom_solref[geom.id], world.contact.solref)
    rgba = [float(v) for v in world.colour_rgba.split()]
    np.testing.assert_allclose(model.mat_rgba[model.material("terrain").id], rgba, rtol=1e-6)
    np.testing.assert_array_equal(model.hfield_data, world.terrain.mujoco_data().ravel())
    on_deck = model.body(model.geom_bodyid[geom.id]).name == "deck"
    assert on_deck == (world.deck is not None)
    assert model.tendon_range[model.tendon("tether").id][1] == pytest.approx(0.15)


def test_drone_hovers_over_the_first_landing_at_its_altitude():
    world = describe_world(sample_episode("coastal_mats", 1))
    model = compile_world(world, tether_length_m=0.15).load_model()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    land = world.landings[0]
    drone = data.xpos[model.body("drone").id]
    np.testing.assert_allclose(
        drone, (land.x, land.y, world.ground_z + world.drone_altitude_m), atol=1e-5
    )
