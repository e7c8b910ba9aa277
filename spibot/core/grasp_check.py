"""Grasp detection from position error: the HX-35H has no load read-back, so contact = a leg
that stops short of its closing target.

Closing lowers the lift angle. A leg whose measured lift angle stays above the commanded one by
more than `stall_threshold_rad` once the move has had time to finish is pressing on something;
the grasp is confirmed when at least `min_stalled_legs` legs are stalled. Free legs (in the
air, or standing) track within ~2 deg; legs on the 214 x 172 x 98 mm case stop ~15-30 deg short
of the default grasp posture.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydantic import Field

from spibot.config import ParamsModel
from spibot.core import leg_geometry as geo


class GraspCheckParams(ParamsModel):
    stall_threshold_rad: float = Field(
        np.deg2rad(8.0),
        gt=0,
        description="3x the worst free-leg tracking error seen (~2.5 deg), well under the "
        "~15-30 deg shortfall of a leg on the case.",
    )
    min_stalled_legs: int = Field(
        4,
        ge=1,
        le=6,
        description="Legs that must press on the case. Four: a static lift holds the case "
        "with three or more legs on it at every offset up to 4 cm and every yaw (robot-only "
        "scene), and on 40 terrain seeds four retrieved 33 vs 29 for six (six turned good "
        "off-centre grasps into retries). Earlier 'tip-outs' of four-leg grasps were the case "
        "wedged in the heightfield and contact creep, both fixed (docs/results.md).",
    )


@dataclass(frozen=True)
class GraspCheck:
    confirmed: bool
    stalled: tuple[bool, ...]  # per leg, canonical order
    shortfall_rad: tuple[float, ...]  # measured - commanded lift angle, per leg

    @property
    def n_stalled(self) -> int:
        return sum(self.stalled)

    def to_dict(self) -> dict:
        return {
            "confirmed": self.confirmed,
            "stalled": list(self.stalled),
            "shortfall_rad": list(self.shortfall_rad),
            "n_stalled": self.n_stalled,
        }


def check_grasp(
    commanded: np.ndarray, measured: np.ndarray, params: GraspCheckParams | None = None
) -> GraspCheck:
    """Compare commanded and measured joints (12 each) after a closing move has had its time."""
    params = params or GraspCheckParams()
    commanded = np.asarray(commanded, dtype=float).reshape(geo.N_LEGS, 2)
    measured = np.asarray(measured, dtype=float).reshape(geo.N_LEGS, 2)
    shortfall = measured[:, 1] - commanded[:, 1]
    stalled = shortfall > params.stall_threshold_rad
    return GraspCheck(
        confirmed=int(stalled.sum()) >= params.min_stalled_legs,
        stalled=tuple(bool(s) for s in stalled),
        shortfall_rad=tuple(float(s) for s in shortfall),
    )
