"""Rubber mats on coastal sand (paper's test site): raised edges, sand gaps, per-mat tilt."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from spibot.world.terrain.kind import ContactParams, TerrainGrid, TerrainKind
from spibot.world.terrain.noise import band_noise


class CoastalMatsParams(TerrainGrid):
    """Mat tiles and the sand under them."""

    kind: Literal["coastal_mats"] = Field("coastal_mats", description="Terrain kind.")
    mat_size_m: tuple[float, float] = Field(
        (1.0, 1.0), description="Rubber mat tile size (common 1 x 1 m tiles, est.)."
    )
    mat_thickness_m: float = Field(
        0.025, gt=0.0, description="Mat thickness: 20-30 mm rubber tiles (est.)."
    )
    mat_gap_m: tuple[float, float] = Field(
        (0.02, 0.08), description="Gap between neighbouring mats, uniform (est.)."
    )
    mat_tilt_deg: float = Field(
        2.0, ge=0.0, description="Max extra tilt of a mat on uneven sand (est.)."
    )
    sand_rms_m: float = Field(
        0.012, ge=0.0, description="Sand surface RMS at 0.3-3 m wavelengths (est.)."
    )


def coastal_mats_heights(
    p: CoastalMatsParams, xx: np.ndarray, yy: np.ndarray, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Sand, then rows of mats laid on it with random gaps; labels 1 on mats, 0 on sand."""
    sand = band_noise(xx.shape, p.cell_m, (0.3, 3.0), p.sand_rms_m, rng)
    sand += band_noise(xx.shape, p.cell_m, (0.04, 0.15), 0.003, rng)  # footprints, ripples
    heights = sand.copy()
    labels = np.zeros(xx.shape, dtype=np.uint8)
    pitch_x = p.mat_size_m[0] + np.mean(p.mat_gap_m)
    pitch_y = p.mat_size_m[1] + np.mean(p.mat_gap_m)
    # Random grid offset: the target is not always at the same place on a mat.
    x0 = -p.size_m[0] / 2 - rng.uniform(0.0, pitch_x)
    y0 = -p.size_m[1] / 2 - rng.uniform(0.0, pitch_y)
    nx = int(np.ceil((p.size_m[0] + pitch_x) / pitch_x)) + 1
    ny = int(np.ceil((p.size_m[1] + pitch_y) / pitch_y)) + 1
    y_start = y0
    for _j in range(ny):
        x_start = x0
        gap_y = rng.uniform(*p.mat_gap_m)
        for _i in range(nx):
            gap_x = rng.uniform(*p.mat_gap_m)
            _lay_mat(p, xx, yy, sand, heights, labels, (x_start, y_start), rng)
            x_start += p.mat_size_m[0] + gap_x
        y_start += p.mat_size_m[1] + gap_y
    return heights, labels


def _lay_mat(
    p: CoastalMatsParams,
    xx: np.ndarray,
    yy: np.ndarray,
    sand: np.ndarray,
    heights: np.ndarray,
    labels: np.ndarray,
    corner: tuple[float, float],
    rng: np.random.Generator,
) -> None:
    """Write one mat with its -x/-y corner at `corner` into heights and labels (in place)."""
    x_start, y_start = corner
    inside = (
        (xx >= x_start)
        & (xx < x_start + p.mat_size_m[0])
        & (yy >= y_start)
        & (yy < y_start + p.mat_size_m[1])
    )
    if not inside.any():
        return  # off the grid: draws nothing, so the other mats keep their random values
    # The mat lies on the sand's best-fit plane, plus a random extra tilt.
    a = np.column_stack([xx[inside], yy[inside], np.ones(inside.sum())])
    coef, *_ = np.linalg.lstsq(a, sand[inside], rcond=None)
    tilt = rng.uniform(0.0, np.deg2rad(p.mat_tilt_deg))
    direction = rng.uniform(0.0, 2 * np.pi)
    cx, cy = x_start + p.mat_size_m[0] / 2, y_start + p.mat_size_m[1] / 2
    plane = a @ coef + np.tan(tilt) * (
        (xx[inside] - cx) * np.cos(direction) + (yy[inside] - cy) * np.sin(direction)
    )
    heights[inside] = plane + p.mat_thickness_m
    labels[inside] = 1


COASTAL_MATS = TerrainKind(
    name="coastal_mats",
    params=CoastalMatsParams,
    heights=coastal_mats_heights,
    contact=ContactParams(
        (0.9, 0.01, 0.0002),
        (0.03, 1.0),
        (0.85, 0.95, 0.005),
        "rubber mats (0.8-1.0); slightly soft on sand, ~1.5 mm sink; sand between ~0.6",
    ),
    colour_rgba="0.20 0.20 0.22 1",
)
