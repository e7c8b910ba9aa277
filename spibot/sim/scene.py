"""MuJoCo scenes for SPIBOT: an extensible builder (one function per scenario) and export.

A scene = the robot file `assets/spibot/spibot.xml` (included, never copied into the XML) +
the scenario's ground + the parts every mission needs: the `target` (Pelican case, freejoint),
the hovering `drone` (mocap body with the `winch` site), the `tether` (spatial tendon winch ->
tether_anchor, limited to [0, L]: L is the paid-out line, changed at run time by the winch) and
the `tether_force` sensor (tendonlimitfrc = the wire tension, N).

    xml = build_scene_xml("flat", seed=0)
    model = load_model("flat", seed=0)            # in memory, assets from the package
    export_scene("flat", seed=0, out=Path("runs/flat.xml"))   # writes robot file + PNGs beside

New scenarios: write `def _my_ground(rng, options) -> SceneParts` and `register_scenario`.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from spibot.config import ConfigError
from spibot.core import leg_geometry as geo
from spibot.core.constants import PHYSICS_TIMESTEP_S

ASSET_DIR = Path(__file__).parent / "assets" / "spibot"
ROBOT_FILE = "spibot.xml"
# Body-origin height when standing on flat ground in the zero (open) posture, plus 2 mm drop.
ROBOT_START_Z = float(-geo.LIFT_AXIS_Z + geo.TIBIA_LENGTH + geo.FOOT_RADIUS + 0.002)


class SceneOptions(BaseModel):
    """Placement of the mission parts common to every scenario."""

    model_config = ConfigDict(extra="forbid")

    target_xy: tuple[float, float] = Field(
        (1.0, 0.0), description="Target centre on the ground, m (paper: robot set down ~1 m away)."
    )
    target_yaw_rad: float = Field(0.0, description="Target yaw; 0 = its 214 mm side along x.")
    target_size_m: tuple[float, float, float] = Field(
        (0.214, 0.172, 0.098), description="Pelican case L x W x H (paper: 21.4 x 17.2 x 9.8 cm)."
    )
    target_mass_kg: float = Field(1.0, gt=0, description="Pelican case mass (paper: ~1 kg).")
    target_friction: float = Field(
        0.6, gt=0, description="Polypropylene case shell; MuJoCo uses the larger of two geoms'."
    )
    drone_xy: tuple[float, float] = Field((0.0, 0.0), description="Drone hover point, m.")
    drone_altitude_m: float = Field(
        2.5, gt=0, description="Winch height (paper: drone hovers ~2.5 m above the surface)."
    )
    with_target: bool = Field(
        True, description="False leaves the case out (walking benchmarks: the robot alone)."
    )
    tether_length_m: float = Field(
        3.0, gt=0, description="Initial tendon upper limit L (line paid out); 3 m = slack."
    )


@dataclass
class SceneParts:
    """What a scenario adds to the common scene: XML fragments and the ground height."""

    assets: list[str] = field(default_factory=list)
    worldbody: list[str] = field(default_factory=list)
    top_level: list[str] = field(default_factory=list)  # e.g. extra <sensor>, <contact>
    ground_z: float = 0.0  # surface height under the robot and the target, m
    # Highest surface point under the case's footprint (None: ground_z). On uneven ground the
    # case must be dropped from above it: spawned at the centre's height, a foot over a raised
    # mat starts inside the heightfield, wedged by kilonewton side contacts for good.
    target_rest_z: float | None = None


ScenarioBuilder = Callable[[np.random.Generator, SceneOptions], SceneParts]
_SCENARIOS: dict[str, ScenarioBuilder] = {}


def register_scenario(name: str, builder: ScenarioBuilder) -> None:
    """Add (or replace) a scenario; its builder returns the ground and any extras."""
    _SCENARIOS[name] = builder


def scenario_names() -> tuple[str, ...]:
    return tuple(sorted(_SCENARIOS))


def _flat(rng: np.random.Generator, options: SceneOptions) -> SceneParts:
    del rng, options  # flat ground has nothing random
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


register_scenario("flat", _flat)


# The case stands on four moulded corner feet, each a sphere proud of the bottom by a few mm.
# 15 mm radius: 6 mm spheres sank between the 1 cm cells of soft (grass) or stepped (mat
# edge) heightfields and were held there by kilonewton side contacts.
CASE_FOOT_RADIUS_M = 0.015
CASE_FOOT_PROUD_M = 0.003


def _common_parts(
    options: SceneOptions, ground_z: float, target_rest_z: float | None = None
) -> tuple[list[str], list[str], list[str]]:
    length, width, height = options.target_size_m
    rest_z = ground_z if target_rest_z is None else target_rest_z
    tx, ty = options.target_xy
    dx, dy = options.drone_xy
    assets = ['<material name="pelican" rgba="0.95 0.75 0.1 1" specular="0.3"/>']
    light = '<light name="sun" pos="0 0 6" dir="0 0 -1" directional="true" diffuse="0.8 0.8 0.8"/>'
    target = (
        f'<body name="target" pos="{tx:g} {ty:g} {rest_z + height / 2 + CASE_FOOT_PROUD_M + 0.001:g}" '
        f'euler="0 0 {options.target_yaw_rad:g}">'
        '<freejoint name="target_root"/>'
        # The shell (contype 2) touches the robot and plain floors but not heightfields
        # (contype 0 there): a box on a 1 cm heightfield makes up to 50 jittering contacts.
        # It stands on the terrain on four moulded feet at its bottom corners instead.
        f'<geom name="target" type="box" size="{length / 2:g} {width / 2:g} {height / 2:g}" '
        f'mass="{options.target_mass_kg:g}" material="pelican" contype="2" conaffinity="1" '
        f'friction="{options.target_friction:g} 0.005 0.0001"/>'
        + "".join(
            f'<geom name="target_foot{i}" type="sphere" size="{CASE_FOOT_RADIUS_M:g}" mass="0" '
            f'pos="{sx * (length / 2 - CASE_FOOT_RADIUS_M):g} '
            f"{sy * (width / 2 - CASE_FOOT_RADIUS_M):g} "
            f'{-height / 2 - CASE_FOOT_PROUD_M + CASE_FOOT_RADIUS_M:g}" '
            'contype="1" conaffinity="0" rgba="0.2 0.2 0.2 1" '
            f'friction="{options.target_friction:g} 0.005 0.0001"/>'
            for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1)))
        )
        # Corner bumpers on the lid: a case knocked on its side still rests on the terrain.
        + "".join(
            f'<geom name="target_corner{i}" type="sphere" size="0.006" mass="0" '
            f'pos="{sx * (length / 2 - 0.006):g} {sy * (width / 2 - 0.006):g} '
            f'{height / 2 - 0.006:g}" contype="1" conaffinity="0" rgba="0.2 0.2 0.2 1" '
            f'friction="{options.target_friction:g} 0.005 0.0001"/>'
            for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1)))
        )
        + "</body>"
    )
    drone = (
        f'<body name="drone" mocap="true" pos="{dx:g} {dy:g} {ground_z + options.drone_altitude_m:g}">'
        '<geom name="drone_frame" type="box" size="0.20 0.25 0.04" contype="0" conaffinity="0" '
        'group="2" rgba="0.2 0.2 0.2 0.6"/>'
        '<site name="winch" pos="0 0 -0.05" size="0.01"/>'
        # The stowage cradle under the winch: reeled in, the top plate is pulled against it
        # (paper: the robot is fitted beneath the drone). Its face is 0.148 m below the winch
        # site, 2 mm above the top plate at the 0.15 m stowed wire: the stowed robot hangs
        # level in it and cannot swing (a dangling robot on a short wire swung the case out).
        '<geom name="drone_cradle" type="box" size="0.09 0.07 0.005" pos="0 0 -0.193" '
        'contype="0" conaffinity="1" rgba="0.3 0.3 0.3 1"/>'
        # The drone's downward camera (perception model: 80 deg diagonal at 4:3 -> ~67 deg
        # vertical); it looks along the drone's -z.
        '<camera name="drone_cam" pos="0.22 0 -0.06" xyaxes="0 -1 0 1 0 0" fovy="67"/>'
        "</body>"
    )
    worldbody = [light, target, drone] if options.with_target else [light, drone]
    top_level = [
        # Steel wire: only pulls (range [0, L]); soft limit time constant 10 ms (>= 5 steps).
        '<tendon><spatial name="tether" limited="true" '
        f'range="0 {options.tether_length_m:g}" solreflimit="0.01 1" width="0.0015" '
        'rgba="0.8 0.8 0.8 1"><site site="winch"/><site site="tether_anchor"/></spatial></tendon>',
        '<sensor><tendonlimitfrc name="tether_force" tendon="tether"/></sensor>',
    ]
    return assets, worldbody, top_level


def build_scene_xml(
    scenario: str, seed: int = 0, options: SceneOptions | dict | None = None
) -> str:
    """The scene's MJCF text; it includes `spibot.xml`, which must sit beside it (or in assets)."""
    if scenario not in _SCENARIOS:
        raise ConfigError(
            f"unknown scenario {scenario!r}; valid scenarios: {', '.join(all_scenario_names())}"
        )
    if options is None:
        options = SceneOptions()
    elif isinstance(options, dict):
        options = SceneOptions.model_validate(options)
    rng = np.random.default_rng(seed)
    parts = _SCENARIOS[scenario](rng, options)
    return compose_scene_xml(scenario, parts, options)


