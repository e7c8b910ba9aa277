"""The terrain registry: every kind of ground the world knows, by name. Register new kinds here."""

from __future__ import annotations

from typing import Annotated, Union

from pydantic import Field

from spibot.config import ConfigError
from spibot.world.terrain.coastal_mats import COASTAL_MATS
from spibot.world.terrain.flat import FLAT
from spibot.world.terrain.grass import GRASS
from spibot.world.terrain.kind import TerrainGrid, TerrainKind
from spibot.world.terrain.pontoon import PONTOON
from spibot.world.terrain.ship_deck import SHIP_DECK

TERRAINS: dict[str, TerrainKind] = {
    kind.name: kind for kind in (FLAT, GRASS, COASTAL_MATS, PONTOON, SHIP_DECK)
}
TERRAIN_KINDS: tuple[str, ...] = tuple(TERRAINS)

for _name, _kind in TERRAINS.items():  # a kind's name must be the tag its parameters carry
    assert _kind.params.model_fields["kind"].default == _name, _name

# The parameters of any registered kind, told apart by their `kind` field (YAML: kind: grass).
TerrainParams = Annotated[
    Union[tuple(kind.params for kind in TERRAINS.values())],  # noqa: UP007 (built from the registry)
    Field(discriminator="kind"),
]


def terrain_params(kind: str, **fields: object) -> TerrainGrid:
    """The parameters of `kind` with its defaults, changed by `fields`."""
    if kind not in TERRAINS:
        raise ConfigError(f"unknown terrain kind {kind!r}; valid: {', '.join(TERRAIN_KINDS)}")
    return TERRAINS[kind].params(**fields)
