"""Steel deck of a 10-20 m vessel (MBZIRC): camber and plate dents, moved by the sea."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from spibot.world.terrain.kind import ContactParams, TerrainGrid, TerrainKind


class ShipDeckParams(TerrainGrid):
    """Deck camber and plate distortion."""

    kind: Literal["ship_deck"] = Field("ship_deck", description="Terrain kind.")
    deck_camber_m: float = Field(
        0.03, ge=0.0, description="Deck camber rise over the terrain's y extent (est.)."
    )
    plate_dent_m: float = Field(
        0.002, ge=0.0, description="Plate distortion between frames ~0.5 m apart (est.)."
    )


def ship_deck_heights(
    p: ShipDeckParams, xx: np.ndarray, yy: np.ndarray, rng: np.random.Generator
) -> tuple[np.ndarray, None]:
    """A parabolic camber across y plus a checkerboard of shallow dents at random phase."""
    half_y = p.size_m[1] / 2
    camber = p.deck_camber_m * (1.0 - (yy / half_y) ** 2)
    phase = rng.uniform(0.0, 2 * np.pi, 2)
    dents = -p.plate_dent_m * (
        0.5
        - 0.5 * np.cos(2 * np.pi * xx / 0.5 + phase[0]) * np.cos(2 * np.pi * yy / 0.6 + phase[1])
    )
    return camber + dents, None


SHIP_DECK = TerrainKind(
    name="ship_deck",
    params=ShipDeckParams,
    heights=ship_deck_heights,
    contact=ContactParams(
        (0.7, 0.005, 0.0001),
        (0.02, 1.0),
        (0.9, 0.95, 0.001),
        "painted steel with non-skid: 0.6-0.8 (task brief), hard",
    ),
    colour_rgba="0.45 0.50 0.55 1",
    motion="SS3",  # the ship_deck scenario's sea state; ship_deck_ss2..ss4 pick others
)
