"""The MJCF every scene shares: the robot include, the mission parts, and the assembly.

A scene = the robot file `assets/spibot/spibot.xml` (included, never copied into the XML) + a
ground (`SceneParts`, from the robot bench or a compiled world description) + the parts every
mission needs: the `target` (Pelican case, freejoint), the hovering `drone` (mocap body with the
`winch` site), the `tether` (spatial tendon winch -> tether_anchor, limited to [0, L]: L is the
paid-out line, changed at run time by the winch) and the `tether_force` sensor
(tendonlimitfrc = the wire tension, N). `SceneFiles` is the result: the text plus the files it
names, ready to load in memory or to write to a folder.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
from pydantic import Field

from spibot.config import ParamsModel
from spibot.core.constants import PHYSICS_TIMESTEP_S

ASSET_DIR = Path(__file__).parent / "assets" / "spibot"
ROBOT_FILE = "spibot.xml"


class SceneOptions(ParamsModel):
    """Placement of the mission parts common to every scenario."""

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
    resting_bodies_sleep: bool = Field(
        False,
        description="MuJoCo sleeping: a case at rest (below opt.sleep_tolerance, 1 mm/s) stops "
        "being simulated until something touches it. Only for still surfaces (see compile).",
    )


@dataclass
class SceneParts:
    """What a ground adds to the common scene: XML fragments and the ground height."""

    assets: list[str] = field(default_factory=list)
    worldbody: list[str] = field(default_factory=list)
    top_level: list[str] = field(default_factory=list)  # e.g. extra <sensor>, <contact>
    ground_z: float = 0.0  # surface height under the robot and the target, m
    # Highest surface point under the case's footprint (None: ground_z). On uneven ground the
    # case must be dropped from above it: spawned at the centre's height, a foot over a raised
    # mat starts inside the heightfield, wedged by kilonewton side contacts for good.
    target_rest_z: float | None = None


# The case stands on four moulded corner feet, each a sphere proud of the bottom by a few mm.
# 15 mm radius: 6 mm spheres sank between the 1 cm cells of soft (grass) or stepped (mat
# edge) heightfields and were held there by kilonewton side contacts.
CASE_FOOT_RADIUS_M = 0.015
CASE_FOOT_PROUD_M = 0.003
# The lid's tag (tag36h11 id 2): a 160 mm square with its one-cell quiet zone, so a 128 mm
# black square, centred on the 214 x 172 mm lid; drawn by spibot/sim/make_tags.py into the
# case's cube texture (its +z face "F" is the lid).
LID_TEXTURE_FILE = "target_lid.png"
LID_TEXTURE_LAYOUT = ".U..LFRB.D.."


def _common_parts(
    options: SceneOptions, ground_z: float, target_rest_z: float | None = None
) -> tuple[list[str], list[str], list[str]]:
    """The light, target case, drone and tether as (assets, worldbody, top-level) fragments."""
    length, width, height = options.target_size_m
    rest_z = ground_z if target_rest_z is None else target_rest_z
    tx, ty = options.target_xy
    dx, dy = options.drone_xy
    # The case's material carries the lid's AprilTag (a cube texture: the tag on the top face,
    # plain on the others; spibot/sim/make_tags.py). Colour only: the physics is untouched.
    assets = [
        f'<texture name="pelican" type="cube" file="{LID_TEXTURE_FILE}" '
        f'gridsize="3 4" gridlayout="{LID_TEXTURE_LAYOUT}"/>',
        '<material name="pelican" texture="pelican" rgba="0.95 0.75 0.1 1" specular="0.3"/>',
    ]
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


# A case resting on a heightfield cost ~2/3 of mj_step on grass (its four 15 mm feet against the
# 1 cm cells: 65 -> 24 us per step without them, benchmarks/bench_world.py). Asleep, it is
# neither integrated nor collided with the (static) terrain; any contact with an awake body (a
# foot, a leg closing on it) wakes it in the same step. The robot's tree is actuated, so
# MuJoCo never puts it to sleep (policy AUTO_NEVER).
_SLEEP_FLAG = '<flag sleep="enable"/>'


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
        f'  <option timestep="{PHYSICS_TIMESTEP_S}" integrator="Euler" cone="pyramidal" impratio="30">'
        f"{_SLEEP_FLAG if options.resting_bodies_sleep else ''}</option>",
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


@dataclass(frozen=True, eq=False)
class SceneFiles:
    """A scene's MJCF text and the files it names besides the robot's (e.g. a heightfield)."""

    xml: str
    files: dict[str, bytes] = field(default_factory=dict)

    def load_model(self) -> mujoco.MjModel:
        """Compile in memory (no files written)."""
        return mujoco.MjModel.from_xml_string(self.xml, assets=robot_assets() | self.files)

    def write(self, path: Path) -> Path:
        """Write the XML to `path` with the robot file, its PNGs and the extra files beside."""
        path.parent.mkdir(parents=True, exist_ok=True)
        for asset in ASSET_DIR.iterdir():
            if asset.suffix in (".xml", ".png"):
                shutil.copyfile(asset, path.parent / asset.name)
        for name, content in self.files.items():
            (path.parent / name).write_bytes(content)
        path.write_text(self.xml)
        return path
