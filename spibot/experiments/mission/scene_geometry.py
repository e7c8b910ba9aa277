"""Foxglove scene entities from the MuJoCo model: one per body of the frame tree, and the ground.

Every geom of the robot, its legs, the case and the drone becomes a primitive in its body's
frame (box -> cube, sphere/ellipsoid -> sphere, cylinder -> cylinder, capsule -> cylinder +
two spheres), coloured like the model (material colour if it has one). Entities are
frame-locked: they move with `/tf` and need no update of their own. The ground: each height
field as a triangle mesh (subsampled to at most `MAX_TERRAIN_VERTICES` a side, shaded by
height) in its body's frame (`deck` on a moving deck, `world` otherwise), planes as thin
10 m squares. The primitives are built once per model; `entities(stamp)` only stamps them.
"""

from __future__ import annotations

from collections import defaultdict

import mujoco
import numpy as np
from foxglove.messages import (
    CubePrimitive,
    CylinderPrimitive,
    SceneEntity,
    SpherePrimitive,
    Timestamp,
    TriangleListPrimitive,
)

from spibot.experiments.mission.frame_tree import FrameTree
from spibot.logs.foxglove_msgs import color, point3, pose, vector3

MAX_TERRAIN_VERTICES = 96  # per side: ~18k triangles, sent once
PLANE_SIZE_M = 10.0
GEOM = mujoco.mjtGeom


def geom_rgba(model: mujoco.MjModel, g: int) -> np.ndarray:
    """The colour MuJoCo draws the geom with (its material's, if it has one)."""
    mat = model.geom_matid[g]
    return model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[g]


def _capsule(
    xyz: np.ndarray, wxyz: np.ndarray, size: np.ndarray, rgba: np.ndarray
) -> dict[str, list]:
    radius, half = float(size[0]), float(size[1])
    axis = np.empty(3)
    mujoco.mju_rotVecQuat(axis, np.array([0.0, 0.0, half]), wxyz)
    ball = vector3([2 * radius] * 3)
    return {
        "cylinders": [
            CylinderPrimitive(
                pose=pose(xyz, wxyz),
                size=vector3([2 * radius, 2 * radius, 2 * half]),
                bottom_scale=1.0,
                top_scale=1.0,
                color=color(rgba),
            )
        ],
        "spheres": [
            SpherePrimitive(pose=pose(xyz + sign * axis, wxyz), size=ball, color=color(rgba))
            for sign in (1.0, -1.0)
        ],
    }


def geom_primitives(model: mujoco.MjModel, g: int) -> dict[str, list]:
    """The primitives of one geom in its body's frame, by SceneEntity field ({} if none)."""
    kind, size, rgba = model.geom_type[g], model.geom_size[g], geom_rgba(model, g)
    xyz, wxyz = model.geom_pos[g], model.geom_quat[g]
    if rgba[3] <= 0:
        return {}
    if kind == GEOM.mjGEOM_BOX:
        cube = CubePrimitive(pose=pose(xyz, wxyz), size=vector3(2 * size), color=color(rgba))
        return {"cubes": [cube]}
    if kind in (GEOM.mjGEOM_SPHERE, GEOM.mjGEOM_ELLIPSOID):
        extent = 2 * (size if kind == GEOM.mjGEOM_ELLIPSOID else np.full(3, size[0]))
        ball = SpherePrimitive(pose=pose(xyz, wxyz), size=vector3(extent), color=color(rgba))
        return {"spheres": [ball]}
    if kind == GEOM.mjGEOM_CYLINDER:
        r, half = 2 * size[0], 2 * size[1]
        cylinder = CylinderPrimitive(
            pose=pose(xyz, wxyz),
            size=vector3([r, r, half]),
            bottom_scale=1.0,
            top_scale=1.0,
            color=color(rgba),
        )
        return {"cylinders": [cylinder]}
    if kind == GEOM.mjGEOM_CAPSULE:
        return _capsule(xyz, wxyz, size, rgba)
    if kind == GEOM.mjGEOM_PLANE:
        square = vector3([PLANE_SIZE_M, PLANE_SIZE_M, 0.002])
        return {"cubes": [CubePrimitive(pose=pose(xyz, wxyz), size=square, color=color(rgba))]}
    if kind == GEOM.mjGEOM_HFIELD:
        return {"triangles": [heightfield_mesh(model, g)]}
    return {}


