"""Scenario definitions and per-seed episode randomisation.

A scenario (`flat`, `pontoon`, `grass`, `coastal_mats`, `ship_deck` and its sea states
`ship_deck_ss2`..`ss4`, `uneven_landing`: the table `SCENARIOS`) names the terrain (a kind of
the `spibot.world.terrain` registry), the deck motion (the terrain kind's own preset unless the
scenario names a sea state), the wind ranges, the perception and link presets and the landing
geometry. `sample_episode(scenario, seed)` draws everything random from one seed: the target
yaw, the landing points (~1 m from the target, any bearing, any robot heading; a list so a retry
relands elsewhere), the wind, and independent sub-seeds for every random model (terrain, deck
phases, wind, drone hover, perception, link, each sensor). Sub-seeds come from
numpy SeedSequence(seed, spawn_key=(k,)) with a fixed k per name, so they are independent and
stay the same when new names are added. The same seed gives the same landing draws in every
scenario (common random numbers make scenarios comparable).
Coordinates: the terrain/deck frame, target at the origin, z up.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from pydantic import ConfigDict, Field, model_validator

from spibot.config import ConfigError, ParamsModel
from spibot.world.deck_motion import DeckMotion, DeckMotionParams
from spibot.world.perception_model import (
    PerceptionParams,
    SimulatedTargetDetector,
    perception_preset,
)
from spibot.world.terrain import (
    TERRAINS,
    BumpParams,
    Heightfield,
    TerrainParams,
    add_bump,
    make_terrain,
    terrain_params,
)
from spibot.world.wind import DroneHoverParams, DroneStationKeeping, WindField, WindParams

TWO_PI = 2.0 * np.pi


class ScenarioParams(ParamsModel):
    """Everything that defines a scenario; the random parts are ranges drawn per episode."""

    model_config = ConfigDict(frozen=True)

    name: str = Field(description="Scenario name.")
    description: str = Field("", description="What the scenario stands for.")
    terrain: TerrainParams = Field(
        default_factory=TERRAINS["flat"].params, description="Ground: any registered kind."
    )
    deck: DeckMotionParams = Field(
        default_factory=DeckMotionParams, description="Surface motion (SS0 = still ground)."
    )
    wind_template: WindParams = Field(
        default_factory=WindParams, description="Wind fields not drawn per episode."
    )
    wind_speed_mps: tuple[float, float] = Field(
        (0.0, 0.0), description="Mean wind speed range, uniform."
    )
    turbulence_intensity: tuple[float, float] = Field(
        (0.0, 0.0), description="Gust spread sigma_u / U range, uniform."
    )
    hover: DroneHoverParams = Field(
        default_factory=DroneHoverParams, description="Drone station keeping."
    )
    perception_preset: Literal["nominal", "high_noise"] = Field(
        "nominal", description="PerceptionParams preset."
    )
    link_preset: Literal["nominal", "lossy"] = Field("nominal", description="Radio link preset.")
    drone_altitude_m: float = Field(
        2.5, gt=0.5, description="Hover height above the surface (paper: ~2.5 m)."
    )
    landing_distance_m: tuple[float, float] = Field(
        (0.7, 1.3), description="Landing point distance from the target (paper: ~1 m)."
    )
    attempts: int = Field(
        3, ge=1, le=10, description="Landing points drawn (first landing plus relandings)."
    )
    bump: BumpParams | None = Field(
        None, description="A rock next to the first landing point (Fig. 5 uneven landing)."
    )
    relanding_clearance_m: float = Field(
        0.5,
        gt=0.0,
        description="Relandings at least this far from the rock: rock radius 0.12 + robot "
        "half-diagonal 0.29 + margin.",
    )

    @model_validator(mode="after")
    def _ranges_ordered(self) -> ScenarioParams:
        for field in ("wind_speed_mps", "turbulence_intensity", "landing_distance_m"):
            lo, hi = getattr(self, field)
            if not 0.0 <= lo <= hi:
                raise ValueError(f"{field} must be a range 0 <= low <= high, not {(lo, hi)}")
        return self


def _on(kind: str, sea_state: str | None = None, **fields: Any) -> ScenarioParams:
    """A scenario on terrain `kind`, its deck moved by the kind's own preset unless sea_state."""
    terrain = TERRAINS[kind]
    deck = DeckMotionParams(sea_state=sea_state or terrain.motion)
    return ScenarioParams(terrain=terrain.params(), deck=deck, **fields)


