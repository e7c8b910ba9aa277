"""Who touches what: the world's geoms sorted into robot, case, cradle and ground, and the
contact queries on them (ground truth and solver switching, never the controllers).

"Ground" is everything the robot can stand on: terrain, deck, floor; not the robot, not the
case, not the drone (whose stowage cradle is a part of the airframe).
"""

from __future__ import annotations

import mujoco
import numpy as np


def in_subtree(model: mujoco.MjModel, body: int, root: int) -> bool:
    """Whether `body` is `root` or one of its descendants."""
    while body > 0:
        if body == root:
            return True
        body = model.body_parentid[body]
    return False


def subtree_geoms(model: mujoco.MjModel, root: int) -> np.ndarray:
    """Mask over geoms: those on `root` or any body below it."""
    bodies = [b for b in range(model.nbody) if in_subtree(model, b, root)]
    return np.isin(model.geom_bodyid, bodies)


class WorldContacts:
    """Contact queries of the retrieval world, on this step's `data.contact`."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.model = model
        self.data = data
        self.robot_geoms = subtree_geoms(model, model.body("spibot").id)
        self.target_geoms = subtree_geoms(model, model.body("target").id)
        drone_geoms = model.geom_bodyid == model.body("drone").id
        self.ground_geoms = ~(self.robot_geoms | self.target_geoms | drone_geoms)
        self.target_geom = model.geom("target").id  # the case's shell
        self.cradle_geom = model.geom("drone_cradle").id
        self._force = np.zeros(6)

    def robot_contacts(self) -> tuple[bool, bool]:
        """(on the ground, touching the case: any of its geoms) from this step's contacts."""
        d = self.data
        if d.ncon == 0:
            return False, False
        g1, g2 = d.contact.geom1, d.contact.geom2
        robot1, robot2 = self.robot_geoms[g1], self.robot_geoms[g2]
        other1, other2 = self.ground_geoms[g1], self.ground_geoms[g2]
        case1, case2 = self.target_geoms[g1], self.target_geoms[g2]
        return (
            bool(np.any((robot1 & other2) | (robot2 & other1))),
            bool(np.any((robot1 & case2) | (robot2 & case1))),
        )

    def target_touching_robot(self) -> bool:
        """Whether any robot geom touches the case's shell geom `target`."""
        d = self.data
        if d.ncon == 0:
            return False
        g1, g2 = d.contact.geom1, d.contact.geom2
        touching = ((g1 == self.target_geom) & self.robot_geoms[g2]) | (
            (g2 == self.target_geom) & self.robot_geoms[g1]
        )
        return bool(touching.any())

    def cradle_push_n(self) -> float:
        """Upward push of the robot on the stowage cradle, N (world z of the contact forces)."""
        d = self.data
        if d.ncon == 0:
            return 0.0
        geoms = d.contact.geom
        push = 0.0
        for i in np.flatnonzero((geoms == self.cradle_geom).any(axis=1)):
            mujoco.mj_contactForce(self.model, d, int(i), self._force)
            # Contact frame rows: normal (geom1 -> geom2) and tangents; the force acts on geom2.
            f_world = d.contact.frame[i].reshape(3, 3).T @ self._force[:3]
            on_cradle = f_world if geoms[i, 1] == self.cradle_geom else -f_world
            push += float(on_cradle[2])
        return push
