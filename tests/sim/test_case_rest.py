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
    # Awake throughout: a sleeping case has no contacts to weigh (test_case_sleeps below).
    world.model.opt.enableflags &= ~int(mujoco.mjtEnableBit.mjENBL_SLEEP)
    for _ in range(100):  # 2 s: dropped onto the terrain and settled
        world.step()
    weight = world.model.body_subtreemass[world.model.body("target").id] * 9.81
    assert _case_support_n(world) == pytest.approx(weight, rel=0.3)


def _case_awake(world: SimWorld) -> bool:
    return bool(world.data.body_awake[world.model.body("target").id])


@pytest.mark.parametrize(("scenario", "seed"), [("grass", 2002), ("coastal_mats", 2013)])
def test_case_sleeps_at_rest_on_still_ground_where_it_settled(scenario, seed):
    # Asleep it is neither integrated nor collided (~2/3 of mj_step on grass); it must fall
    # asleep only once settled, and stay exactly there.
    world = SimWorld(sample_episode(scenario, seed))
    reference = SimWorld(sample_episode(scenario, seed))
    reference.model.opt.enableflags &= ~int(mujoco.mjtEnableBit.mjENBL_SLEEP)
    target = world.model.body("target").id
    for _ in range(150):
        world.step()
        reference.step()
    assert not _case_awake(world)
    assert _case_awake(reference)
    settled = reference.data.xpos[target]
    assert np.linalg.norm(world.data.xpos[target] - settled) < 0.002


@pytest.mark.parametrize("scenario", ["pontoon", "ship_deck"])
def test_nothing_sleeps_on_a_moving_deck(scenario):
    world = SimWorld(sample_episode(scenario, 1))
    assert not world.model.opt.enableflags & mujoco.mjtEnableBit.mjENBL_SLEEP
    for _ in range(150):
        world.step()
    assert _case_awake(world)


def _drop_robot_on_case(world: SimWorld) -> None:
    """Put the robot's body 25 cm above the case's lid, at rest, with the wire slack."""
    m, d = world.model, world.data
    joint = m.joint("spibot_root").id
    adr, dof = m.jnt_qposadr[joint], m.jnt_dofadr[joint]
    d.qpos[adr : adr + 3] = d.xpos[m.body("target").id] + np.array([0.0, 0.0, 0.25])
    d.qvel[dof : dof + 6] = 0.0
    world.winch.set_paid_out(3.0)


def test_a_sleeping_case_wakes_when_touched_and_moves_as_an_awake_one():
    asleep = SimWorld(sample_episode("flat", 1))
    awake = SimWorld(sample_episode("flat", 1))
    awake.model.opt.enableflags &= ~int(mujoco.mjtEnableBit.mjENBL_SLEEP)
    target = asleep.model.body("target").id
    for world in (asleep, awake):
        for _ in range(150):
            world.step()
        _drop_robot_on_case(world)
    assert not _case_awake(asleep)
    start = asleep.data.xpos[target].copy()
    for _ in range(50):  # 1 s: the robot lands on the lid and slides off it
        asleep.step()
        awake.step()
    assert _case_awake(asleep)
    assert np.linalg.norm(asleep.data.xpos[target] - start) > 1e-4  # pushed
    assert np.linalg.norm(asleep.data.xpos[target] - awake.data.xpos[target]) < 0.002
