"""Wind drag on the robot: a quadratic drag force from the wind relative to the robot's body.

Applied once per control tick (the wind field changes slowly against 20 ms) as an external
force on the robot's root body, so it acts on the robot hanging on the wire and standing alike.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import mujoco

if TYPE_CHECKING:
    from spibot.world.wind import WindField

AIR_DENSITY = 1.225  # kg/m^3, ISA sea level


class WindDrag:
    """F = 1/2 rho Cd A |v_rel| v_rel on the robot body `spibot`."""

    def __init__(
        self, model: mujoco.MjModel, data: mujoco.MjData, wind: WindField, drag_area_m2: float
    ) -> None:
        self.wind = wind
        self.drag_area_m2 = drag_area_m2
        robot = model.body("spibot").id
        # Views into MuJoCo's buffers, fetched once.
        self._robot_cvel = data.cvel[robot]
        self._robot_xfrc = data.xfrc_applied[robot]

    def apply(self, t: float) -> None:
        """Set the drag force for the wind at time t and the robot's current velocity."""
        v = self.wind.velocity(t)
        rel = v - self._robot_cvel[3:]
        speed = math.sqrt(float(rel.dot(rel)))  # = np.linalg.norm(rel), without its wrapper
        self._robot_xfrc[:3] = 0.5 * AIR_DENSITY * self.drag_area_m2 * speed * rel
