"""Hardware configuration of the real SPIBOT and the functions that build its device set.

`HardwareConfig` gathers every port, pin, bus number, address and servo mapping (load it from
YAML with `load_hardware_config`). `build_hardware_robot` opens the robot's drivers
(servo bus, ultrasonic pair, FSR ADC, IMU) into a `HardwareRobot`: the runtime's
`RobotDevices` plus what closing them takes. `build_winch` opens the drone's winch. Library
objects (serial port, GPIO, SMBus) can be injected, which is how the tests run without a
Jetson; otherwise pyserial, Jetson.GPIO and smbus2 are imported only here, on demand.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import Field

from spibot.config import ParamsModel, load_model
from spibot.hardware.ads1115_fsr import Ads1115Config, Ads1115Fsr
from spibot.hardware.hcsr04 import GpioBackend, HcSr04Array, HcSr04Config, JetsonGpio
from spibot.hardware.hiwonder_bus import JOINT_NAMES, HiwonderBusConfig, HiwonderServoBus
from spibot.hardware.mpu6050 import Mpu6050, Mpu6050Config
from spibot.hardware.mx64_winch import Mx64Winch, Mx64WinchConfig
from spibot.robot.devices import RobotDevices

__all__ = [
    "JOINT_NAMES",
    "HardwareConfig",
    "HardwareRobot",
    "ServoDirectionPins",
    "build_hardware_robot",
    "build_winch",
    "load_hardware_config",
]


class ServoDirectionPins(ParamsModel):
    """Two GPIOs switching the half-duplex transceiver of the servo line (HW)."""

    tx_enable_pin: int = Field(
        13, description="BOARD pin driving TX_CON (Hiwonder's Pi board uses pin 13; est. wiring)."
    )
    rx_enable_pin: int = Field(
        7, description="BOARD pin driving RX_CON (Hiwonder's Pi board uses pin 7; est. wiring)."
    )
    active_high: bool = Field(True, description="Enable level of both lines (Hiwonder: high).")


class HardwareConfig(ParamsModel):
    """Everything the drivers need to find the real parts."""

    gpio_mode: str = Field("BOARD", description="Jetson.GPIO pin numbering: header pin numbers.")
    servo_bus: HiwonderBusConfig = Field(default_factory=HiwonderBusConfig)
    servo_direction: ServoDirectionPins | None = Field(
        default_factory=ServoDirectionPins,
        description="None for a USB servo board or single-wire adapter (echo is handled).",
    )
    ultrasonic: HcSr04Config = Field(default_factory=HcSr04Config)
    force: Ads1115Config = Field(default_factory=Ads1115Config)
    imu: Mpu6050Config = Field(default_factory=Mpu6050Config)
    winch: Mx64WinchConfig = Field(default_factory=Mx64WinchConfig)


def load_hardware_config(path: str | Path | None) -> HardwareConfig:
    """YAML -> HardwareConfig (ConfigError naming the field on a bad value)."""
    return load_model(HardwareConfig, path)


@dataclass
class HardwareRobot:
    """The real robot's drivers: `devices` for the runtime, `close()` to release them."""

    devices: RobotDevices
    ultrasonic_array: HcSr04Array | None = None
    _closers: list[Callable[[], None]] = field(default_factory=list, repr=False)

    def close(self) -> None:
        """Stop the ultrasonic thread, release pins, close ports and buses (best effort)."""
        for closer in reversed(self._closers):
            with contextlib.suppress(OSError):
                closer()

    def __enter__(self) -> HardwareRobot:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def direction_callback(gpio: GpioBackend, pins: ServoDirectionPins) -> Callable[[bool], None]:
    """True = transmit (TX_CON on, RX_CON off), False = listen."""
    on, off = pins.active_high, not pins.active_high
    gpio.setup_output(pins.tx_enable_pin, initial=off)
    gpio.setup_output(pins.rx_enable_pin, initial=on)

    def set_direction(transmit: bool) -> None:
        gpio.output(pins.tx_enable_pin, on if transmit else off)
        gpio.output(pins.rx_enable_pin, off if transmit else on)

    return set_direction


def build_hardware_robot(
    config: HardwareConfig | None = None,
    *,
    serial_port: Any | None = None,
    gpio: GpioBackend | None = None,
    smbus_factory: Callable[[int], Any] | None = None,
    start_ultrasonic_thread: bool = True,
) -> HardwareRobot:
    """Open the robot's drivers. Injected objects replace pyserial / Jetson.GPIO / smbus2.

    The rangefinders come in the order of `config.ultrasonic.sensors` (front, rear).
    """
    config = config or HardwareConfig()
    closers: list[Callable[[], None]] = []
    if gpio is None:
        gpio = JetsonGpio(config.gpio_mode)
    if smbus_factory is None:
        from smbus2 import SMBus

        smbus_factory = SMBus

    direction = None
    if config.servo_direction is not None:
        direction = direction_callback(gpio, config.servo_direction)
    if serial_port is None:
        servo_bus = HiwonderServoBus.open(config.servo_bus, direction)
    else:
        servo_bus = HiwonderServoBus(serial_port, config.servo_bus, direction)
    closers.append(servo_bus.close)

    # ADC and IMU usually share bus 1: one SMBus object per bus number.
    buses: dict[int, Any] = {}

    def bus(number: int) -> Any:
        if number not in buses:
            buses[number] = smbus_factory(number)
            closers.append(buses[number].close)
        return buses[number]

    force = Ads1115Fsr(bus(config.force.i2c_bus), config.force)
    force.configure()  # failure is counted; read() retries
    imu = Mpu6050(bus(config.imu.i2c_bus), config.imu)
    imu.initialise()

    array = HcSr04Array(gpio, config.ultrasonic)
    closers.append(array.close)  # also cleans up the GPIO pins (servo direction too)
    if start_ultrasonic_thread:
        array.start()
    ranges = [array.rangefinder(name) for name in array.names]
    devices = RobotDevices(servos=servo_bus, ranges=ranges, force=force, imu=imu)
    return HardwareRobot(devices, array, closers)


def build_winch(
    config: HardwareConfig | Mx64WinchConfig | None = None,
    *,
    port_handler: Any | None = None,
    packet_handler: Any | None = None,
) -> Mx64Winch:
    """Open the drone's winch (dynamixel_sdk unless handlers are injected) and start it up."""
    if isinstance(config, HardwareConfig):
        config = config.winch
    config = config or Mx64WinchConfig()
    if port_handler is None or packet_handler is None:
        return Mx64Winch.open(config)
    winch = Mx64Winch(port_handler, packet_handler, config)
    winch.connect()
    return winch