def compose_scene_xml(name: str, parts: SceneParts, options: SceneOptions) -> str:
    """A scenario's ground and extras + the parts every mission needs, as MJCF text."""
    assets, worldbody, top_level = _common_parts(options, parts.ground_z, parts.target_rest_z)
    lines = [
        f'<mujoco model="spibot_{name}">',
        f'  <include file="{ROBOT_FILE}"/>',
        # Euler integrates the servos' back-EMF joint damping implicitly (position actuators
        # have no velocity term, so implicitfast adds nothing but cost). Pyramidal cones with
        # impratio 30: a held case does not creep (< 1 mm in 3 s; impratio 1-10 let it slide
        # ~1 mm/s), at 2/3 of the elliptic cones' cost. Keep the default solver tolerance
        # (1e-8): 1e-6 saves ~5 % but lets a held case creep ~0.4 mm/s.
        f'  <option timestep="{PHYSICS_TIMESTEP_S}" integrator="Euler" cone="pyramidal" impratio="30"/>',
        '  <visual><global offwidth="1280" offheight="960"/>'
        '<headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6"/></visual>',
        "  <asset>",
        *[f"    {a}" for a in parts.assets + assets],
        "  </asset>",
        "  <worldbody>",
        *[f"    {w}" for w in parts.worldbody + worldbody],
        "  </worldbody>",
        *[f"  {t}" for t in parts.top_level + top_level],
        "</mujoco>",
        "",
    ]
    return "\n".join(lines)


