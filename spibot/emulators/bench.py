"""The emulated robot devices of one process, wired to the hardware config's pins and addresses.

`BenchState` holds what the emulated sensors read now (ranges per sensor, FSR volts, IMU accel
and gyro); it starts from `HardwareConfig.emulated` and anyone holding it may change it (a test
steps "hanging -> landed -> loaded", a SITL world writes its simulated readings). From it:

- `bench_gpio(config, state)`: an emulated GPIO with one HC-SR04 per `config.ultrasonic`
  sensor on its trigger/echo pins, distance from `state.distances_m[name]`; the echo timed as
  `config.emulated.echo_timing` says: `polled` (`EmulatedGpio`, the driver polls the pin, as
  through Jetson.GPIO) or `edges` (`EdgeTimedEmulatedGpio`, stamped edges, as through libgpiod:
  exact whatever the CPU load; what `spibot sitl` uses);
- `bench_smbus_factory(config, state)`: bus number -> `EmulatedSMBus`, with an ADS1115 at
  `config.force.address` (input volts from `state.fsr_volts`) on `config.force.i2c_bus` and an
  MPU6050 at `config.imu.address` on `config.imu.i2c_bus` (accel/gyro from the state, given in
  body axes and mapped back through `config.imu.axis_map` to chip axes).

`state_for(config)` is the state the config asks for: a `BenchState` from `config.emulated`,
or, with `emulated.source: sitl:PATH`, a `spibot.emulators.shared_state.SharedBenchState`
reading a SITL world's sensor block (same attributes; the chips are then paced by its sim
time, `chip_clock`). `device_stats(state)` counts what the emulated devices served.

Chips and sensors are created once per state, so repeated factory calls see the same devices.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from spibot.emulators.gpio import EchoSensor, EmulatedGpio, make_emulated_gpio
from spibot.emulators.i2c import Ads1115Emulator, EmulatedSMBus, Mpu6050Emulator, Vector

_AXES = {"x": 0, "y": 1, "z": 2}


@dataclass
class BenchState:
    """Readings of the emulated I2C/GPIO devices (body frame for the IMU)."""

    distances_m: dict[str, float | None] = field(default_factory=dict)
    fsr_volts: float = 0.005
    accel_mps2: Vector = (0.0, 0.0, 9.80665)
    gyro_radps: Vector = (0.0, 0.0, 0.0)
    imu_temperature_c: float = 30.0
    clock: Callable[[], float] = time.perf_counter  # times the echo pulses (the driver polls it)
    chip_clock: Callable[[], float] = time.monotonic  # paces the ADC and IMU (the drivers' clock)
    buses: dict[int, EmulatedSMBus] = field(default_factory=dict)
    gpio: EmulatedGpio | None = None

    @classmethod
    def from_config(cls, config: Any) -> BenchState:
        e = config.emulated
        return cls(
            distances_m=dict(e.distances_m),
            fsr_volts=e.fsr_volts,
            accel_mps2=tuple(e.accel_mps2),
            gyro_radps=tuple(e.gyro_radps),
            imu_temperature_c=e.imu_temperature_c,
        )


def body_to_chip(vector: Vector, axis_map: tuple[str, str, str]) -> Vector:
    """Invert Mpu6050's remap: body axis i = sign * chip axis named by axis_map[i]."""
    chip = [0.0, 0.0, 0.0]
    for body_index, spec in enumerate(axis_map):
        sign = -1.0 if spec[0] == "-" else 1.0
        chip[_AXES[spec[1]]] = sign * vector[body_index]
    return (chip[0], chip[1], chip[2])


def state_for(config: Any) -> Any:
    """The emulated devices' state for `config`: its bench readings, or a SITL sensor block."""
    source = config.emulated.source
    if source is not None:
        from spibot.emulators.shared_state import SharedBenchState

        return SharedBenchState.from_spec(source)
    return BenchState.from_config(config)


def device_stats(state: Any) -> dict[str, dict[str, Any]]:
    """What the emulated I2C buses and HC-SR04s served so far (SITL's device counters)."""
    stats: dict[str, dict[str, Any]] = {}
    for number, bus in sorted(state.buses.items()):
        stats[f"i2c_bus_{number}"] = dict(bus.stats.__dict__)
    if state.gpio is not None:
        for name, sensor in state.gpio.sensors.items():
            stats[f"ultrasonic_{name}"] = {
                "triggers": sensor.fired,
                "echoes": sensor.echoes,
                "short_triggers": sensor.short_triggers,
                "echo_timing": state.gpio.echo_timing,
            }
    return stats


def bench_gpio(config: Any, state: Any | None = None) -> EmulatedGpio:
    state = state or state_for(config)
    if state.gpio is None:

        def distance(name: str) -> Callable[[float], float | None]:
            return lambda t: state.distances_m.get(name)

        sensors = {
            name: EchoSensor(pins.trigger_pin, pins.echo_pin, distance(name))
            for name, pins in config.ultrasonic.sensors.items()
        }
        state.gpio = make_emulated_gpio(sensors, state.clock, config.emulated.echo_timing)
    return state.gpio


def _attach_chips(bus: EmulatedSMBus, number: int, config: Any, state: Any) -> None:
    clock = state.chip_clock  # the drivers' own clock
    if config.force.i2c_bus == number:
        bus.attach(config.force.address, Ads1115Emulator(lambda mux: state.fsr_volts, clock))
    if config.imu.i2c_bus == number:
        axis_map = tuple(config.imu.axis_map)
        bus.attach(
            config.imu.address,
            Mpu6050Emulator(
                accel_mps2=lambda t: body_to_chip(state.accel_mps2, axis_map),
                gyro_radps=lambda t: body_to_chip(state.gyro_radps, axis_map),
                temperature_c=lambda t: state.imu_temperature_c,
                clock=clock,
            ),
        )


def bench_smbus_factory(config: Any, state: Any | None = None) -> Callable[[int], EmulatedSMBus]:
    state = state or state_for(config)

    def factory(number: int) -> EmulatedSMBus:
        if number not in state.buses:
            bus = EmulatedSMBus(number)
            _attach_chips(bus, number, config, state)
            state.buses[number] = bus
        return state.buses[number]

    return factory
