"""The uneven landing of the paper's Fig. 5: a rock (smooth mound) added under a landing point."""

from __future__ import annotations

import numpy as np
from pydantic import ConfigDict, Field

from spibot.config import ParamsModel
from spibot.world.terrain.heightfield import Heightfield


class BumpParams(ParamsModel):
    """A rock or mound placed under (near) a landing point."""

    model_config = ConfigDict(frozen=True)

    height_m: float = Field(
        0.25,
        gt=0.0,
        le=0.5,
        description="Mound height. A first choice (a 0.24 m stone of radius 0.12 m, 4 cm off "
        "the landing point) was straddled by the legged robot in simulation (max tilt ~17 deg); "
        "a wider mound under one side tips it past the 25 deg threshold (est.).",
    )
    radius_m: float = Field(0.3, gt=0.0, le=0.5, description="Footprint radius (a mound).")
    offset_m: float = Field(
        0.15,
        ge=0.0,
        le=0.3,
        description="Rock centre distance from the landing point, so the robot tips one way "
        "instead of balancing on the top (est.).",
    )


def add_bump(hf: Heightfield, x: float, y: float, bump: BumpParams) -> Heightfield:
    """A new heightfield with a smooth dome of bump.height_m centred at (x, y)."""
    xs, ys = hf.coords()
    xx, yy = np.meshgrid(xs, ys)
    r = np.hypot(xx - x, yy - y)
    base = float(hf.height_at(x, y))
    dome = np.where(r < bump.radius_m, 0.5 + 0.5 * np.cos(np.pi * r / bump.radius_m), 0.0)
    # The rock's top is height_m above the local ground, whatever the ground does there.
    rock = base + bump.height_m * dome
    heights = np.where(dome > 0, np.maximum(hf.heights, rock), hf.heights)
    labels = np.zeros(heights.shape, np.uint8) if hf.labels is None else hf.labels.copy()
    labels[(dome > 0) & (rock >= hf.heights)] = 2
    return Heightfield(hf.kind, heights, hf.cell_m, labels)
