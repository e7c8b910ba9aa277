"""Pictures of a posed scene: the drone's downward camera, a side view, or both side by side.

One `mujoco.Renderer` (one offscreen GL context) serves every frame and both views; with
"both" the frame is split in two halves of the same size, the drone camera on the left. The
side view follows the robot and the case: it looks at the point between them, from farther
away the farther apart they are (a robot hanging under the drone and a case on the ground
both stay in the picture).
"""

from __future__ import annotations

import mujoco
import numpy as np

VIEWS = ("both", "drone", "side")
DRONE_CAMERA = "drone_cam"
SIDE_AZIMUTH_DEG = 135.0
SIDE_ELEVATION_DEG = -18.0
SIDE_MIN_DISTANCE_M = 2.2
SIDE_MAX_DISTANCE_M = 9.0
SIDE_DISTANCE_PER_M = 1.3  # extra camera distance per metre between robot and case


class SceneRenderer:
    """Renders `view` of a model's data into frames of `width` x `height` RGB pixels."""

    def __init__(self, model: mujoco.MjModel, width: int, height: int, view: str = "both") -> None:
        if view not in VIEWS:
            raise ValueError(f"view must be one of {', '.join(VIEWS)}, not {view!r}")
        self.model, self.width, self.height, self.view = model, width, height, view
        self.view_width = width // 2 if view == "both" else width
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.view_width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, height)
        self._renderer = mujoco.Renderer(model, height, self.view_width)
        self._side = mujoco.MjvCamera()
        self._side.azimuth = SIDE_AZIMUTH_DEG
        self._side.elevation = SIDE_ELEVATION_DEG
        self.last_drone_view: np.ndarray | None = None  # the drone camera's part of a frame
        self._robot = model.body("spibot").id
        self._target = model.body("target").id

    def render(self, data: mujoco.MjData) -> np.ndarray:
        """A new (height, width, 3) uint8 frame of the data as it is (call mj_forward first)."""
        self.last_drone_view = None
        if self.view == "drone":
            self.last_drone_view = self._draw(data, DRONE_CAMERA)
            return self.last_drone_view
        if self.view == "side":
            return self._draw(data, self._follow(data))
        frame = np.empty((self.height, self.width, 3), dtype=np.uint8)
        self.last_drone_view = self._draw(data, DRONE_CAMERA)
        frame[:, : self.view_width] = self.last_drone_view
        frame[:, self.view_width :] = self._draw(data, self._follow(data))
        return frame

    def _draw(self, data: mujoco.MjData, camera: str | mujoco.MjvCamera) -> np.ndarray:
        self._renderer.update_scene(data, camera=camera)
        return self._renderer.render()

    def _follow(self, data: mujoco.MjData) -> mujoco.MjvCamera:
        robot, target = data.xpos[self._robot], data.xpos[self._target]
        self._side.lookat[:] = (robot + target) / 2 + np.array([0.0, 0.0, 0.2])
        separation = float(np.linalg.norm(robot - target))
        self._side.distance = float(
            np.clip(
                SIDE_MIN_DISTANCE_M + SIDE_DISTANCE_PER_M * separation,
                SIDE_MIN_DISTANCE_M,
                SIDE_MAX_DISTANCE_M,
            )
        )
        return self._side

    def close(self) -> None:
        """Free the GL context."""
        self._renderer.close()
