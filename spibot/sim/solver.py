"""Solver switching: noslip passes and elliptic friction cones only while a case is held aloft.

On the ground the scene's cheap settings (no noslip, pyramidal cones) serve the many terrain
contacts; a case held in the air has a handful of contacts, whose numerical creep those
settings let through (see `WorldParams.airborne_noslip_iterations` and
`WorldParams.airborne_elliptic_cones` for the measurements).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import mujoco

if TYPE_CHECKING:
    from spibot.sim.params import WorldParams


class AirborneCaseSolver:
    """Sets `model.opt` for the next tick from whether the robot holds the case in the air."""

    def __init__(self, model: mujoco.MjModel, params: WorldParams) -> None:
        self.model = model
        self.p = params

    def update(self, on_ground: bool, holding_case: bool) -> None:
        """Switch for the robot's contacts of this step (on terrain, touching the case)."""
        opt = self.model.opt
        airborne_with_case = holding_case and not on_ground
        opt.noslip_iterations = self.p.airborne_noslip_iterations if airborne_with_case else 0
        elliptic = airborne_with_case and self.p.airborne_elliptic_cones
        opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC if elliptic else mujoco.mjtCone.mjCONE_PYRAMIDAL
