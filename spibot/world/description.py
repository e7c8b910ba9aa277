"""The world of one episode, described completely as plain data before anything is simulated.

`describe_world(spec)` resolves everything the simulation compiles into its scene: the terrain's
heightfield and, from the terrain registry, its contact values and colour; whether a deck moves
the ground and how; the wind; the target's pose and the landing points. Nothing here knows
MuJoCo: `spibot.sim.compile.compile_world` turns a description into MJCF in one pass.
Coordinates: the terrain/deck frame at rest, target at the origin, z up.
"""

from __future__ import annotations

from dataclasses import dataclass

from spibot.world.deck_motion import DeckMotionParams
from spibot.world.scenarios import EpisodeSpec, SurfacePose
from spibot.world.terrain import TERRAINS, ContactParams, Heightfield
from spibot.world.wind import WindParams

STILL_SEA_STATE = "SS0"  # the deck-motion preset that does not move: land sites


@dataclass(frozen=True, eq=False)
class WorldDescription:
    """Everything about one episode's world that the simulation turns into a scene."""

    name: str  # the scenario's; names the MJCF model and the heightfield file
    seed: int
    terrain: Heightfield
    contact: ContactParams  # of the terrain geom
    colour_rgba: str  # of the terrain, "r g b a" as the MJCF material writes it
    # None: the ground is fixed to the world. Otherwise it is a deck moved by these params.
    deck: DeckMotionParams | None
    wind: WindParams
    target: SurfacePose
    landings: tuple[SurfacePose, ...]  # first landing (the drone starts above it), relandings
    drone_altitude_m: float  # hover height above the surface under the target

    @property
    def ground_z(self) -> float:
        """Surface height under the target centre, m: the drone's altitudes count from it."""
        return float(self.terrain.height_at(self.target.x, self.target.y))


def describe_world(spec: EpisodeSpec) -> WorldDescription:
    """The world of episode `spec` (builds its terrain; same spec -> same description)."""
    kind = TERRAINS[spec.params.terrain.kind]
    deck = spec.params.deck
    return WorldDescription(
        name=spec.scenario,
        seed=spec.seed,
        terrain=spec.build_terrain(),
        contact=kind.contact,
        colour_rgba=kind.colour_rgba,
        deck=None if deck.sea_state == STILL_SEA_STATE else deck,
        wind=spec.wind,
        target=spec.target,
        landings=spec.landings,
        drone_altitude_m=spec.params.drone_altitude_m,
    )
