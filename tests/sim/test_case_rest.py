"""The target case rests on the terrain on its feet, never wedged inside the heightfield."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from spibot.sim.world import SimWorld
from spibot.world.scenarios import sample_episode


def _case_support_n(world: SimWorld) -> float:
    m, d = world.model, world.data
    force = np.zeros(6)
    total = 0.0
    for i in range(d.ncon):
        c = d.contact[i]
        bodies = (m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2])
        if world.model.body("target").id in bodies:
            mujoco.mj_contactForce(m, d, i, force)
            total += force[0]
    return total


@pytest.mark.parametrize(
    ("scenario", "seed"), [("grass", 2002), ("coastal_mats", 2013), ("pontoon", 2011)]
)
def test_case_rests_on_its_feet_with_its_weight(scenario, seed):
    # Spawned at the height of its centre, a foot over a raised mat (or sunk into soft grass)
    # started inside the heightfield and was held by 10-100 kN side contacts: unliftable.
    world = SimWorld(sample_episode(scenario, seed))
    for _ in range(100):  # 2 s: dropped onto the terrain and settled
        world.step()
    weight = world.model.body_subtreemass[world.model.body("target").id] * 9.81
    assert _case_support_n(world) == pytest.approx(weight, rel=0.3)


@pytest.mark.parametrize("seed", [3, 8, 10])
def test_case_starts_on_a_moving_deck_not_inside_it(seed):
    # The deck starts wherever its heave/roll/pitch put it at t = 0; a case placed for the
    # deck at rest began up to 6 cm inside the plating (ultrasonic saw a 4 cm case).
    spec = sample_episode("ship_deck", seed)
    world = SimWorld(spec)
    start_offset = abs(world.deck.motion.pose(0.0)[0][2])
    lifts = []
    for _ in range(100):
        world.step()
        lifts.append(world.truth().target_lift_m)
    assert start_offset > 0.05  # these seeds start with the deck heaved up
    assert min(lifts[25:]) > -0.005
    assert max(lifts[25:]) < 0.02
