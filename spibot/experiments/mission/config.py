"""`MissionConfig`: everything one simulated mission can be configured with (`--config` YAML)."""

from __future__ import annotations

from pydantic import ConfigDict, Field

from spibot.config import ParamsModel
from spibot.core.selection import SelectionParams
from spibot.drone.params import DroneMissionParams
from spibot.link.sik_channel import LinkParams
from spibot.robot.runtime import RuntimeParams
from spibot.sim.world import WorldParams


class MissionConfig(ParamsModel):
    """Everything a mission can be configured with (YAML sections of `--config`)."""

    model_config = ConfigDict(extra="forbid")

    selection: SelectionParams = Field(default_factory=SelectionParams)
    runtime: RuntimeParams = Field(default_factory=RuntimeParams)
    drone: DroneMissionParams = Field(default_factory=DroneMissionParams)
    link: LinkParams = Field(default_factory=LinkParams)
    world: WorldParams = Field(default_factory=WorldParams)
    max_sim_time_s: float = Field(
        240.0, gt=0, description="Hard stop of the simulation (the drone gives up at 180 s)."
    )
    success_lift_m: float = Field(
        0.3, gt=0, description="Ground-truth success: case bottom this high above the surface."
    )
    success_hold_s: float = Field(
        1.0, gt=0, description="Ground truth is watched this long after the drone finishes."
    )
    reeled_in_m: float = Field(
        0.3, gt=0, description="Ground-truth success: at most this much line still paid out."
    )
    trajectory_rate_hz: float = Field(10.0, gt=0, description="Report trajectory sampling.")
