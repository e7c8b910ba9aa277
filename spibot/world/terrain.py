"""Terrains as heightfields (metres) for MuJoCo hfields, plus their recommended contact values.

Kinds: `flat`, `grass` (soft, band-limited bumps), `coastal_mats` (rubber mats on irregular
sand: raised edges, gaps, per-mat tilt), `pontoon` (deck planks with seams), `ship_deck`
(steel deck with camber and plate dents). `add_bump` builds a rock under a landing point (the
uneven landing of the paper's Fig. 5); `resting_tilt_rad` estimates how far a flat-bottomed robot
set down there would tilt.

Grid convention (checked against MuJoCo with mj_ray): heights[r, c] is at
x = -half_x + c * cell, y = -half_y + r * cell; row 0 is the -y edge. MuJoCo wants the data
normalised to [0, 1] and scaled by size[2]; `mujoco_size` and `mujoco_data` give both, and the
hfield geom must sit at z = `base_height` (the lowest terrain point).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field
from scipy.spatial import ConvexHull, QhullError

TerrainKind = Literal["flat", "grass", "coastal_mats", "pontoon", "ship_deck"]
TERRAIN_KINDS: tuple[str, ...] = ("flat", "grass", "coastal_mats", "pontoon", "ship_deck")


class BumpParams(BaseModel):
    """A rock or mound placed under (near) a landing point."""

    model_config = ConfigDict(extra="forbid", frozen=True)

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


class TerrainParams(BaseModel):
    """Which terrain, its extent and resolution, and the feature sizes of each kind."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    kind: TerrainKind = Field("flat", description="Terrain kind (paper's test sites + ship).")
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
    grass_bump_rms_m: float = Field(
        0.008, ge=0.0, description="Grass tussock RMS: peaks ~1-3 cm (task brief)."
    )
    grass_wavelength_m: tuple[float, float] = Field(
        (0.10, 0.30), description="Grass bump wavelengths (task brief: 10-30 cm)."
    )
    grass_undulation_rms_m: float = Field(
        0.01, ge=0.0, description="Field unevenness at 1-4 m wavelengths (est.)."
    )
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
    plank_width_m: float = Field(0.145, gt=0.0, description="Deck board width (est.).")
    seam_depth_m: float = Field(
        0.003, ge=0.0, description="Seam depth, one cell wide: real 5-8 mm gaps (est.)."
    )
    plank_height_std_m: float = Field(0.0015, ge=0.0, description="Board-to-board step (est.).")
    deck_camber_m: float = Field(
        0.03, ge=0.0, description="Deck camber rise over the terrain's y extent (est.)."
    )
    plate_dent_m: float = Field(
        0.002, ge=0.0, description="Plate distortion between frames ~0.5 m apart (est.)."
    )


@dataclass(frozen=True)
class ContactParams:
    """Recommended MuJoCo contact values for a terrain geom, with the reason."""

    friction: tuple[float, float, float]  # sliding, torsional, rolling (MuJoCo order)
    solref: tuple[float, float]  # timeconst (s), dampratio
    solimp: tuple[float, float, float]  # dmin, dmax, width (m)
    reason: str


# Static sink of a resting body ~ (1-d)/d * g * dmax^2 * timeconst^2 (MuJoCo's spring
# k = 1/(dmax^2 timeconst^2 dampratio^2)); MuJoCo default (0.02 s, 0.9-0.95) sinks ~0.2 mm.
CONTACT: dict[str, ContactParams] = {
    "flat": ContactParams(
        (0.8, 0.005, 0.0001), (0.02, 1.0), (0.9, 0.95, 0.001), "hard floor, printed feet ~0.8"
    ),
    "grass": ContactParams(
        (1.0, 0.01, 0.0005),
        (0.05, 1.0),
        (0.8, 0.95, 0.01),
        "turf: feet dig in -> high traction; soft: ~5 mm static sink",
    ),
    "coastal_mats": ContactParams(
        (0.9, 0.01, 0.0002),
        (0.03, 1.0),
        (0.85, 0.95, 0.005),
        "rubber mats (0.8-1.0); slightly soft on sand, ~1.5 mm sink; sand between ~0.6",
    ),
    "pontoon": ContactParams(
        (0.6, 0.005, 0.0001),
        (0.02, 1.0),
        (0.9, 0.95, 0.001),
        "wet wood/composite boards ~0.5-0.6, hard",
    ),
    "ship_deck": ContactParams(
        (0.7, 0.005, 0.0001),
        (0.02, 1.0),
        (0.9, 0.95, 0.001),
        "painted steel with non-skid: 0.6-0.8 (task brief), hard",
    ),
}


@dataclass(frozen=True, eq=False)
class Heightfield:
    """Terrain heights on a regular grid centred at the origin of the terrain frame."""

    kind: str
    heights: np.ndarray  # (nrow, ncol) metres; row index ~ y, column index ~ x
    cell_m: float
    contact: ContactParams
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


def _band_noise(
    shape: tuple[int, int], cell: float, band: tuple[float, float], rms: float, rng
) -> np.ndarray:
    """Gaussian noise with wavelengths in band (m), scaled to the given RMS."""
    if rms <= 0.0:
        return np.zeros(shape)
    white = rng.standard_normal(shape)
    ky = np.fft.fftfreq(shape[0], d=cell)
    kx = np.fft.rfftfreq(shape[1], d=cell)
    k = np.hypot(ky[:, None], kx[None, :])
    lo, hi = 1.0 / band[1], 1.0 / band[0]
    mask = (k >= lo) & (k <= hi)
    field = np.fft.irfft2(np.fft.rfft2(white) * mask, s=shape)
    std = field.std()
    return field * (rms / std) if std > 0 else field


def _grid(params: TerrainParams) -> tuple[np.ndarray, np.ndarray]:
    ncol = int(round(params.size_m[0] / params.cell_m)) + 1
    nrow = int(round(params.size_m[1] / params.cell_m)) + 1
    x = -params.size_m[0] / 2 + params.cell_m * np.arange(ncol)
    y = -params.size_m[1] / 2 + params.cell_m * np.arange(nrow)
    return np.meshgrid(x, y)


def _grass(p: TerrainParams, xx: np.ndarray, rng) -> np.ndarray:
    bumps = _band_noise(xx.shape, p.cell_m, p.grass_wavelength_m, p.grass_bump_rms_m, rng)
    undulation = _band_noise(xx.shape, p.cell_m, (1.0, 4.0), p.grass_undulation_rms_m, rng)
    return bumps + undulation


def _mats(p: TerrainParams, xx: np.ndarray, yy: np.ndarray, rng) -> np.ndarray:
    sand = _band_noise(xx.shape, p.cell_m, (0.3, 3.0), p.sand_rms_m, rng)
    sand += _band_noise(xx.shape, p.cell_m, (0.04, 0.15), 0.003, rng)  # footprints, ripples
    heights = sand.copy()
    labels = np.zeros(xx.shape, dtype=np.uint8)
    pitch_x = p.mat_size_m[0] + np.mean(p.mat_gap_m)
    pitch_y = p.mat_size_m[1] + np.mean(p.mat_gap_m)
    # Random grid offset: the target is not always at the same place on a mat.
    x0 = -p.size_m[0] / 2 - rng.uniform(0.0, pitch_x)
    y0 = -p.size_m[1] / 2 - rng.uniform(0.0, pitch_y)
    nx = int(np.ceil((p.size_m[0] + pitch_x) / pitch_x)) + 1
    ny = int(np.ceil((p.size_m[1] + pitch_y) / pitch_y)) + 1
    tilt_max = np.deg2rad(p.mat_tilt_deg)
    y_start = y0
    for _j in range(ny):
        x_start = x0
        gap_y = rng.uniform(*p.mat_gap_m)
        for _i in range(nx):
            gap_x = rng.uniform(*p.mat_gap_m)
            inside = (
                (xx >= x_start)
                & (xx < x_start + p.mat_size_m[0])
                & (yy >= y_start)
                & (yy < y_start + p.mat_size_m[1])
            )
            if inside.any():
                # The mat lies on the sand's best-fit plane, plus a random extra tilt.
                a = np.column_stack([xx[inside], yy[inside], np.ones(inside.sum())])
                coef, *_ = np.linalg.lstsq(a, sand[inside], rcond=None)
                tilt = rng.uniform(0.0, tilt_max)
                direction = rng.uniform(0.0, 2 * np.pi)
                cx, cy = x_start + p.mat_size_m[0] / 2, y_start + p.mat_size_m[1] / 2
                plane = a @ coef + np.tan(tilt) * (
                    (xx[inside] - cx) * np.cos(direction) + (yy[inside] - cy) * np.sin(direction)
                )
                heights[inside] = plane + p.mat_thickness_m
                labels[inside] = 1
            x_start += p.mat_size_m[0] + gap_x
        y_start += p.mat_size_m[1] + gap_y
    return heights, labels


def _pontoon(p: TerrainParams, yy: np.ndarray, rng) -> np.ndarray:
    # Boards run along x; seams every plank width in y.
    board = np.floor((yy + p.size_m[1] / 2) / p.plank_width_m).astype(int)
    steps = rng.normal(0.0, p.plank_height_std_m, board.max() + 1)
    heights = steps[board]
    pos_in_board = (yy + p.size_m[1] / 2) - board * p.plank_width_m
    heights = heights - p.seam_depth_m * (pos_in_board < p.cell_m * 0.999)
    return heights


def _ship_deck(p: TerrainParams, xx: np.ndarray, yy: np.ndarray, rng) -> np.ndarray:
    half_y = p.size_m[1] / 2
    camber = p.deck_camber_m * (1.0 - (yy / half_y) ** 2)
    phase = rng.uniform(0.0, 2 * np.pi, 2)
    dents = -p.plate_dent_m * (
        0.5
        - 0.5 * np.cos(2 * np.pi * xx / 0.5 + phase[0]) * np.cos(2 * np.pi * yy / 0.6 + phase[1])
    )
    return camber + dents


def make_terrain(params: TerrainParams, rng: np.random.Generator | int) -> Heightfield:
    """Build the heightfield of params.kind from the seed (same seed -> same terrain)."""
    rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    xx, yy = _grid(params)
    labels = None
    if params.kind == "flat":
        heights = np.zeros(xx.shape)
    elif params.kind == "grass":
        heights = _grass(params, xx, rng)
    elif params.kind == "coastal_mats":
        heights, labels = _mats(params, xx, yy, rng)
    elif params.kind == "pontoon":
        heights = _pontoon(params, yy, rng)
    else:
        heights = _ship_deck(params, xx, yy, rng)
    # Mean level of the work area (within 1.5 m of the target) at z = 0.
    near = np.hypot(xx, yy) < 1.5
    heights = heights - np.median(heights[near])
    return Heightfield(params.kind, heights, params.cell_m, CONTACT[params.kind], labels)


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
    return Heightfield(hf.kind, heights, hf.cell_m, hf.contact, labels)


def footprint_corners(
    x: float, y: float, yaw: float, length_m: float, width_m: float
) -> np.ndarray:
    """Corners (4, 2) of a rectangle centred at (x, y), long side along yaw (CCW order)."""
    hl, hw = length_m / 2, width_m / 2
    local = np.array([[hl, hw], [-hl, hw], [-hl, -hw], [hl, -hw]])
    c, s = np.cos(yaw), np.sin(yaw)
    return local @ np.array([[c, s], [-s, c]]) + np.array([x, y])


def resting_tilt_rad(
    hf: Heightfield,
    x: float,
    y: float,
    yaw: float,
    length_m: float = 0.39,
    width_m: float = 0.41,
    samples: int = 25,
) -> float:
    """Tilt of a rigid flat plate (the robot's open footprint) set down centred at (x, y).

    The plate rests on the upper convex hull of the terrain under it; the hull facet above
    the centre is the resting plane. A quasi-static estimate for choosing bump sizes; the
    legged robot in MuJoCo is the real test.
    """
    u = np.linspace(-length_m / 2, length_m / 2, samples)
    v = np.linspace(-width_m / 2, width_m / 2, samples)
    uu, vv = np.meshgrid(u, v)
    c, s = np.cos(yaw), np.sin(yaw)
    px = x + c * uu - s * vv
    py = y + s * uu + c * vv
    pz = hf.height_at(px, py)
    pts = np.column_stack([px.ravel(), py.ravel(), pz.ravel()])
    if np.ptp(pts[:, 2]) < 1e-9:
        return 0.0
    try:
        hull = ConvexHull(pts)
    except QhullError:
        # All points in one plane (e.g. one flat, tilted mat): the plate rests on that plane.
        a = np.column_stack([pts[:, 0], pts[:, 1], np.ones(len(pts))])
        (gx, gy, _), *_ = np.linalg.lstsq(a, pts[:, 2], rcond=None)
        return float(np.arctan(np.hypot(gx, gy)))

    # The hull's upper surface at (x, y) is the lowest of the upper facets' planes there.
    best_z, best_normal = np.inf, np.array([0.0, 0.0, 1.0])
    for eq in hull.equations:  # n . p + d = 0, n outward
        n, d = eq[:3], eq[3]
        if n[2] <= 1e-9:
            continue  # not an upper facet
        z_at_centre = -(d + n[0] * x + n[1] * y) / n[2]
        if z_at_centre < best_z - 1e-12:
            best_z, best_normal = z_at_centre, n
    return float(np.arccos(np.clip(best_normal[2] / np.linalg.norm(best_normal), -1.0, 1.0)))
