"""`MissionConfig`: everything one simulated mission can be configured with (`--config` YAML)."""

from __future__ import annotations

from typing import Literal

from pydantic import AwareDatetime, Field, model_validator

from spibot.config import ParamsModel
from spibot.core.selection import SelectionParams
from spibot.drone.params import DroneMissionParams
from spibot.experiments.mission.perception import CameraPerceptionConfig
from spibot.hardware.autopilot_config import AutopilotConfig
from spibot.link.sik_channel import LinkParams
from spibot.robot.runtime import RuntimeParams
from spibot.sim.world import WorldParams
from spibot.world.fault_plan import SENSOR_DEVICES, FaultEvent, check_plan


class MissionLogParams(ParamsModel):
    """What the mission's MCAP log (and the live view) carries beyond the programs' topics."""

    epoch: AwareDatetime | None = Field(
        None,
        description="Log time of mission t = 0: ISO 8601 with a zone (2025-06-01T12:00:00Z) or "
        "Unix seconds; None: the run's wall-clock start. Fixed, two runs of a seed log the same "
        "timestamps; the report never depends on it (`--log-epoch` sets it).",
    )
    sim_state_rate_hz: float = Field(
        30.0,
        gt=0,
        le=50,
        description="/sim/state and /tf rate (replay contract: 30 Hz; <= the 50 Hz tick).",
    )
    scene_rate_hz: float = Field(
        10.0, gt=0, le=50, description="/scene rate (the bodies move with /tf in between)."
    )


class MissionConfig(ParamsModel):
    """Everything a mission can be configured with (YAML sections of `--config`)."""

    selection: SelectionParams = Field(default_factory=SelectionParams)
    runtime: RuntimeParams = Field(default_factory=RuntimeParams)
    drone: DroneMissionParams = Field(default_factory=DroneMissionParams)
    link: LinkParams = Field(default_factory=LinkParams)
    world: WorldParams = Field(default_factory=WorldParams)
    max_sim_time_s: float = Field(
        240.0,
        gt=0,
        le=3600.0,
        description="Hard stop of the simulation (the drone gives up at 180 s).",
    )
    success_lift_m: float = Field(
        0.3,
        gt=0,
        le=3.0,
        description="Ground-truth success: case bottom this high above the surface.",
    )
    success_hold_s: float = Field(
        1.0,
        gt=0,
        le=30.0,
        description="Ground truth is watched this long after the drone finishes.",
    )
    reeled_in_m: float = Field(
        0.3,
        gt=0,
        le=3.5,
        description="Ground-truth success: at most this much line still paid out.",
    )
    trajectory_rate_hz: float = Field(
        10.0, gt=0, le=50.0, description="Report trajectory sampling (<= the 50 Hz tick)."
    )
    log: MissionLogParams = Field(
        default_factory=MissionLogParams,
        description="The MCAP log's epoch and the rates of its simulation topics.",
    )
    flight: Literal["direct", "mavlink"] = Field(
        "direct",
        description="How the drone program flies: 'direct' sets the simulated autopilot's "
        "set-point; 'mavlink' goes through MavlinkFlight, MAVLink 2 on UDP loopback and the "
        "vehicle emulator (docs/autopilot.md; `--flight`).",
    )
    autopilot: AutopilotConfig = Field(
        default_factory=AutopilotConfig,
        description="The autopilot interface with flight 'mavlink' (its connection is replaced "
        "by the loopback to the emulator).",
    )
    perception: Literal["model", "camera"] = Field(
        "model",
        description="Where the drone's target poses come from: 'model' the noise model on "
        "ground truth (fast), 'camera' AprilTags in rendered drone-camera frames (`--perception`).",
    )
    camera: CameraPerceptionConfig = Field(
        default_factory=CameraPerceptionConfig,
        description="The simulated drone camera and its detector with perception 'camera'.",
    )
    faults: list[FaultEvent] = Field(
        default_factory=list,
        description="Faults to inject: any device, any kind, at any time (docs/faults.md; "
        "spibot.world.fault_plan). Empty: the mission runs as without this section.",
    )

    @model_validator(mode="after")
    def _check_faults(self) -> MissionConfig:
        check_plan(self.faults)
        for i, event in enumerate(self.faults):
            if event.device not in SENSOR_DEVICES:
                continue
            names = ("us_front", "us_rear") if event.device == "ultrasonics" else (event.device,)
            for name in names:
                if getattr(self.world.faults, name).kind != "ok":
                    raise ValueError(
                        f"faults.{i}: {name} already has a fault in world.faults.{name}"
                    )
        return self
