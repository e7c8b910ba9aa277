"""Device protocols: the boundary between the robot/drone code and a world (sim or hardware).

Nothing above this boundary knows which world it runs in. Each `read()` returns the newest
reading since the previous call, or None when the device produced nothing new.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

# --- readings -------------------------------------------------------------------------------


@dataclass(frozen=True)
class RangeReading:
    """One HC-SR04 measurement. distance_m is None when no echo came back."""

    t: float
    sensor: str  # "front" | "rear"
    distance_m: float | None


@dataclass(frozen=True)
class ForceReading:
    """FSR402 in the tether load path, as raw ADC counts (ADS1115-style, 16-bit signed)."""

    t: float
    adc_counts: int


@dataclass(frozen=True)
class ImuReading:
    """MPU6050-style sample in the IMU frame (= body frame): specific force and angular rate."""

    t: float
    accel_mps2: tuple[float, float, float]
    gyro_radps: tuple[float, float, float]


@dataclass(frozen=True)
class WinchReading:
    """Winch state: line paid out and the load estimated from the servo current."""

    t: float
    paid_out_m: float
    line_speed_mps: float
    load_n: float


@dataclass(frozen=True)
class TargetObservation:
    """The target's pose relative to the robot, as the drone's camera measured it.

    t_capture is when the image was taken (the observation arrives later: latency).
    x_m, y_m, yaw_rad: target centre and heading in the robot body frame.
    sigma_xy_m, sigma_yaw_rad: the detector's own 1-sigma uncertainty of the position (per
    axis) and the yaw, when it gives one (None: not estimated).
    """

    t_capture: float
    x_m: float
    y_m: float
    yaw_rad: float
    sigma_xy_m: float | None = None
    sigma_yaw_rad: float | None = None


# --- robot side -----------------------------------------------------------------------------


class ServoBus(Protocol):
    """The 12 HX-35H bus servos (canonical joint order, radians from the joint zero)."""

    def move(self, positions_rad: np.ndarray, move_time_s: float) -> None: ...

    def read_positions(self) -> np.ndarray | None: ...

    def read_supply_v(self) -> float | None:
        """The newest supply voltage a servo reported (VIN_READ), V; None if none answered."""


class Rangefinder(Protocol):
    def read(self) -> RangeReading | None: ...


class ForceSensor(Protocol):
    def read(self) -> ForceReading | None: ...


class Imu(Protocol):
    def read(self) -> ImuReading | None: ...


class RadioPort(Protocol):
    """A byte stream to the peer (SiK radio serial port or its simulation)."""

    def write(self, data: bytes) -> None: ...

    def read(self) -> bytes: ...


# --- drone side -----------------------------------------------------------------------------


class Winch(Protocol):
    def set_line_speed(self, speed_mps: float) -> None:
        """Positive pays out (lowers the robot), negative reels in; clipped to the servo."""

    def read(self) -> WinchReading | None: ...


class TargetDetector(Protocol):
    def read(self) -> TargetObservation | None: ...


class DroneFlight(Protocol):
    def goto(self, x_m: float, y_m: float, altitude_m: float) -> None:
        """Hold station at a world position (the autopilot does the flying)."""

    def position(self) -> tuple[float, float, float]: ...


@dataclass(frozen=True)
class FlightStatus:
    """Who flies the drone, as a `SupervisedFlight` sees it (the autopilot interface).

    in_control: the companion computer's targets are being followed (mode, armed, heartbeat);
    reason says why not (None when in control), e.g. an operator's mode change.
    """

    t: float
    mode: str | None
    armed: bool
    in_control: bool
    reason: str | None
    heartbeat_age_s: float | None
    battery_v: float | None = None
    battery_pct: float | None = None


class SupervisedFlight(DroneFlight, Protocol):
    """A DroneFlight that can also say whether the autopilot follows it (MavlinkFlight)."""

    def status(self) -> FlightStatus: ...
