"""Which library talks to the GPIO pins and the I2C bus: real ones, or the emulated devices.

`HardwareConfig.gpio_backend` picks `jetson` (Jetson.GPIO, polling), `gpiod` (libgpiod v2,
kernel-timestamped echo edges: `gpiod_gpio`) or `emulated`; `i2c_backend` picks `smbus2` or
`emulated`. The emulated backends (`spibot.emulators`) answer with the readings of
`EmulatedDevicesConfig`: a robot standing still on a bench, or whatever a caller sets on the
returned state object. That is how `spibot hw selftest` and `spibot robot` run without a
Jetson (serial ports take a pty path: `spibot hw emulate` serves the servo bus on one), and
how `spibot sitl` feeds the robot program its simulated sensors (`emulated.source: sitl:PATH`,
docs/sitl.md). The emulated HC-SR04s time their echo as `emulated.echo_timing` says: `polled`
(the driver polls the pin, the Jetson.GPIO case) or `edges` (stamped edges, the gpiod case:
exact under any CPU load; `spibot sitl` writes it), `spibot.emulators.gpio`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Literal

from pydantic import Field

from spibot.config import ParamsModel
from spibot.core.constants import STANDARD_GRAVITY_MPS2

GpioBackendName = Literal["jetson", "gpiod", "emulated"]
I2cBackendName = Literal["smbus2", "emulated"]
CLOCK_PATTERN = r"^(monotonic|sitl:.+)$"


def clock_field() -> Any:
    """The `clock` field of the robot's and the drone's configs (one spelling for both)."""
    return Field(
        "monotonic",
        pattern=CLOCK_PATTERN,
        description="The program's time base: monotonic (the system's monotonic clock, on "
        "hardware) or sitl:PATH (a SITL world's simulated clock, PATH its sitl.json manifest: "
        "the loop then never reads the wall clock; docs/sitl.md).",
    )


class EmulatedDevicesConfig(ParamsModel):
    """What the emulated I2C and GPIO devices read (a robot at rest on a bench, est.)."""

    distances_m: dict[str, float | None] = Field(
        default_factory=lambda: dict[str, float | None](front=0.15, rear=0.15),
        description="Ultrasonic range per sensor name; None = nothing in range. 0.15 m: the "
        "body standing on flat ground (tests/robot fakes' ground range, est.).",
    )
    fsr_volts: float = Field(
        0.005,
        description="FSR divider output (V) on the ADC input: ~5 mV unloaded (10 MOhm FSR over "
        "10 kOhm, HW), i.e. the robot standing with the tether slack.",
    )
    accel_mps2: tuple[float, float, float] = Field(
        (0.0, 0.0, STANDARD_GRAVITY_MPS2), description="Chip-frame specific force at rest: 1 g up."
    )
    gyro_radps: tuple[float, float, float] = Field(
        (0.0, 0.0, 0.0), description="Chip-frame angular rate at rest."
    )
    imu_temperature_c: float = Field(30.0, description="Die temperature (est.).")
    echo_timing: Literal["edges", "polled"] = Field(
        "polled",
        description="How the emulated HC-SR04 echo is timed: polled (the driver busy-polls the "
        "echo pin on the wall clock, as through Jetson.GPIO: a loaded CPU becomes range error) "
        "or edges (the emulated GPIO stamps the echo's edges as libgpiod's kernel does, so the "
        "width is exact whatever the load; spibot sitl's configs use it).",
    )
    source: str | None = Field(
        None,
        pattern=r"^sitl:.+",
        description="sitl:PATH: read the readings from a SITL world's sensor block instead (PATH: "
        "its sitl.json manifest, docs/sitl.md); the fields above are then unused.",
    )


def make_gpio(config: Any, emulated_state: Any | None = None) -> Any:
    """The GpioBackend `config.gpio_backend` names (config: a HardwareConfig)."""
    if config.gpio_backend == "emulated":
        from spibot.emulators.bench import bench_gpio

        return bench_gpio(config, emulated_state)
    if config.gpio_backend == "gpiod":
        from spibot.hardware.gpiod_gpio import GpiodConfig, GpiodGpio

        return GpiodGpio(config.gpiod or GpiodConfig())
    from spibot.hardware.hcsr04 import JetsonGpio

    return JetsonGpio(config.gpio_mode)


def make_smbus_factory(config: Any, emulated_state: Any | None = None) -> Callable[[int], Any]:
    """bus number -> SMBus-like object, for `config.i2c_backend`."""
    if config.i2c_backend == "emulated":
        from spibot.emulators.bench import bench_smbus_factory

        return bench_smbus_factory(config, emulated_state)
    from smbus2 import SMBus

    return SMBus
