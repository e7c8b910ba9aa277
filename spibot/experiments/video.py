"""Mission video: the drone's downward camera beside a side view, MuJoCo offscreen (EGL)."""

from __future__ import annotations

from pathlib import Path

import imageio.v2 as imageio
import mujoco
import numpy as np

from spibot.sim.world import SimWorld


class MissionVideo:
    """Collects frames during a mission (call `capture(world)`), then `save(path)`."""

    def __init__(self, width: int = 480, height: int = 360, fps: float = 10.0) -> None:
        self.width, self.height, self.fps = width, height, fps
        self.frames: list[np.ndarray] = []
        self._renderer: mujoco.Renderer | None = None
        self._side = mujoco.MjvCamera()

    def capture(self, world: SimWorld) -> None:
        if self._renderer is None:
            self._renderer = mujoco.Renderer(world.model, self.height, self.width)
        r = self._renderer
        r.update_scene(world.data, camera="drone_cam")
        top = r.render().copy()
        robot = world.data.xpos[world.model.body("spibot").id]
        target = world.data.xpos[world.model.body("target").id]
        self._side.lookat[:] = (robot + target) / 2 + np.array([0.0, 0.0, 0.3])
        self._side.distance = 2.6
        self._side.azimuth = 135.0
        self._side.elevation = -18.0
        r.update_scene(world.data, camera=self._side)
        side = r.render().copy()
        self.frames.append(np.hstack([top, side]))

    def save(self, path: Path) -> Path:
        with imageio.get_writer(path, fps=self.fps, codec="libx264", quality=7) as writer:
            for frame in self.frames:
                writer.append_data(frame)
        if self._renderer is not None:
            self._renderer.close()
        return path