def heightfield_mesh(model: mujoco.MjModel, g: int) -> TriangleListPrimitive:
    """The height field of geom g as an indexed triangle mesh in its body's frame."""
    h = model.geom_dataid[g]
    nrow, ncol = int(model.hfield_nrow[h]), int(model.hfield_ncol[h])
    rx, ry, ez, _base = model.hfield_size[h]
    adr = model.hfield_adr[h]
    heights = model.hfield_data[adr : adr + nrow * ncol].reshape(nrow, ncol)
    stride = max(1, int(np.ceil(max(nrow, ncol) / MAX_TERRAIN_VERTICES)))
    rows, cols = np.arange(0, nrow, stride), np.arange(0, ncol, stride)
    sub = heights[np.ix_(rows, cols)]
    xs = -rx + 2 * rx * cols / max(ncol - 1, 1)
    ys = -ry + 2 * ry * rows / max(nrow - 1, 1)
    gx, gy = np.meshgrid(xs, ys)
    vertices = np.stack([gx, gy, ez * sub], axis=-1).reshape(-1, 3)
    n_r, n_c = len(rows), len(cols)
    corner = (np.arange(n_r - 1)[:, None] * n_c + np.arange(n_c - 1)[None, :]).ravel()
    quads = np.stack([corner, corner + 1, corner + n_c, corner + 1, corner + n_c + 1, corner + n_c])
    rgba = geom_rgba(model, g)
    shade = 0.75 + 0.25 * sub.ravel()  # lighter higher up: relief visible without lighting
    colors = [color((rgba[0] * s, rgba[1] * s, rgba[2] * s, 1.0)) for s in shade]
    return TriangleListPrimitive(
        pose=pose(model.geom_pos[g], model.geom_quat[g]),
        points=[point3(v) for v in vertices],
        colors=colors,
        indices=quads.T.ravel().tolist(),
    )


class SceneModel:
    """The static primitives of a model, grouped into one entity per frame."""

    def __init__(self, model: mujoco.MjModel, tree: FrameTree) -> None:
        bodies: dict[str, dict[str, list]] = defaultdict(lambda: defaultdict(list))
        ground: dict[str, dict[str, list]] = defaultdict(lambda: defaultdict(list))
        for g in range(model.ngeom):
            frame = tree.frame_of_body.get(int(model.geom_bodyid[g]))
            if frame is None:
                continue
            is_ground = model.geom_type[g] in (GEOM.mjGEOM_HFIELD, GEOM.mjGEOM_PLANE)
            target = ground if is_ground or frame in ("world", "deck") else bodies
            for field, primitives in geom_primitives(model, g).items():
                target[frame][field] += primitives
        self._bodies = {frame: dict(fields) for frame, fields in bodies.items()}
        self._ground = {frame: dict(fields) for frame, fields in ground.items()}

    @staticmethod
    def _entities(groups: dict[str, dict[str, list]], stamp: Timestamp) -> list[SceneEntity]:
        return [
            SceneEntity(timestamp=stamp, frame_id=frame, id=frame, frame_locked=True, **fields)
            for frame, fields in groups.items()
        ]

    def body_entities(self, stamp: Timestamp) -> list[SceneEntity]:
        """Robot body, legs, case and drone: one entity per frame."""
        return self._entities(self._bodies, stamp)

    def ground_entities(self, stamp: Timestamp) -> list[SceneEntity]:
        """The terrain and the floor, ids `ground_<frame>`."""
        return [
            SceneEntity(
                timestamp=stamp, frame_id=frame, id=f"ground_{frame}", frame_locked=True, **fields
            )
            for frame, fields in self._ground.items()
        ]
