"""The winch motor's figures in one place: the Robotis MX-64AR on its drum.

Shared by the drone's mission parameters (speed limits, overload rule), the simulated winch
(torque-speed line) and the hardware driver (unit conversions), so the three cannot drift.
Figures: ../shared/reference/hardware.md and the MX-64(2.0) e-Manual, at 11.1 V.
"""

from __future__ import annotations

import math

from pydantic import ConfigDict, Field

from spibot.config import ParamsModel


class WinchMotorSpec(ParamsModel):
    """MX-64AR at 11.1 V driving a drum of `drum_radius_m`."""

    model_config = ConfigDict(frozen=True)

    no_load_rpm: float = Field(58.0, gt=0.0, description="MX-64AR at 11.1 V (HW).")
    stall_torque_nm: float = Field(5.5, gt=0.0, description="MX-64AR at 11.1 V (HW).")
    torque_constant_nm_per_a: float = Field(
        1.41,
        gt=0.0,
        description="5.5 N.m / 3.9 A at 11.1 V stall (MX-64(2.0) e-manual; est. as linear).",
    )
    continuous_torque_fraction: float = Field(
        0.2,
        gt=0.0,
        le=1.0,
        description="Robotis e-Manual: stable motion for loads <= 1/5 of stall torque.",
    )
    drum_radius_m: float = Field(
        0.020,
        gt=0.0,
        description="Effective drum radius to the line's centre: the largest drum whose design "
        "load stays <= 1/5 of stall (275 N stall tension, 0.121 m/s no-load; the HW note's "
        "15 mm drum would cap the loaded line speed at 0.078 m/s) (est.; measure it).",
    )

    @property
    def no_load_line_speed_mps(self) -> float:
        """v0 = omega_no_load * r."""
        return self.no_load_rpm * 2.0 * math.pi / 60.0 * self.drum_radius_m

    @property
    def stall_tension_n(self) -> float:
        """T_stall = tau_stall / r."""
        return self.stall_torque_nm / self.drum_radius_m
