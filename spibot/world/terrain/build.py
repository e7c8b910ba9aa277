"""Build a terrain's heightfield from its parameters and a seed."""

from __future__ import annotations

import numpy as np

from spibot.world.terrain.heightfield import Heightfield
from spibot.world.terrain.kind import TerrainGrid
from spibot.world.terrain.registry import TERRAINS


def _grid(params: TerrainGrid) -> tuple[np.ndarray, np.ndarray]:
    ncol = int(round(params.size_m[0] / params.cell_m)) + 1
    nrow = int(round(params.size_m[1] / params.cell_m)) + 1
    x = -params.size_m[0] / 2 + params.cell_m * np.arange(ncol)
    y = -params.size_m[1] / 2 + params.cell_m * np.arange(nrow)
    return np.meshgrid(x, y)


def make_terrain(params: TerrainGrid, rng: np.random.Generator | int) -> Heightfield:
    """Build the heightfield of params.kind from the seed (same seed -> same terrain)."""
    rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    xx, yy = _grid(params)
    heights, labels = TERRAINS[params.kind].heights(params, xx, yy, rng)
    # Mean level of the work area (within 1.5 m of the target) at z = 0.
    near = np.hypot(xx, yy) < 1.5
    heights = heights - np.median(heights[near])
    return Heightfield(params.kind, heights, params.cell_m, labels)