def _ship(sea_state: str, name: str = "ship_deck") -> ScenarioParams:
    # Wind by sea state: WMO sea state vs Beaufort (SS2 ~ Bft 2-3, SS3 ~ Bft 3-4,
    # SS4 ~ Bft 4-5), lower ends since a sea also carries swell (est.).
    wind = {"SS2": (2.0, 5.0), "SS3": (4.0, 8.0), "SS4": (6.0, 10.0)}[sea_state]
    return _on(
        "ship_deck",
        sea_state,
        name=name,
        description=f"Steel deck of a 10-20 m vessel in sea state {sea_state} (MBZIRC).",
        wind_speed_mps=wind,
        turbulence_intensity=(0.1, 0.2),
        perception_preset="high_noise",
        link_preset="nominal",
    )


# Every scenario by name; the ship_deck_ssN names let suites, exports and missions pick a sea
# state by name (ship_deck itself is SS3).
SCENARIOS: dict[str, ScenarioParams] = {
    scenario.name: scenario
    for scenario in (
        _on("flat", name="flat", description="Flat hard floor, no wind, still."),
        _on(
            "pontoon",
            name="pontoon",
            description="Floating pontoon on a lake (paper's test site): planks, gentle motion.",
            wind_speed_mps=(1.0, 4.0),
            turbulence_intensity=(0.1, 0.2),
        ),
        _on(
            "grass",
            name="grass",
            description="Grass field (paper's test site): soft, uneven.",
            wind_speed_mps=(1.0, 4.0),
            turbulence_intensity=(0.15, 0.3),
        ),
        _on(
            "coastal_mats",
            name="coastal_mats",
            description="Rubber mats on coastal sand (paper's test site): edges, gaps, tilt.",
            wind_speed_mps=(2.0, 6.0),
            turbulence_intensity=(0.15, 0.3),
        ),
        _ship("SS3"),
        _ship("SS2", "ship_deck_ss2"),
        _ship("SS3", "ship_deck_ss3"),
        _ship("SS4", "ship_deck_ss4"),
        _on(
            "grass",
            name="uneven_landing",
            description="Fig. 5: the first landing tips the robot on a rock, it asks for a "
            "retry, the drone relands it elsewhere and the next attempt succeeds.",
            wind_speed_mps=(1.0, 4.0),
            turbulence_intensity=(0.15, 0.3),
            bump=BumpParams(),
        ),
    )
}
SCENARIO_NAMES: tuple[str, ...] = tuple(SCENARIOS)


def scenario_names() -> tuple[str, ...]:
    """Valid scenario names."""
    return SCENARIO_NAMES


def scenario_params(
    name: str, sea_state: str | None = None, terrain_kind: str | None = None
) -> ScenarioParams:
    """The ScenarioParams of a named scenario.

    sea_state (SS2-SS4) applies to ship_deck; terrain_kind ("grass" | "coastal_mats") to
    uneven_landing. Unknown names raise ConfigError listing the valid ones.
    """
    if name not in SCENARIO_NAMES:
        raise ConfigError(f"unknown scenario {name!r}; valid: {', '.join(SCENARIO_NAMES)}")
    if sea_state is not None:
        if name != "ship_deck":
            raise ConfigError(f"sea_state applies to ship_deck only, not {name!r}")
        if sea_state not in ("SS2", "SS3", "SS4"):
            raise ConfigError(f"ship_deck sea_state must be SS2, SS3 or SS4, not {sea_state!r}")
        return _ship(sea_state)
    params = SCENARIOS[name]
    if terrain_kind is not None:
        if name != "uneven_landing" or terrain_kind not in ("grass", "coastal_mats"):
            raise ConfigError(
                "terrain_kind applies to uneven_landing only: 'grass' or 'coastal_mats'"
            )
        params = params.model_copy(update={"terrain": terrain_params(terrain_kind)})
    return params


@dataclass(frozen=True)
class SurfacePose:
    """x, y (m) and yaw (rad) on the surface, terrain/deck frame."""

    x: float
    y: float
    yaw: float


@dataclass(frozen=True)
class EpisodeSeeds:
    """Independent seeds of every random model of one episode."""

    terrain: int
    deck: int
    wind: int
    hover: int
    perception: int
    link: int
    imu: int
    rangefinder_front: int
    rangefinder_rear: int
    force: int
    servos: int
    winch: int
    planner: int


