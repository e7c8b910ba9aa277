"""HC-SR04 ultrasonic rangefinders on GPIO (spibot.devices.Rangefinder), fired in turn.

One measurement (reference/hardware.md, "HC-SR04 ultrasonic"): a trigger pulse >= 10 us, the
module sends a 40 kHz burst and raises Echo for the round-trip time; distance cm = echo us / 58.
No echo (nothing within ~4 m; some modules drop Echo after ~38 ms) gives distance None. Two
sensors fired together hear each other, so `HcSr04Array` fires one sensor per 60 ms slot, in
turn: with front and rear each sensor refreshes every 120 ms (~8 Hz).

Timing is done by polling the echo pin against a clock. Through Jetson.GPIO a read costs tens of
microseconds (est.), i.e. ~0.5-1 cm of jitter; the 2 cm blind zone and the ~15 deg cone are the
sensor's own limits. The GPIO library is behind `GpioBackend` so tests drive a fake.

The bound that matters more: the polling runs in a Python thread (HcSr04Array.start) next to
the 50 Hz control loop, and CPython switches the GIL between threads every 5 ms
(`sys.getswitchinterval()`). While the loop holds the GIL the poller cannot see the edge, so
one reading can come out up to 5 ms x (1 cm / 58 us) = ~86 cm long (or the echo start be
missed); typical ticks hold the GIL for a few ms, so errors of tens of cm happen. A backend
that also has `time_echo` (`EdgeTimedGpio`: `spibot.hardware.gpiod_gpio.GpiodGpio`, libgpiod
v2 edge events stamped by the kernel) is used instead of polling and removes that error. The
emulated GPIO has both: `emulated.echo_timing: polled` (`spibot.emulators.gpio.EmulatedGpio`,
polled by `measure_echo_s` as Jetson.GPIO is) and `edges` (`EdgeTimedEmulatedGpio.time_echo`,
the exact width as libgpiod's stamps give it; what `spibot sitl` runs, so CPU load on the SITL
machine does not become range error).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from pydantic import Field

from spibot.config import ParamsModel
from spibot.devices import RangeReading


class GpioBackend(Protocol):
    """Digital pins by number (the numbering is the backend's: BOARD on Jetson.GPIO)."""

    def setup_output(self, pin: int, initial: bool = False) -> None: ...

    def setup_input(self, pin: int) -> None: ...

    def output(self, pin: int, high: bool) -> None: ...

    def input(self, pin: int) -> bool: ...

    def cleanup(self) -> None: ...


@runtime_checkable
class EdgeTimedGpio(Protocol):
    """A GpioBackend that can time an echo itself (kernel edge timestamps)."""

    def time_echo(
        self, trigger_pin: int, echo_pin: int, pulse_s: float, start_timeout_s: float, max_s: float
    ) -> tuple[float | None, str]: ...


class JetsonGpio:
    """GpioBackend over NVIDIA's Jetson.GPIO (imported only when built: optional dependency)."""

    def __init__(self, mode: str = "BOARD") -> None:
        try:
            import Jetson.GPIO as GPIO  # noqa: N814 - the library's own spelling
        except ModuleNotFoundError:
            raise
        except Exception as error:  # off a Jetson it raises a bare Exception on import
            raise OSError(
                f"Jetson.GPIO cannot start ({error}): not a Jetson? use gpio_backend: gpiod or "
                "emulated"
            ) from error

        self._gpio = GPIO
        GPIO.setwarnings(False)
        GPIO.setmode(getattr(GPIO, mode))
        self._pins: list[int] = []

    def setup_output(self, pin: int, initial: bool = False) -> None:
        self._gpio.setup(
            pin, self._gpio.OUT, initial=self._gpio.HIGH if initial else self._gpio.LOW
        )
        self._pins.append(pin)

    def setup_input(self, pin: int) -> None:
        self._gpio.setup(pin, self._gpio.IN)
        self._pins.append(pin)

    def output(self, pin: int, high: bool) -> None:
        self._gpio.output(pin, self._gpio.HIGH if high else self._gpio.LOW)

    def input(self, pin: int) -> bool:
        return bool(self._gpio.input(pin))

    def cleanup(self) -> None:
        if self._pins:
            self._gpio.cleanup(self._pins)
            self._pins = []


class SensorPins(ParamsModel):
    trigger_pin: int = Field(description="Output to Trig (3.3 V is enough for the module).")
    echo_pin: int = Field(description="Input from Echo through a 5 V -> 3.3 V divider/shifter.")


def _default_sensors() -> dict[str, SensorPins]:
    # 40-pin header, BOARD numbering; pins chosen clear of UART (8/10) and I2C (3/5, 27/28).
    return {
        "front": SensorPins(trigger_pin=29, echo_pin=31),
        "rear": SensorPins(trigger_pin=33, echo_pin=35),
    }


class HcSr04Config(ParamsModel):
    """Pins and timing of the ultrasonic sensors."""

    sensors: dict[str, SensorPins] = Field(
        default_factory=_default_sensors,
        description="Sensor name ('front', 'rear': paper) -> pins (BOARD numbers, project wiring).",
    )
    trigger_pulse_s: float = Field(
        12e-6, ge=10e-6, description="Trigger high time; HW: >= 10 us (2 us margin, est.)."
    )
    cycle_s: float = Field(
        0.060, ge=0.060, description="Time between two firings (any sensor); HW: >= 60 ms."
    )
    echo_start_timeout_s: float = Field(
        0.005,
        gt=0.0,
        description="Echo must rise this soon after the trigger (burst ~0.2-0.5 ms, est.); "
        "otherwise the sensor is unplugged or stuck.",
    )
    echo_max_s: float = Field(
        0.038, gt=0.0, description="Echo longer than this = no echo (HW: modules drop at ~38 ms)."
    )
    us_per_cm: float = Field(58.0, gt=0.0, description="HW: cm = echo us / 58 (~20 C air).")
    max_range_m: float = Field(4.0, gt=0.0, description="HW: 2 cm - 4 m; farther -> None.")


@dataclass
class RangeStats:
    measurements: int = 0
    no_echo: int = 0  # echo longer than echo_max_s or beyond max range: nothing in range
    echo_missing: int = 0  # echo never rose: wiring or sensor fault
    io_errors: int = 0


def echo_to_distance_m(echo_s: float, config: HcSr04Config) -> float | None:
    """Echo pulse width -> distance, None when it means 'nothing in range'."""
    if echo_s < 0.0 or echo_s >= config.echo_max_s:
        return None
    distance = echo_s * 1e6 / config.us_per_cm / 100.0
    return distance if distance <= config.max_range_m else None


def _busy_wait(clock: Callable[[], float], duration_s: float) -> None:
    # time.sleep cannot do microseconds; a short spin can.
    start = clock()
    while clock() - start < duration_s:
        pass


def measure_echo_s(
    gpio: GpioBackend, pins: SensorPins, config: HcSr04Config, clock: Callable[[], float]
) -> tuple[float | None, str]:
    """Fire one sensor and time its echo. Returns (echo seconds or None, outcome)."""
    if isinstance(gpio, EdgeTimedGpio):
        return gpio.time_echo(
            pins.trigger_pin,
            pins.echo_pin,
            config.trigger_pulse_s,
            config.echo_start_timeout_s,
            config.echo_max_s,
        )
    gpio.output(pins.trigger_pin, True)
    _busy_wait(clock, config.trigger_pulse_s)
    gpio.output(pins.trigger_pin, False)
    start = clock()
    while not gpio.input(pins.echo_pin):
        if clock() - start > config.echo_start_timeout_s:
            return None, "echo_missing"
    rise = clock()
    while gpio.input(pins.echo_pin):
        if clock() - rise > config.echo_max_s:
            return None, "no_echo"
    return clock() - rise, "ok"


SLOT_POLL_S = 0.005  # the firing thread looks at its slot clock at least this often (wall)


@dataclass
class _Slot:
    reading: RangeReading | None = None
    fresh: bool = False


class HcSr04Array:
    """Fires the configured sensors one at a time, one per `cycle_s` slot.

    Call `step()` from a loop, or `start()` a background thread (a measurement blocks up to
    ~40 ms, too long for the 20 ms control tick). `rangefinder(name)` gives the per-sensor
    spibot.devices.Rangefinder view. `clock` times the echo pulse (a fast wall clock, the
    signal's); `slot_clock` (default: `clock`) spaces the firings and `timestamp` stamps the
    readings: the program's time base, which in SITL is the simulated clock, so the sensors
    fire at their rate of simulated time whatever the machine's speed.
    """

    def __init__(
        self,
        gpio: GpioBackend,
        config: HcSr04Config | None = None,
        clock: Callable[[], float] = time.perf_counter,
        timestamp: Callable[[], float] = time.monotonic,
        slot_clock: Callable[[], float] | None = None,
    ) -> None:
        self.config = config or HcSr04Config()
        self.stats = RangeStats()
        self._gpio = gpio
        self._clock = clock
        self._timestamp = timestamp
        self._slot_clock = slot_clock or clock
        self._names = list(self.config.sensors)
        self._next = 0
        self._last_fire: float | None = None
        self._slots = {name: _Slot() for name in self._names}
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        for pins in self.config.sensors.values():
            gpio.setup_output(pins.trigger_pin, initial=False)
            gpio.setup_input(pins.echo_pin)

    @property
    def names(self) -> list[str]:
        return list(self._names)

    def fire(self, name: str) -> RangeReading:
        """Measure one sensor now (ignores the slot timing: the caller keeps them apart)."""
        pins = self.config.sensors[name]
        try:
            echo_s, outcome = measure_echo_s(self._gpio, pins, self.config, self._clock)
        except Exception:  # noqa: BLE001 - OSError, Jetson.GPIO's RuntimeError, a backend's bug:
            # counted like an I/O error; raising here would end the ranging thread for good
            echo_s, outcome = None, "io_error"
        distance = None if echo_s is None else echo_to_distance_m(echo_s, self.config)
        self.stats.measurements += 1
        if outcome == "echo_missing":
            self.stats.echo_missing += 1
        elif outcome == "io_error":
            self.stats.io_errors += 1
        elif distance is None:
            self.stats.no_echo += 1
        reading = RangeReading(t=self._timestamp(), sensor=name, distance_m=distance)
        with self._lock:
            self._slots[name] = _Slot(reading, True)
        return reading

    def step(self) -> RangeReading | None:
        """Fire the next sensor in turn if its slot has come; else None at once."""
        now = self._slot_clock()
        if self._last_fire is not None and now - self._last_fire < self.config.cycle_s:
            return None
        self._last_fire = now
        name = self._names[self._next]
        self._next = (self._next + 1) % len(self._names)
        return self.fire(name)

    def take(self, name: str) -> RangeReading | None:
        """The newest reading of `name` not yet taken."""
        with self._lock:
            slot = self._slots[name]
            if not slot.fresh:
                return None
            slot.fresh = False
            return slot.reading

    def rangefinder(self, name: str) -> HcSr04Rangefinder:
        if name not in self._slots:
            raise KeyError(f"no ultrasonic sensor named {name!r}; have {self._names}")
        return HcSr04Rangefinder(self, name)

    def start(self) -> None:
        """Run `step()` in a daemon thread until `stop()`."""
        if self._thread is not None:
            return
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="hcsr04", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
            self._thread = None

    def close(self) -> None:
        self.stop()
        self._gpio.cleanup()

    def _run(self) -> None:
        while not self._stop.is_set():
            self.step()
            wait = self.config.cycle_s - (self._slot_clock() - (self._last_fire or 0.0))
            # The slot clock may run faster or slower than the wall (SITL): look again soon.
            self._stop.wait(min(max(wait, 0.0005), SLOT_POLL_S))


@dataclass
class HcSr04Rangefinder:
    """spibot.devices.Rangefinder for one sensor of an HcSr04Array."""

    array: HcSr04Array
    name: str

    def read(self) -> RangeReading | None:
        return self.array.take(self.name)
