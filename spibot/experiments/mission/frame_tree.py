"""The log's frame tree, read from MuJoCo: named bodies' poses relative to their parents.

world -> deck -> target, world -> drone -> camera, world -> robot -> <leg>_coxa ->
<leg>_femur. Each body's pose is `data.xpos` / `data.xquat` (world, w-first); a link is the
child's pose in its parent's frame. A scene without a `deck` body (still terrain) gets the
identity for world -> deck. `camera` is the optical frame of the drone's camera (z forward,
x right, y down: Foxglove's convention; MuJoCo's camera looks along its -z with y up), fixed
on the drone body. The relative poses are computed for all frames at once (numpy).
Reading the tree is a pure read of `data` (no mj_forward): it never changes the mission.
"""

from __future__ import annotations

import mujoco
import numpy as np

from spibot.core.leg_geometry import LEG_NAMES
from spibot.logs.foxglove_msgs import WORLD_FRAME
from spibot.logs.tf_topic import FrameLink

CAMERA_FRAME = "camera"
CAMERA_NAME = "drone_cam"
# (frame, parent frame, MuJoCo body), parents first.
BODY_FRAMES: tuple[tuple[str, str, str], ...] = (
    ("deck", WORLD_FRAME, "deck"),
    ("target", "deck", "target"),
    ("drone", WORLD_FRAME, "drone"),
    ("robot", WORLD_FRAME, "spibot"),
    *(
        link
        for leg in LEG_NAMES
        for link in (
            (f"{leg}_coxa", "robot", f"{leg}_coxa"),
            (f"{leg}_femur", f"{leg}_coxa", f"{leg}_femur"),
        )
    ),
)
# MuJoCo camera axes -> optical axes: x stays, y and z flip (half a turn about x).
_OPTICAL_WXYZ = np.array([0.0, 1.0, 0.0, 0.0])


def _body_id(model: mujoco.MjModel, name: str) -> int:
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)


# a (x) b = L(a) @ b for w-first quaternions: L(a)[i, j] = SIGN[i, j] * a[INDEX[i, j]]
_INDEX = np.array([[0, 1, 2, 3], [1, 0, 3, 2], [2, 3, 0, 1], [3, 2, 1, 0]])
_SIGN = np.array([[1.0, -1, -1, -1], [1, 1, -1, 1], [1, 1, 1, -1], [1, -1, 1, 1]])
_CONJUGATE = np.array([1.0, -1.0, -1.0, -1.0])


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise Hamilton products a (x) b of (n, 4) w-first quaternions."""
    return np.einsum("nij,nj->ni", a[:, _INDEX] * _SIGN, b)


def relative_poses(
    parent_xyz: np.ndarray,
    parent_mat: np.ndarray,
    parent_wxyz: np.ndarray,
    xyz: np.ndarray,
    wxyz: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Children's poses given in world coordinates, in their parents' frames (row-wise).

    `parent_mat`: the parents' rotation matrices (n, 3, 3), the same rotations as
    `parent_wxyz` (MuJoCo keeps both: xmat and xquat).
    """
    local_xyz = np.einsum("nji,nj->ni", parent_mat, xyz - parent_xyz)
    return local_xyz, quat_multiply(parent_wxyz * _CONJUGATE, wxyz)


def _camera_link(model: mujoco.MjModel) -> FrameLink | None:
    """drone -> camera: fixed (the camera rides on the drone body), as the optical frame."""
    cid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, CAMERA_NAME)
    if cid < 0 or model.cam_bodyid[cid] != _body_id(model, "drone"):
        return None
    wxyz = quat_multiply(model.cam_quat[cid][None], _OPTICAL_WXYZ[None])[0]
    return ("drone", CAMERA_FRAME, model.cam_pos[cid].tolist(), wxyz.tolist())


class FrameTree:
    """The frames of one model; `links(data)` gives the tree now, `frame_of_body` the names."""

    def __init__(self, model: mujoco.MjModel) -> None:
        frames = [
            (frame, parent, _body_id(model, body))
            for frame, parent, body in BODY_FRAMES
            if body == "deck" or _body_id(model, body) >= 0
        ]
        self.frame_of_body = {bid: frame for frame, _, bid in frames if bid >= 0}
        self.frame_of_body[0] = WORLD_FRAME
        # Row 0 of the pose table is the world; a missing body (no deck) stands at the world.
        self._bodies = np.array([0] + [max(bid, 0) for _, _, bid in frames])
        names = [WORLD_FRAME] + [frame for frame, _, _ in frames]
        self.names = names[1:]
        self.parent_names = [parent for _, parent, _ in frames]
        self._parent_rows = np.array([names.index(p) for p in self.parent_names])
        self._camera_link = _camera_link(model)

    def world_poses(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(xyz (n, 3), rotation matrices (n, 3, 3), wxyz (n, 4)) in the world: row 0 the
        world, then `names` in order."""
        bodies = self._bodies
        return data.xpos[bodies], data.xmat[bodies].reshape(-1, 3, 3), data.xquat[bodies]

    def links(self, data: mujoco.MjData) -> list[FrameLink]:
        """(parent, child, xyz, wxyz) of every frame in its parent, now."""
        xyz, mats, wxyz = self.world_poses(data)
        rows = self._parent_rows
        local_xyz, local_wxyz = relative_poses(xyz[rows], mats[rows], wxyz[rows], xyz[1:], wxyz[1:])
        links: list[FrameLink] = list(
            zip(self.parent_names, self.names, local_xyz.tolist(), local_wxyz.tolist(), strict=True)
        )
        if self._camera_link is not None:
            links.append(self._camera_link)
        return links
