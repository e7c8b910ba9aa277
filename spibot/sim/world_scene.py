"""Scenes of the retrieval world: terrain (heightfield), moving deck, target, drone and tether.

Builds on `spibot.sim.scene` (robot include, target, drone, tether) for the scenarios of
`spibot.world.scenarios`: each (scenario, seed) gives one EpisodeSpec, and this module turns it
into MJCF text plus the heightfield file `terrain.bin` (MuJoCo's binary hfield format:
int32 nrow, int32 ncol, float32 heights) that sits beside the scene.

A moving deck (pontoon, ship_deck) is a heavy free body carrying the terrain; the world writes
its pose and velocity every step (kinematic drive), so contacts see the deck's real velocity
and the robot and the case ride on it by friction only.
"""

from __future__ import annotations

import struct

import numpy as np

from spibot.sim.scene import SceneOptions, SceneParts, compose_scene_xml
from spibot.world.scenarios import EpisodeSpec
from spibot.world.terrain import Heightfield

DECK_MOVES = ("pontoon", "SS1", "SS2", "SS3", "SS4")


def deck_moves(spec: EpisodeSpec) -> bool:
    return spec.params.deck.sea_state in DECK_MOVES


def heightfield_bytes(terrain: Heightfield) -> bytes:
    data = terrain.mujoco_data()
    return struct.pack("<ii", terrain.nrow, terrain.ncol) + data.astype("<f4").tobytes()


def terrain_file(spec: EpisodeSpec) -> str:
    """Per scenario and seed, so several exported scenes can share a folder."""
    return f"terrain_{spec.scenario}_{spec.seed}.bin"


def terrain_parts(spec: EpisodeSpec, terrain: Heightfield) -> SceneParts:
    rx, ry, ez, base = terrain.mujoco_size()
    c = terrain.contact
    friction = " ".join(f"{v:g}" for v in c.friction)
    solref = " ".join(f"{v:g}" for v in c.solref)
    solimp = " ".join(f"{v:g}" for v in c.solimp)
    ground = (
        f'<geom name="terrain" type="hfield" hfield="terrain" pos="0 0 {terrain.base_height:g}" '
        f'material="terrain" friction="{friction}" solref="{solref}" solimp="{solimp}" '
        # contype 0: robot parts and the case's feet (contype 1) touch it; the case shell
        # (contype 2) does not (see scene._common_parts).
        'contype="0" conaffinity="1"/>'
    )
    colour = {
        "grass": "0.30 0.50 0.22 1",
        "coastal_mats": "0.20 0.20 0.22 1",
        "pontoon": "0.55 0.45 0.35 1",
        "ship_deck": "0.45 0.50 0.55 1",
    }.get(terrain.kind, "0.4 0.42 0.45 1")
    assets = [
        f'<hfield name="terrain" file="{terrain_file(spec)}" size="{rx:g} {ry:g} {ez:g} {base:g}"/>',
        f'<material name="terrain" rgba="{colour}" reflectance="0.02"/>',
    ]
    # Water / sand / floor far below the work area: anything leaving the terrain lands there.
    floor = (
        '<geom name="floor" type="plane" size="0 0 0.05" pos="0 0 -0.5" rgba="0.15 0.3 0.5 1" '
        'contype="1" conaffinity="1"/>'
    )
    if deck_moves(spec):
        # gravcomp: the deck holds itself up; its pose is overwritten every step anyway.
        body = (
            '<body name="deck" pos="0 0 0" gravcomp="1"><freejoint name="deck_root"/>'
            '<inertial pos="0 0 -0.2" mass="5000" diaginertia="5000 5000 5000"/>'
            f"{ground}</body>"
        )
        return SceneParts(assets=assets, worldbody=[floor, body])
    return SceneParts(assets=assets, worldbody=[floor, ground])


def scene_options(spec: EpisodeSpec, terrain: Heightfield, stowed_length_m: float) -> SceneOptions:
    landing = spec.landings[0]
    return SceneOptions(
        target_xy=(spec.target.x, spec.target.y),
        target_yaw_rad=spec.target.yaw,
        drone_xy=(landing.x, landing.y),
        drone_altitude_m=spec.params.drone_altitude_m,
        tether_length_m=stowed_length_m,
    )


def build_world_xml(spec: EpisodeSpec, terrain: Heightfield, stowed_length_m: float) -> str:
    parts = terrain_parts(spec, terrain)
    options = scene_options(spec, terrain, stowed_length_m)
    parts.ground_z = float(terrain.height_at(spec.target.x, spec.target.y))
    parts.target_rest_z = footprint_top(
        terrain, spec.target.x, spec.target.y, spec.target.yaw, options.target_size_m[:2]
    )
    # The deck must not carry the target or the robot as children: they ride by friction.
    return compose_scene_xml(spec.scenario, parts, options)


def footprint_top(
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


def surface_height(terrain: Heightfield, x: float, y: float) -> float:
    return float(np.asarray(terrain.height_at(x, y)))


def world_scene_files(scenario: str, seed: int) -> tuple[str, dict[str, bytes]]:
    """The scene XML of (scenario, seed) and the extra files it needs beside it."""
    from spibot.sim.winch import SimWinchParams
    from spibot.world.scenarios import sample_episode

    spec = sample_episode(scenario, seed)  # ConfigError for unknown names
    terrain = spec.build_terrain()
    xml = build_world_xml(spec, terrain, SimWinchParams().stowed_length_m)
    return xml, {terrain_file(spec): heightfield_bytes(terrain)}
