"""Rectangles set down on a terrain: their corners, how far a flat plate tilts, the highest point.

Used to size the uneven-landing rock (`resting_tilt_rad`), by the perception model
(`footprint_corners`, the robot's outline) and to drop the target case from just above the
terrain under it (`highest_point_under`).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from spibot.world.terrain.heightfield import Heightfield


def footprint_corners(
    x: float, y: float, yaw: float, length_m: float, width_m: float
) -> np.ndarray:
    """Corners (4, 2) of a rectangle centred at (x, y), long side along yaw (CCW order)."""
    hl, hw = length_m / 2, width_m / 2
    local = np.array([[hl, hw], [-hl, hw], [-hl, -hw], [hl, -hw]])
    c, s = np.cos(yaw), np.sin(yaw)
    return local @ np.array([[c, s], [-s, c]]) + np.array([x, y])


def highest_point_under(
    terrain: Heightfield, x: float, y: float, yaw: float, size_m: tuple[float, float]
) -> float:
    """Highest terrain point under a rotated L x W rectangle (sampled at half the grid step)."""
    length, width = size_m
    step = 0.005
    u = np.arange(-length / 2, length / 2 + step, step)
    v = np.arange(-width / 2, width / 2 + step, step)
    uu, vv = np.meshgrid(u, v)
    c, s = np.cos(yaw), np.sin(yaw)
    heights = terrain.height_at(x + c * uu - s * vv, y + s * uu + c * vv)
    return float(np.max(heights))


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
