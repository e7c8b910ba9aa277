"""The robot's device set as the onboard runtime sees it, the same in simulation and on hardware.

`spibot.sim` fills it from the MuJoCo world, `spibot.hardware.robot_devices` from the real
drivers; the runtime only uses the protocols of `spibot.devices`.
"""

from __future__ import annotations

from dataclasses import dataclass

from spibot.devices import ForceSensor, Imu, Rangefinder, ServoBus


@dataclass
class RobotDevices:
    """Servo bus, the downward rangefinders (front, rear), the tether FSR and the IMU."""

    servos: ServoBus
    ranges: list[Rangefinder]
    force: ForceSensor
    imu: Imu
