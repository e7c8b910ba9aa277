"""Contact sorting of the world (robot, case, cradle, ground) on a small inline MJCF."""

from __future__ import annotations

import mujoco
import pytest

from spibot.sim.contacts import WorldContacts
from spibot.sim.params import WorldParams
from spibot.sim.solver import AirborneCaseSolver

CASE_H = 0.1


def _world(robot_z: float, case_z: float = CASE_H / 2) -> tuple[mujoco.MjModel, mujoco.MjData]:
    xml = f"""
    <mujoco>
      <worldbody>
        <geom name="floor" type="plane" size="2 2 0.1"/>
        <body name="target" pos="0 0 {case_z}">
          <freejoint/>
          <geom name="target" type="box" size="0.1 0.08 {CASE_H / 2}" mass="1"/>
          <geom name="target_foot" type="box" size="0.02 0.02 0.005" pos="0.3 0 {-CASE_H / 2}"/>
        </body>
        <body name="spibot" pos="0 0 {robot_z}">
          <freejoint/>
          <geom name="body" type="box" size="0.15 0.1 0.05" mass="2"/>
          <body name="leg">
            <geom name="foot" type="sphere" size="0.02" pos="0.4 0 -0.05"/>
          </body>
        </body>
        <body name="drone" mocap="true" pos="0 0 2">
          <geom name="drone_cradle" type="box" size="0.1 0.1 0.01"/>
        </body>
      </worldbody>
    </mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def _touching_by_loop(contacts: WorldContacts) -> bool:
    """The former per-contact Python scan, for comparison with the vectorised query."""
    d = contacts.data
    for i in range(d.ncon):
        g1, g2 = d.contact[i].geom1, d.contact[i].geom2
        if (g1 == contacts.target_geom and contacts.robot_geoms[g2]) or (
            g2 == contacts.target_geom and contacts.robot_geoms[g1]
        ):
            return True
    return False


def test_geoms_are_sorted_by_subtree():
    model, data = _world(robot_z=1.0)
    contacts = WorldContacts(model, data)
    names = {g: model.geom(g).name for g in range(model.ngeom)}
    robot = {names[g] for g in range(model.ngeom) if contacts.robot_geoms[g]}
    case = {names[g] for g in range(model.ngeom) if contacts.target_geoms[g]}
    ground = {names[g] for g in range(model.ngeom) if contacts.ground_geoms[g]}
    assert robot == {"body", "foot"}  # the leg's geom is in the robot's subtree
    assert case == {"target", "target_foot"}
    assert ground == {"floor"}  # the cradle is part of the drone, not ground


@pytest.mark.parametrize(
    ("robot_z", "case_z", "expected"),
    [
        (1.0, CASE_H / 2, (False, False, False)),  # hanging in the air
        (CASE_H + 0.049, CASE_H / 2, (False, True, True)),  # lying on the case
        (0.049, 1.5, (True, False, False)),  # on the floor, the case out of reach
    ],
)
def test_robot_contacts_and_touching_agree_with_a_contact_scan(robot_z, case_z, expected):
    model, data = _world(robot_z, case_z)
    contacts = WorldContacts(model, data)
    on_ground, holding = contacts.robot_contacts()
    touching = contacts.target_touching_robot()
    assert (on_ground, holding, touching) == expected
    assert touching == _touching_by_loop(contacts)


def test_the_solver_switches_only_for_a_case_held_off_the_ground():
    model, _ = _world(robot_z=1.0)
    solver = AirborneCaseSolver(model, WorldParams())
    solver.update(on_ground=False, holding_case=True)
    assert model.opt.noslip_iterations == WorldParams().airborne_noslip_iterations
    assert model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    for on_ground, holding in ((True, True), (False, False), (True, False)):
        solver.update(on_ground, holding)
        assert model.opt.noslip_iterations == 0
        assert model.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL
