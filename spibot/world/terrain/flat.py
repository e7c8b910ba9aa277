"""Flat hard floor: the reference ground, level everywhere."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from spibot.world.terrain.kind import ContactParams, TerrainGrid, TerrainKind


class FlatParams(TerrainGrid):
    """A level floor: nothing beyond the grid."""

    kind: Literal["flat"] = Field("flat", description="Terrain kind.")


def flat_heights(
    p: FlatParams, xx: np.ndarray, yy: np.ndarray, rng: np.random.Generator
) -> tuple[np.ndarray, None]:
    """Zero everywhere (draws nothing from rng)."""
    return np.zeros(xx.shape), None


FLAT = TerrainKind(
    name="flat",
    params=FlatParams,
    heights=flat_heights,
    contact=ContactParams(
        (0.8, 0.005, 0.0001), (0.02, 1.0), (0.9, 0.95, 0.001), "hard floor, printed feet ~0.8"
    ),
    colour_rgba="0.4 0.42 0.45 1",
)
