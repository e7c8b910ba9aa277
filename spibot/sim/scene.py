"""MuJoCo scenes by name, to load or to export: the robot bench and the world's scenarios.

The bench (`flat`) is the robot on a plain plane with the mission parts placed by
`SceneOptions`: no terrain, nothing random; gait, grasp and servo tests and `spibot walk
--terrain flat` use it. Every other name is a scenario of `spibot.world.scenarios`, described
(`spibot.world.description`) and compiled (`spibot.sim.compile`) for one seed exactly as a
mission's SimWorld builds it; `export-model --scenario flat` writes the bench.

    model = load_model("flat", options={"with_target": False})      # in memory
    export_scene("pontoon", seed=3, out=Path("runs/pontoon.xml"))    # robot file, PNGs beside
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from spibot.config import ConfigError
from spibot.core import leg_geometry as geo
from spibot.sim.compile import compile_world
from spibot.sim.scene_parts import SceneFiles, SceneOptions, SceneParts, compose_scene_xml
from spibot.sim.winch import SimWinchParams
from spibot.world.description import describe_world
from spibot.world.scenarios import sample_episode
from spibot.world.scenarios import scenario_names as world_scenario_names

BENCH_SCENES: tuple[str, ...] = ("flat",)
# Body-origin height when standing on flat ground in the zero (open) posture, plus 2 mm drop.
ROBOT_START_Z = float(-geo.LIFT_AXIS_Z + geo.TIBIA_LENGTH + geo.FOOT_RADIUS + 0.002)


def bench_scene_names() -> tuple[str, ...]:
    """Names of the robot-bench scenes (plain floor, no terrain)."""
    return BENCH_SCENES


def all_scenario_names() -> tuple[str, ...]:
    """Every name export_scene accepts: the bench scenes and the world's scenarios."""
    return tuple(sorted(set(BENCH_SCENES) | set(world_scenario_names())))


def _bench_floor() -> SceneParts:
    return SceneParts(
        assets=[
            '<texture name="grid" type="2d" builtin="checker" width="512" height="512" '
            'rgb1="0.32 0.34 0.36" rgb2="0.42 0.44 0.46"/>',
            '<material name="grid" texture="grid" texrepeat="8 8" reflectance="0.05"/>',
        ],
        # Deck/concrete: friction 0.8 (the rubber feet's 0.9 wins in foot contacts).
        worldbody=[
            '<geom name="floor" type="plane" size="0 0 0.05" material="grid" '
            'friction="0.8 0.005 0.0001"/>'
        ],
    )


def build_scene_xml(
    scenario: str, seed: int = 0, options: SceneOptions | dict | None = None
) -> str:
    """A bench scene's MJCF text; it includes `spibot.xml`, which must sit beside it (or in assets).

    seed is accepted for symmetry with the world's scenarios; the bench has nothing random.
    """
    del seed
    if scenario not in BENCH_SCENES:
        raise ConfigError(
            f"unknown scenario {scenario!r}; valid scenarios: {', '.join(all_scenario_names())}"
        )
    if options is None:
        options = SceneOptions()
    elif isinstance(options, dict):
        options = SceneOptions.model_validate(options)
    return compose_scene_xml(scenario, _bench_floor(), options)


def load_model(
    scenario: str, seed: int = 0, options: SceneOptions | dict | None = None
) -> mujoco.MjModel:
    """Compile a bench scene in memory (no files written)."""
    return SceneFiles(build_scene_xml(scenario, seed, options)).load_model()


def world_scene(scenario: str, seed: int) -> SceneFiles:
    """The world's scene of (scenario, seed) as a mission starts it: the robot stowed."""
    spec = sample_episode(scenario, seed)  # ConfigError for unknown names
    return compile_world(describe_world(spec), SimWinchParams().stowed_length_m)


def export_scene(
    scenario: str, seed: int = 0, out: Path = Path("scene.xml"), options: SceneOptions | None = None
) -> Path:
    """Write the scene to `out` (a .xml path, or a directory) with the robot file and PNGs beside.

    Bench scenes (or any scene given options) come from build_scene_xml, the others from the
    world's scenarios (terrain file beside). Unknown names raise ConfigError before any write.
    """
    out = Path(out)
    path = out if out.suffix == ".xml" else out / f"{scenario}.xml"
    if scenario not in BENCH_SCENES and options is None:
        scene = world_scene(scenario, seed)
    else:
        scene = SceneFiles(build_scene_xml(scenario, seed, options))
    return scene.write(path)


def place_robot(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    x: float = 0.0,
    y: float = 0.0,
    yaw: float = 0.0,
    z: float | None = None,
) -> None:
    """Put the robot's root at (x, y, z) with heading yaw; z defaults to standing on flat ground."""
    adr = model.jnt_qposadr[model.joint("spibot_root").id]
    data.qpos[adr : adr + 3] = (x, y, ROBOT_START_Z if z is None else z)
    data.qpos[adr + 3 : adr + 7] = (np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2))
    dof = model.jnt_dofadr[model.joint("spibot_root").id]
    data.qvel[dof : dof + 6] = 0.0
    mujoco.mj_forward(model, data)
