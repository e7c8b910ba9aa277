"""Compile a world description into a MuJoCo scene in one pass: ground, deck, mission parts.

The terrain becomes an hfield whose data is the file `terrain_<scenario>_<seed>.bin` beside
the scene (MuJoCo's binary hfield format: int32 nrow, int32 ncol, float32 heights in [0, 1]),
so several exported scenes can share a folder. A moving deck (pontoon, ship_deck) is a heavy
free body carrying the terrain; the world writes its pose and velocity every step (kinematic
drive), so contacts see the deck's real velocity and the robot and the case ride on it by
friction only: the deck never carries them as children.
"""

from __future__ import annotations

import struct

from spibot.sim.scene_parts import SceneFiles, SceneOptions, SceneParts, compose_scene_xml
from spibot.world.description import WorldDescription
from spibot.world.terrain import Heightfield, highest_point_under


def compile_world(world: WorldDescription, tether_length_m: float) -> SceneFiles:
    """The MJCF of `world` with `tether_length_m` of line paid out, and its heightfield file."""
    target, landing = world.target, world.landings[0]
    options = SceneOptions(
        target_xy=(target.x, target.y),
        target_yaw_rad=target.yaw,
        drone_xy=(landing.x, landing.y),
        drone_altitude_m=world.drone_altitude_m,
        tether_length_m=tether_length_m,
        # On a moving deck nothing may sleep: the deck is driven kinematically and a sleeping
        # case would hang still in the air while its deck moves away under it.
        resting_bodies_sleep=world.deck is None,
    )
    parts = _ground_parts(world)
    parts.ground_z = world.ground_z
    parts.target_rest_z = highest_point_under(
        world.terrain, target.x, target.y, target.yaw, options.target_size_m[:2]
    )
    xml = compose_scene_xml(world.name, parts, options)
    return SceneFiles(xml, {terrain_file(world): heightfield_bytes(world.terrain)})


def terrain_file(world: WorldDescription) -> str:
    """Per scenario and seed, so several exported scenes can share a folder."""
    return f"terrain_{world.name}_{world.seed}.bin"


def heightfield_bytes(terrain: Heightfield) -> bytes:
    """The terrain in MuJoCo's binary hfield file format."""
    data = terrain.mujoco_data()
    return struct.pack("<ii", terrain.nrow, terrain.ncol) + data.astype("<f4").tobytes()


def _ground_parts(world: WorldDescription) -> SceneParts:
    """The terrain geom (on a deck body if the deck moves), its hfield and material, the floor."""
    terrain, contact = world.terrain, world.contact
    rx, ry, ez, base = terrain.mujoco_size()
    friction = " ".join(f"{v:g}" for v in contact.friction)
    solref = " ".join(f"{v:g}" for v in contact.solref)
    solimp = " ".join(f"{v:g}" for v in contact.solimp)
    ground = (
        f'<geom name="terrain" type="hfield" hfield="terrain" pos="0 0 {terrain.base_height:g}" '
        f'material="terrain" friction="{friction}" solref="{solref}" solimp="{solimp}" '
        # contype 0: robot parts and the case's feet (contype 1) touch it; the case shell
        # (contype 2) does not (see scene_parts._common_parts).
        'contype="0" conaffinity="1"/>'
    )
    assets = [
        f'<hfield name="terrain" file="{terrain_file(world)}" size="{rx:g} {ry:g} {ez:g} {base:g}"/>',
        f'<material name="terrain" rgba="{world.colour_rgba}" reflectance="0.02"/>',
    ]
    # Water / sand / floor far below the work area: anything leaving the terrain lands there.
    floor = (
        '<geom name="floor" type="plane" size="0 0 0.05" pos="0 0 -0.5" rgba="0.15 0.3 0.5 1" '
        'contype="1" conaffinity="1"/>'
    )
    if world.deck is not None:
        # gravcomp: the deck holds itself up; its pose is overwritten every step anyway.
        body = (
            '<body name="deck" pos="0 0 0" gravcomp="1"><freejoint name="deck_root"/>'
            '<inertial pos="0 0 -0.2" mass="5000" diaginertia="5000 5000 5000"/>'
            f"{ground}</body>"
        )
        return SceneParts(assets=assets, worldbody=[floor, body])
    return SceneParts(assets=assets, worldbody=[floor, ground])
