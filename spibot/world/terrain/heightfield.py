"""A terrain as heights on a regular grid, and the conversions MuJoCo's hfield needs.

Grid convention (checked against MuJoCo with mj_ray): heights[r, c] is at
x = -half_x + c * cell, y = -half_y + r * cell; row 0 is the -y edge. MuJoCo wants the data
normalised to [0, 1] and scaled by size[2]; `mujoco_size` and `mujoco_data` give both, and the
hfield geom must sit at z = `base_height` (the lowest terrain point).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class Heightfield:
    """Terrain heights on a regular grid centred at the origin of the terrain frame."""

    kind: str
    heights: np.ndarray  # (nrow, ncol) metres; row index ~ y, column index ~ x
    cell_m: float
    labels: np.ndarray | None = None  # per cell: 0 ground/sand, 1 mat or plank top, 2 rock

    @property
    def nrow(self) -> int:
        return self.heights.shape[0]

    @property
    def ncol(self) -> int:
        return self.heights.shape[1]

    @property
    def half_x(self) -> float:
        return (self.ncol - 1) * self.cell_m / 2.0

    @property
    def half_y(self) -> float:
        return (self.nrow - 1) * self.cell_m / 2.0

    @property
    def base_height(self) -> float:
        """Lowest point: put the MuJoCo hfield geom at this z."""
        return float(self.heights.min())

    def mujoco_size(self, base_thickness_m: float = 0.1) -> tuple[float, float, float, float]:
        """hfield size = (radius_x, radius_y, elevation_z, base_z)."""
        span = float(self.heights.max() - self.heights.min())
        return (self.half_x, self.half_y, max(span, 1e-4), base_thickness_m)

    def mujoco_data(self) -> np.ndarray:
        """Heights normalised to [0, 1], row-major (assign to model.hfield_data)."""
        span = self.mujoco_size()[2]
        return ((self.heights - self.heights.min()) / span).astype(np.float32)

    def height_at(self, x: float | np.ndarray, y: float | np.ndarray) -> np.ndarray:
        """Terrain height at (x, y) by bilinear interpolation (clamped to the grid)."""
        cx = (np.asarray(x, dtype=float) + self.half_x) / self.cell_m
        cy = (np.asarray(y, dtype=float) + self.half_y) / self.cell_m
        cx = np.clip(cx, 0.0, self.ncol - 1.000001)
        cy = np.clip(cy, 0.0, self.nrow - 1.000001)
        c0, r0 = np.floor(cx).astype(int), np.floor(cy).astype(int)
        fx, fy = cx - c0, cy - r0
        h = self.heights
        return (
            h[r0, c0] * (1 - fx) * (1 - fy)
            + h[r0, c0 + 1] * fx * (1 - fy)
            + h[r0 + 1, c0] * (1 - fx) * fy
            + h[r0 + 1, c0 + 1] * fx * fy
        )

    def coords(self) -> tuple[np.ndarray, np.ndarray]:
        """x of each column and y of each row."""
        return (
            -self.half_x + self.cell_m * np.arange(self.ncol),
            -self.half_y + self.cell_m * np.arange(self.nrow),
        )
