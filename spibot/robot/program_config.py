"""`spibot robot --config FILE.yaml`: the robot program's behaviour parameters.

The sections of `spibot mission --config` that the robot's side of a mission uses, with the
same names and fields: `runtime` (`RuntimeParams`: the loop's tick, the status rate, the link
failsafe, the behaviours and their gait, the estimator) and `selection` (`SelectionParams`: the
affordance x goal-proximity rule the planner is built with). Either may be left out (its
defaults). `spibot sitl` writes this file from its `--config` (`robot/params.yaml`), so a SITL
run's robot program runs with the parameters the in-process mission would give it.

The hardware (ports, pins, servo ids, calibration) stays in `--hardware-config`; the FSR
levels measured by `spibot hw calibrate` are applied on top of `runtime.estimator`
(`spibot.robot.onboard.calibrated_params`). A section the robot does not use (`drone`, `link`,
`world`, ...) is refused with a message saying where it belongs.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pydantic import Field, model_validator

from spibot.config import ParamsModel, load_model
from spibot.core.selection import SelectionParams
from spibot.robot.runtime import RuntimeParams

SECTIONS = ("runtime", "selection")


class RobotProgramParams(ParamsModel):
    """What `spibot robot --config` reads (see the module docstring)."""

    runtime: RuntimeParams = Field(
        default_factory=RuntimeParams,
        description="The robot runtime: tick, status rate, link failsafe, behaviours, estimator.",
    )
    selection: SelectionParams = Field(
        default_factory=SelectionParams,
        description="The planner's selection rule (C_a, C_d, T_d, D, tilt threshold, ...).",
    )

    @model_validator(mode="before")
    @classmethod
    def _robot_sections_only(cls, data: Any) -> Any:
        if isinstance(data, dict):
            others = sorted(str(k) for k in data if k not in SECTIONS)
            if others:
                raise ValueError(
                    f"section(s) {', '.join(others)} are not the robot's: spibot robot --config "
                    f"takes {' and '.join(SECTIONS)} (the drone's mission parameters go in "
                    "drone.yaml's `mission`, the hardware in --hardware-config)"
                )
        return data

    def summary(self, source: Path | None) -> dict[str, Any]:
        """For the program's summary: where the parameters came from and what they were."""
        return {
            "source": None if source is None else str(source),
            **self.model_dump(mode="json"),
        }


def load_robot_params(path: str | Path | None) -> RobotProgramParams:
    """YAML -> RobotProgramParams (None: the defaults); ConfigError naming the field."""
    return load_model(RobotProgramParams, path)