def robot_assets() -> dict[str, bytes]:
    """The robot file and its textures, keyed by file name (MuJoCo's in-memory assets)."""
    return {p.name: p.read_bytes() for p in ASSET_DIR.iterdir() if p.suffix in (".xml", ".png")}


def load_model(
    scenario: str, seed: int = 0, options: SceneOptions | dict | None = None
) -> mujoco.MjModel:
    """Compile a scene in memory (no files written)."""
    xml = build_scene_xml(scenario, seed, options)
    return mujoco.MjModel.from_xml_string(xml, assets=robot_assets())


def export_scene(
    scenario: str, seed: int = 0, out: Path = Path("scene.xml"), options: SceneOptions | None = None
) -> Path:
    """Write the scene to `out` (a .xml path, or a directory) with the robot file and PNGs beside."""
    out = Path(out)
    path = out if out.suffix == ".xml" else out / f"{scenario}.xml"
    extra_files: dict[str, bytes] = {}
    if scenario not in _SCENARIOS and options is None:
        # The retrieval world's scenarios (terrain, deck, per-seed episode).
        from spibot.sim.world_scene import world_scene_files

        xml, extra_files = world_scene_files(scenario, seed)
    else:
        xml = build_scene_xml(scenario, seed, options)  # raises ConfigError before any write
    path.parent.mkdir(parents=True, exist_ok=True)
    for asset in ASSET_DIR.iterdir():
        if asset.suffix in (".xml", ".png"):
            shutil.copyfile(asset, path.parent / asset.name)
    for name, content in extra_files.items():
        (path.parent / name).write_bytes(content)
    path.write_text(xml)
    return path


def all_scenario_names() -> tuple[str, ...]:
    """Every name export_scene accepts: the robot-only scenes and the world's scenarios."""
    from spibot.world.scenarios import scenario_names as world_names

    return tuple(sorted(set(scenario_names()) | set(world_names())))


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