# spawn_key index per stream; append new names at the end only (keeps old seeds stable).
_STREAMS: tuple[str, ...] = ("episode",) + tuple(EpisodeSeeds.__dataclass_fields__)


def _sub_seed(seed: int, name: str) -> int:
    ss = np.random.SeedSequence(seed, spawn_key=(_STREAMS.index(name),))
    return int(ss.generate_state(1, dtype=np.uint32)[0])


@dataclass(frozen=True)
class EpisodeSpec:
    """One randomised episode: what the world builder needs, all drawn from `seed`."""

    scenario: str
    seed: int
    params: ScenarioParams
    target: SurfacePose
    landings: tuple[SurfacePose, ...]  # first landing, then relandings after retries
    bump_xy: tuple[float, float] | None  # the rock's centre, near landings[0]
    wind: WindParams
    perception: PerceptionParams
    seeds: EpisodeSeeds

    @property
    def deck(self) -> DeckMotionParams:
        return self.params.deck

    def build_terrain(self) -> Heightfield:
        hf = make_terrain(self.params.terrain, self.seeds.terrain)
        if self.params.bump is not None and self.bump_xy is not None:
            hf = add_bump(hf, self.bump_xy[0], self.bump_xy[1], self.params.bump)
        return hf

    def build_deck_motion(self) -> DeckMotion:
        return DeckMotion(self.params.deck, self.seeds.deck)

    def build_wind(self) -> WindField:
        return WindField(self.wind, self.seeds.wind)

    def build_station_keeping(self, wind: WindField | None = None) -> DroneStationKeeping:
        return DroneStationKeeping(self.params.hover, wind or self.build_wind(), self.seeds.hover)

    def build_detector(self) -> SimulatedTargetDetector:
        return SimulatedTargetDetector(self.perception, self.seeds.perception)


def _draw_landing(rng: np.random.Generator, p: ScenarioParams) -> SurfacePose:
    bearing = rng.uniform(0.0, TWO_PI)
    dist = rng.uniform(*p.landing_distance_m)
    heading = rng.uniform(-np.pi, np.pi)
    return SurfacePose(float(dist * np.cos(bearing)), float(dist * np.sin(bearing)), heading)


def sample_episode(scenario: str | ScenarioParams, seed: int) -> EpisodeSpec:
    """Draw one episode of `scenario` from `seed`; same inputs -> identical EpisodeSpec."""
    params = scenario if isinstance(scenario, ScenarioParams) else scenario_params(scenario)
    seed = int(seed)
    if seed < 0:
        raise ConfigError(f"seed must be >= 0, not {seed}")
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(0,)))
    # Fixed draw order: target, first landing, wind, rock, relandings (shared draws come
    # first, so the same seed gives the same target, landing and wind in every scenario).
    target = SurfacePose(0.0, 0.0, float(rng.uniform(-np.pi, np.pi)))
    landings = [_draw_landing(rng, params)]
    wind = WindParams.model_validate(
        params.wind_template.model_dump()
        | {
            "mean_speed_mps": float(rng.uniform(*params.wind_speed_mps)),
            "direction_rad": float(rng.uniform(-np.pi, np.pi)),
            "turbulence_intensity": float(rng.uniform(*params.turbulence_intensity)),
        }
    )
    bump_xy = None
    if params.bump is not None:
        direction = rng.uniform(0.0, TWO_PI)
        bump_xy = (
            landings[0].x + params.bump.offset_m * float(np.cos(direction)),
            landings[0].y + params.bump.offset_m * float(np.sin(direction)),
        )
    for _ in range(params.attempts - 1):
        for _try in range(1000):
            cand = _draw_landing(rng, params)
            if bump_xy is None or (
                np.hypot(cand.x - bump_xy[0], cand.y - bump_xy[1]) >= params.relanding_clearance_m
            ):
                break
        landings.append(cand)
    seeds = EpisodeSeeds(**{name: _sub_seed(seed, name) for name in _STREAMS[1:]})
    return EpisodeSpec(
        scenario=params.name,
        seed=seed,
        params=params,
        target=target,
        landings=tuple(landings),
        bump_xy=bump_xy,
        wind=wind,
        perception=perception_preset(params.perception_preset),
        seeds=seeds,
    )
