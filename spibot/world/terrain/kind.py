"""What a terrain kind declares: its parameters, height generator, contact, colour and motion.

Every kind (one module each in this package) builds one `TerrainKind` and the registry
(`registry.py`) lists them. The rest of the code asks the registry, never the kind's module.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydantic import ConfigDict, Field

from spibot.config import ParamsModel
from spibot.world.deck_motion import SeaState


class TerrainGrid(ParamsModel):
    """The fields every kind has; each kind's parameters subclass this and fix `kind`."""

    model_config = ConfigDict(frozen=True)

    kind: str = Field(description="Terrain kind (paper's test sites + ship).")
    size_m: tuple[float, float] = Field(
        (5.0, 5.0),
        description="Extent x, y (m): covers the target, landing points 0.7-1.3 m away, the "
        "robot's 0.41 m footprint and relandings.",
    )
    cell_m: float = Field(
        0.01,
        gt=0.0,
        le=0.1,
        description="Grid step: 1 cm resolves mat edges, seams and 10 cm grass bumps (est.).",
    )


@dataclass(frozen=True)
class ContactParams:
    """Recommended MuJoCo contact values for a terrain geom, with the reason.

    Static sink of a resting body ~ (1-d)/d * g * dmax^2 * timeconst^2 (MuJoCo's spring
    k = 1/(dmax^2 timeconst^2 dampratio^2)); MuJoCo default (0.02 s, 0.9-0.95) sinks ~0.2 mm.
    """

    friction: tuple[float, float, float]  # sliding, torsional, rolling (MuJoCo order)
    solref: tuple[float, float]  # timeconst (s), dampratio
    solimp: tuple[float, float, float]  # dmin, dmax, width (m)
    reason: str


# heights(params, xx, yy, rng) -> (heights, labels or None). xx, yy: np.meshgrid of the grid
# (row index ~ y); heights in metres, re-levelled afterwards by make_terrain; labels per cell:
# 0 ground/sand, 1 mat or plank top (2 is the uneven-landing rock, added later).
HeightGenerator = Callable[
    [Any, np.ndarray, np.ndarray, np.random.Generator], tuple[np.ndarray, np.ndarray | None]
]


@dataclass(frozen=True)
class TerrainKind:
    """One kind of ground, everything the world and the simulation need to know about it."""

    name: str  # = the `kind` literal of its parameters
    params: type[TerrainGrid]  # its parameters, with defaults and sources
    heights: HeightGenerator
    contact: ContactParams
    # "r g b a" exactly as the MJCF material writes it (text, so the scene stays byte-stable).
    colour_rgba: str
    # Deck-motion preset its scenarios use: SS0 = fixed to the world, others move it as a deck.
    motion: SeaState = "SS0"
