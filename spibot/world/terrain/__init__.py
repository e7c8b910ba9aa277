"""Terrains: one module per kind of ground, listed in one registry.

Kinds: `flat`, `grass` (soft, band-limited bumps), `coastal_mats` (rubber mats on irregular
sand: raised edges, gaps, per-mat tilt), `pontoon` (deck planks with seams, moved by the
water), `ship_deck` (steel deck with camber and plate dents, moved by the sea). Each kind's
module holds everything about it: its parameters, its height generator, its MuJoCo contact
values, its colour and its motion (the deck-motion preset that moves it, SS0 = none), gathered
in one `TerrainKind`. `registry.TERRAINS` lists the kinds; nothing else names them.

    hf = make_terrain(terrain_params("grass"), seed)      # a Heightfield, metres
    TERRAINS["grass"].contact                              # friction, solref, solimp

`bump.add_bump` builds a rock under a landing point (the uneven landing of the paper's
Fig. 5); `footprint.resting_tilt_rad` estimates how far a flat-bottomed robot set down there
would tilt. `heightfield.py` states the grid convention shared with MuJoCo.

Adding a terrain kind `dunes`:
  1. Write `dunes.py` here (copy `grass.py`): `DunesParams(TerrainGrid)` with
     `kind: Literal["dunes"]` and its feature sizes (each Field's description names its
     source); `dunes_heights(params, xx, yy, rng) -> (heights, labels or None)` drawing only
     from `rng`; `DUNES = TerrainKind(name="dunes", params=DunesParams, heights=dunes_heights,
     contact=ContactParams(...), colour_rgba="r g b a", motion="SS0")`.
  2. Register it: import DUNES in `registry.py` and add it to the TERRAINS tuple.
  That is all the world and the simulation need: `spibot.world.description` reads the
  contact, colour and motion from the registry and `spibot.sim.compile` writes them into the
  MJCF. The tests of tests/world/test_terrain.py run over every registered kind.
  To fly missions on it, add a scenario (one entry of `spibot.world.scenarios.SCENARIOS`,
  with its wind) and record the choices in docs/parameters.md (terrains and contact tables).
"""

from spibot.world.terrain.build import make_terrain
from spibot.world.terrain.bump import BumpParams, add_bump
from spibot.world.terrain.footprint import (
    footprint_corners,
    highest_point_under,
    resting_tilt_rad,
)
from spibot.world.terrain.heightfield import Heightfield
from spibot.world.terrain.kind import ContactParams, TerrainGrid, TerrainKind
from spibot.world.terrain.registry import TERRAIN_KINDS, TERRAINS, TerrainParams, terrain_params

__all__ = [
    "TERRAINS",
    "TERRAIN_KINDS",
    "BumpParams",
    "ContactParams",
    "Heightfield",
    "TerrainGrid",
    "TerrainKind",
    "TerrainParams",
    "add_bump",
    "footprint_corners",
    "highest_point_under",
    "make_terrain",
    "resting_tilt_rad",
    "terrain_params",
]
