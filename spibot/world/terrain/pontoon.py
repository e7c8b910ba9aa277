"""Floating lake pontoon (paper's test site): deck boards with seams, moved by the water."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from spibot.world.terrain.kind import ContactParams, TerrainGrid, TerrainKind


class PontoonParams(TerrainGrid):
    """Deck board sizes."""

    kind: Literal["pontoon"] = Field("pontoon", description="Terrain kind.")
    plank_width_m: float = Field(0.145, gt=0.0, description="Deck board width (est.).")
    seam_depth_m: float = Field(
        0.003, ge=0.0, description="Seam depth, one cell wide: real 5-8 mm gaps (est.)."
    )
    plank_height_std_m: float = Field(0.0015, ge=0.0, description="Board-to-board step (est.).")


def pontoon_heights(
    p: PontoonParams, xx: np.ndarray, yy: np.ndarray, rng: np.random.Generator
) -> tuple[np.ndarray, None]:
    """Boards along x, each at its own small step, with a one-cell seam every plank width."""
    board = np.floor((yy + p.size_m[1] / 2) / p.plank_width_m).astype(int)
    steps = rng.normal(0.0, p.plank_height_std_m, board.max() + 1)
    heights = steps[board]
    pos_in_board = (yy + p.size_m[1] / 2) - board * p.plank_width_m
    heights = heights - p.seam_depth_m * (pos_in_board < p.cell_m * 0.999)
    return heights, None


PONTOON = TerrainKind(
    name="pontoon",
    params=PontoonParams,
    heights=pontoon_heights,
    contact=ContactParams(
        (0.6, 0.005, 0.0001),
        (0.02, 1.0),
        (0.9, 0.95, 0.001),
        "wet wood/composite boards ~0.5-0.6, hard",
    ),
    colour_rgba="0.55 0.45 0.35 1",
    motion="pontoon",
)
