"""The MuJoCo model of one episode rebuilt for pictures, and a logged or live state shown on it.

The model is compiled from the same `EpisodeSpec` as the mission's `SimWorld` (same
description, same MJCF, same bodies, joints and mocap bodies in the same order), so a
`/sim/state` of that mission sets it exactly: after `mj_forward` every body is where the
mission had it. One thing differs, for speed only: the terrain heightfield is resampled to at
most `RENDER_TERRAIN_CELLS` samples a side (5 m at 4 cm instead of 1 cm). Offscreen rendering
here is software (llvmpipe), whose cost is the heightfield's half a million triangles: a
full-resolution frame takes ~0.4 s, a resampled one ~0.04 s. Heightfield data is not part of
the kinematics, so body poses are unaffected; contacts computed by `mj_forward` on the
resampled terrain are never used.
"""

from __future__ import annotations

import struct

import mujoco
import numpy as np

from spibot.experiments.replay.state import SimState
from spibot.sim.compile import compile_world, terrain_file
from spibot.sim.scene_parts import SceneFiles
from spibot.sim.winch import SimWinchParams
from spibot.sim.world import SimWorld
from spibot.world.description import describe_world
from spibot.world.scenarios import EpisodeSpec, sample_episode

RENDER_TERRAIN_CELLS = 126  # samples per side of the drawn terrain (4 cm on the 5 m terrains)
SHADOW_MAP_SIZE = 1024  # MuJoCo's default 4096 costs ~5x more in software rendering
OFFSCREEN_SAMPLES = 0  # no multisampling: it doubles the software rendering time


def resample_heightfield(hfield_bin: bytes, max_samples: int) -> bytes:
    """A MuJoCo binary hfield (int32 nrow, ncol, float32 data) with at most `max_samples` a side.

    Samples are picked on an even grid that keeps both edges, so the terrain keeps its extent.
    """
    nrow, ncol = struct.unpack("<ii", hfield_bin[:8])
    heights = np.frombuffer(hfield_bin[8:], dtype="<f4").reshape(nrow, ncol)
    rows = np.linspace(0, nrow - 1, min(nrow, max_samples)).round().astype(int)
    cols = np.linspace(0, ncol - 1, min(ncol, max_samples)).round().astype(int)
    coarse = np.ascontiguousarray(heights[np.ix_(rows, cols)])
    return struct.pack("<ii", len(rows), len(cols)) + coarse.astype("<f4").tobytes()


def render_model(
    spec: EpisodeSpec,
    stowed_length_m: float | None = None,
    terrain_samples: int | None = RENDER_TERRAIN_CELLS,
) -> mujoco.MjModel:
    """The episode's model as SimWorld compiles it, with the terrain resampled for drawing.

    `terrain_samples` None: the mission's own terrain and MuJoCo's render quality (a viewer
    on a real GPU).
    """
    if stowed_length_m is None:
        stowed_length_m = SimWinchParams().stowed_length_m
    description = describe_world(spec)
    scene = compile_world(description, stowed_length_m)
    if terrain_samples is None:
        return scene.load_model()
    files = dict(scene.files)
    name = terrain_file(description)
    files[name] = resample_heightfield(files[name], terrain_samples)
    model = SceneFiles(scene.xml, files).load_model()
    model.vis.quality.shadowsize = SHADOW_MAP_SIZE
    model.vis.quality.offsamples = OFFSCREEN_SAMPLES
    return model


class ReplayScene:
    """A picture model of one episode and its data; `show(state)` poses every body."""

    def __init__(
        self,
        spec: EpisodeSpec,
        stowed_length_m: float | None = None,
        terrain_samples: int | None = RENDER_TERRAIN_CELLS,
    ) -> None:
        self.spec = spec
        self.model = render_model(spec, stowed_length_m, terrain_samples)
        self.data = mujoco.MjData(self.model)
        mujoco.mj_forward(self.model, self.data)

    @classmethod
    def for_mission(
        cls, scenario: str, seed: int, terrain_samples: int | None = RENDER_TERRAIN_CELLS
    ) -> ReplayScene:
        """The scene of a logged mission (ConfigError for an unknown scenario)."""
        return cls(sample_episode(scenario, seed), terrain_samples=terrain_samples)

    @classmethod
    def for_world(cls, world: SimWorld) -> ReplayScene:
        """The scene of a live mission's world, to copy its state into at every frame."""
        return cls(world.spec, world.p.winch.stowed_length_m)

    def show(self, state: SimState) -> None:
        """Set the state and run mj_forward (ValueError if it belongs to another model)."""
        state.apply(self.model, self.data)

    def show_world(self, world: SimWorld) -> None:
        """Copy the live world's state (never touching its data)."""
        self.show(SimState.of_data(world.data))

    def body_position(self, name: str) -> np.ndarray:
        """World position of a body's frame after the last `show` (a copy)."""
        return self.data.xpos[self.model.body(name).id].copy()
