"""`drone.yaml`: everything the drone program needs to find its devices and fly the mission.

One section per device (camera, detector, autopilot, winch, radio), the mission manager's
parameters (`mission`, the same `DroneMissionParams` as in simulation) and how the case is
found (`target`). Load with `load_drone_config`: a bad value raises `ConfigError` naming the
field (`camera.rate_hz: ...`). `examples/drone.yaml` spells out every field. Under `spibot sitl`
the generated config sets `clock: sitl:PATH` and `camera.source: sitl:PATH` (docs/sitl.md).
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field, model_validator

from spibot.config import ParamsModel, load_model
from spibot.drone.params import DroneMissionParams
from spibot.drone.perception.camera_detector import CameraDetectorConfig
from spibot.drone.target_locator import TargetLocatorParams
from spibot.hardware.autopilot_config import AutopilotConfig
from spibot.hardware.backends import clock_field
from spibot.hardware.mx64_winch import Mx64WinchConfig
from spibot.hardware.opencv_camera import OpenCvCameraConfig
from spibot.link.commands import MAX_EXACT_FLOAT_INT
from spibot.link.serial_port import SIK_DEFAULT_BAUD


class RadioConfig(ParamsModel):
    """The drone's SiK radio (the robot's peer) on a serial port."""

    port: str = Field("/dev/ttyUSB1", description="SiK radio serial port or pyserial URL.")
    baud: int = Field(SIK_DEFAULT_BAUD, gt=0, description="SiK SERIAL_SPEED default 57600.")


class TargetConfig(ParamsModel):
    """How the drone knows where the case is before it lowers the robot."""

    source: Literal["camera", "fixed"] = Field(
        "camera",
        description="camera: the lid marker seen from the air (TargetLocator); fixed: `xy_m`, "
        "in the autopilot's local frame (world x east, y north, as the autopilot link maps it).",
    )
    xy_m: tuple[float, float] | None = Field(
        None, description="The case's position when source is fixed."
    )
    locate_timeout_s: float = Field(
        60.0,
        gt=0.0,
        le=3600.0,
        description="Give up (no mission) if the case is not located within this time.",
    )
    locator: TargetLocatorParams = Field(default_factory=TargetLocatorParams)

    @model_validator(mode="after")
    def _fixed_needs_xy(self) -> TargetConfig:
        if self.source == "fixed" and self.xy_m is None:
            raise ValueError("source fixed needs xy_m: [x, y]")
        return self


class DroneProgramConfig(ParamsModel):
    """The drone program's devices, mission and logs."""

    link_key: Path = Field(
        description="The 32-byte MAVLink signing key shared with the robot (spibot keygen).",
    )
    tick_hz: float = Field(
        50.0, gt=5.0, le=200.0, description="Mission loop rate (the simulation's 50 Hz tick)."
    )
    log_dir: Path = Field(Path("logs"), description="Directory for the drone's MCAP logs.")
    clock: str = clock_field()
    radio: RadioConfig = Field(default_factory=RadioConfig)
    camera: OpenCvCameraConfig = Field(default_factory=OpenCvCameraConfig)
    detector: CameraDetectorConfig = Field(default_factory=CameraDetectorConfig)
    autopilot: AutopilotConfig = Field(default_factory=AutopilotConfig)
    winch: Mx64WinchConfig = Field(default_factory=Mx64WinchConfig)
    mission: DroneMissionParams = Field(default_factory=DroneMissionParams)
    mission_id: int | None = Field(
        None,
        ge=1,
        lt=MAX_EXACT_FLOAT_INT,
        description="Leave unset (null) on a real drone: each run then draws a random mission "
        "id, so a command recorded in an earlier run is never taken for this one's. Simulation "
        "only: spibot sitl sets the id spibot mission draws from the run's seed, so the same "
        "seed gives the same id (and the same signed bytes).",
    )
    target: TargetConfig = Field(default_factory=TargetConfig)


def load_drone_config(path: str | Path) -> DroneProgramConfig:
    """YAML -> DroneProgramConfig. Relative input files (the key, the camera calibration) are
    taken from the YAML's folder, so a config and its files travel together; `log_dir` is an
    output and stays relative to where the program runs."""
    config = load_model(DroneProgramConfig, path)
    base = Path(path).resolve().parent
    if not config.link_key.is_absolute():
        config = config.model_copy(update={"link_key": base / config.link_key})
    calibration = config.camera.calibration_file
    if calibration is not None and not calibration.is_absolute():
        camera = config.camera.model_copy(update={"calibration_file": base / calibration})
        config = config.model_copy(update={"camera": camera})
    return config
