"""Grass field (paper's test site): soft turf, centimetre tussocks on a gentle undulation."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from spibot.world.terrain.kind import ContactParams, TerrainGrid, TerrainKind
from spibot.world.terrain.noise import band_noise


class GrassParams(TerrainGrid):
    """Tussock and field-unevenness sizes."""

    kind: Literal["grass"] = Field("grass", description="Terrain kind.")
    grass_bump_rms_m: float = Field(
        0.008, ge=0.0, description="Grass tussock RMS: peaks ~1-3 cm (task brief)."
    )
    grass_wavelength_m: tuple[float, float] = Field(
        (0.10, 0.30), description="Grass bump wavelengths (task brief: 10-30 cm)."
    )
    grass_undulation_rms_m: float = Field(
        0.01, ge=0.0, description="Field unevenness at 1-4 m wavelengths (est.)."
    )


def grass_heights(
    p: GrassParams, xx: np.ndarray, yy: np.ndarray, rng: np.random.Generator
) -> tuple[np.ndarray, None]:
    """Decimetre bumps plus metre-scale undulation (two band-limited noises, in that order)."""
    bumps = band_noise(xx.shape, p.cell_m, p.grass_wavelength_m, p.grass_bump_rms_m, rng)
    undulation = band_noise(xx.shape, p.cell_m, (1.0, 4.0), p.grass_undulation_rms_m, rng)
    return bumps + undulation, None


GRASS = TerrainKind(
    name="grass",
    params=GrassParams,
    heights=grass_heights,
    contact=ContactParams(
        (1.0, 0.01, 0.0005),
        (0.05, 1.0),
        (0.8, 0.95, 0.01),
        "turf: feet dig in -> high traction; soft: ~5 mm static sink",
    ),
    colour_rgba="0.30 0.50 0.22 1",
)
