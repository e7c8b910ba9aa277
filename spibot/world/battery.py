"""The robot's 3S LiPo under the servos' current: terminal voltage and what it does to them.

reference/hardware.md: 11.1 V 3S 3400 mAh; HX-35H 3.4 N.m stall and 0.18 s/60 deg at 11.1 V.
A DC servo's stall torque and no-load speed both scale with its supply voltage, so a sagging
pack makes every servo weaker and slower at once. The pack is an open-circuit voltage behind
an internal resistance: V = V_oc - I R, with the current drawn in proportion to the torque
the servos deliver (I = I_idle + sum |tau| / k_t, k_t from the stall figures). A healthy pack
(~0.05 ohm) loses < 0.5 V under the gait; an aged or cold one (0.3-1 ohm) loses volts, and
below the servos' brown-out voltage they reset and go limp until it recovers. A reset takes
`reboot_s` (the controller restarts; est.): without it the model browned out and recovered on
alternate 2 ms physics steps (limp draws nothing), a 250 Hz flicker no servo does.
"""

from __future__ import annotations

from pydantic import Field

from spibot.config import ParamsModel


class BatteryParams(ParamsModel):
    """The 3S pack and the servos' electrical figures."""

    open_circuit_v: float = Field(
        11.4, gt=0, description="3S LiPo at ~50 % charge (3.8 V/cell, est.; 11.1 V nominal)."
    )
    nominal_v: float = Field(11.1, gt=0, description="Voltage of the servo datasheet figures.")
    idle_current_a: float = Field(
        1.5, ge=0, description="Jetson, sensors and the 12 idle servos (est.)."
    )
    stall_current_a: float = Field(
        3.0, gt=0, description="HX-35H current at its 3.4 N.m stall, 11.1 V (est.)."
    )
    stall_torque_nm: float = Field(3.4, gt=0, description="HX-35H stall torque (hardware.md).")
    brownout_v: float = Field(
        6.5, gt=0, description="Below this the servos' controllers reset: limp (est.)."
    )
    recover_v: float = Field(7.5, gt=0, description="They come back above this (est.).")
    reboot_s: float = Field(
        0.3, ge=0, description="A browned-out servo controller restarts for this long (est.)."
    )


class BatteryModel:
    """`update(torques_nm, resistance_ohm, t)` -> the servos' voltage scale (0 = browned out)."""

    def __init__(self, params: BatteryParams | None = None) -> None:
        self.p = params or BatteryParams()
        self.voltage_v = self.p.open_circuit_v
        self.browned_out = False
        self.min_voltage_v = self.voltage_v
        self.brownouts = 0
        self._t_brownout = -1e9

    def update(self, abs_torque_sum_nm: float, resistance_ohm: float, t: float = 0.0) -> float:
        """Terminal voltage for this load at time t; returns V / V_nominal, or 0 while browned
        out (from the dip until `reboot_s` later and the pack back above `recover_v`)."""
        p = self.p
        current = p.idle_current_a + abs_torque_sum_nm * p.stall_current_a / p.stall_torque_nm
        self.voltage_v = max(0.0, p.open_circuit_v - current * resistance_ohm)
        self.min_voltage_v = min(self.min_voltage_v, self.voltage_v)
        if self.voltage_v < p.brownout_v and not self.browned_out:
            self.browned_out = True
            self.brownouts += 1
            self._t_brownout = t
        elif (
            self.browned_out and self.voltage_v > p.recover_v and t - self._t_brownout >= p.reboot_s
        ):
            self.browned_out = False
        if self.browned_out:
            return 0.0
        return min(1.0, self.voltage_v / p.nominal_v)
