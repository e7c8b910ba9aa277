"""SPIBOT's postures as 12-joint target arrays (canonical order) and safe move times.

All postures keep the coxas at their home yaw; they differ in the lift angle (0 = femur
horizontal, tibia vertical; negative closes the legs inward under the body):
- stabilizing: legs spread out and low (wide base, low centre of gravity) while hanging/landing;
- stand: walking-ready, body ~117 mm above the ground;
- open: body 130 mm above the ground, straddles the 98 mm case (walk over it);
- grasp: legs closed far inside the case outline, so legs that touch it stall short (and squeeze
  with up to the stall torque);
- release: slightly wider than open, lets go of the case while the body stays above it;
- stowed: legs folded under the body for reeling in/under the drone.
Heights on flat ground and reasons: docs/parameters.md.
"""

from __future__ import annotations

from enum import StrEnum

import numpy as np
from pydantic import Field

from spibot.config import ParamsModel
from spibot.core import leg_geometry as geo
from spibot.core.gait import SERVO_MAX_SPEED_RADPS


class Posture(StrEnum):
    STABILIZING = "stabilizing"
    STAND = "stand"
    OPEN = "open"
    GRASP = "grasp"
    RELEASE = "release"
    STOWED = "stowed"


class PostureParams(ParamsModel):
    """Lift angle of every leg in each posture, rad."""

    stabilizing_lift_rad: float = Field(
        0.5, description="Feet 256 mm out from the middle coxas, body 75 mm up: wide and low."
    )
    stand_lift_rad: float = Field(0.15, description="Body 117 mm above flat ground.")
    open_lift_rad: float = Field(
        0.0, description="Body 130 mm above the ground: 32 mm over the 98 mm case."
    )
    grasp_lift_rad: float = Field(
        -1.0,
        description="Closed target ~20 deg past where the feet meet a 214 x 172 mm case "
        "(-32..-43 deg), so touching legs stall; free legs still clear each other.",
    )
    release_lift_rad: float = Field(
        0.1, description="Feet out and away from the case; body 121 mm up, still above it."
    )
    stowed_lift_rad: float = Field(
        -1.05, description="Legs folded under the body, middle feet 31 mm off the centre line."
    )


def posture_joints(posture: Posture | str, params: PostureParams | None = None) -> np.ndarray:
    """The 12 joint targets of a posture."""
    params = params or PostureParams()
    lift = getattr(params, f"{Posture(posture).value}_lift_rad")
    joints = np.zeros(geo.N_JOINTS)
    joints[1::2] = lift
    return joints


def move_time_s(
    start: np.ndarray,
    goal: np.ndarray,
    speed_fraction: float = 0.5,
    max_speed_radps: float = SERVO_MAX_SPEED_RADPS,
) -> float:
    """A move time that keeps every joint under `speed_fraction` of the servo's no-load speed."""
    if not 0.0 < speed_fraction <= 1.0:
        raise ValueError("speed_fraction must be in (0, 1]")
    span = float(np.max(np.abs(np.asarray(goal) - np.asarray(start))))
    return span / (speed_fraction * max_speed_radps)
