"""A GpioBackend whose HC-SR04 pins answer a trigger with an echo pulse of the right width.

`EmulatedGpio` implements `spibot.hardware.hcsr04.GpioBackend`. For each emulated sensor
(`EchoSensor`: trigger pin, echo pin, `distance_m(t) -> metres | None`), a trigger pulse of at
least 10 us (HW) makes Echo rise `burst_s` after the trigger's falling edge (the 8-cycle
40 kHz burst, ~0.2 ms, plus the module's own delay: 0.45 ms, est.) and stay high for
distance x 58 us/cm (HW: cm = echo us / 58), the distance taken at the trigger's falling edge;
nothing in range (None, or beyond 4 m) holds Echo high for 38 ms, as modules that drop Echo
after ~38 ms do (HW).

Two ways to time the echo, as on the robot (`emulated.echo_timing` in the hardware config,
`spibot.emulators.bench.bench_gpio` picks the class):

- `polled` (`EmulatedGpio`): the Jetson.GPIO case. Levels are computed from the clock the
  driver polls with (pass the same fake clock in tests), so the measured width is what the
  driver's busy-polling makes of it: GIL hand-overs and a loaded CPU included when a thread
  polls in real time (tens of cm of error under load, `spibot.hardware.hcsr04`).
- `edges` (`EdgeTimedEmulatedGpio`): the libgpiod case (`spibot.hardware.gpiod_gpio`). It also
  has `time_echo` (the driver's `EdgeTimedGpio` protocol), which stamps the two echo edges the
  way the kernel does, from the trigger's own stamp and the module's physics: the width it
  returns is exactly the one the module produces for the distance at the firing time, whatever
  the scheduler does. It then blocks for the pulse's duration on the wall clock (`sleep`, the
  burst plus the echo; the full start + max window when nothing comes back, as the real read
  waits for edges that never arrive), so the ranging thread is busy as long as on hardware
  and a firing never returns before its echo could have ended; the sleep releases the GIL like
  the real read's `wait_edge_events`. Only *when* the reading is available depends on the
  machine, never its value.

Faults: `EchoSensor.dead` (Echo never rises: unplugged, the driver says `echo_missing`).
Other pins (the servo bus direction enables) just keep the level last written, so a test can
check them. Counters per sensor (both modes): fired, echoes (pulses sent back), short triggers
(< 10 us, ignored like the module).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

MIN_TRIGGER_S = 10e-6  # HW: trigger pulse >= 10 us
US_PER_CM = 58.0  # HW
NO_ECHO_S = 0.038  # HW: modules drop Echo after ~38 ms
MAX_RANGE_M = 4.0  # HW: 2 cm - 4 m

EchoTiming = Literal["edges", "polled"]


@dataclass
class EchoSensor:
    """One emulated HC-SR04 on two pins."""

    trigger_pin: int
    echo_pin: int
    distance_m: Callable[[float], float | None]
    burst_s: float = 0.00045
    dead: bool = False
    fired: int = 0
    echoes: int = 0
    short_triggers: int = 0
    _trigger_high_t: float | None = None
    _rise: float = float("inf")
    _fall: float = float("-inf")
    _width: float = 0.0  # of the last echo pulse, as the module made it

    def echo_width_s(self, t: float) -> float:
        distance = self.distance_m(t)
        if distance is None or distance > MAX_RANGE_M:
            return NO_ECHO_S
        return max(0.0, distance) * 100.0 * US_PER_CM * 1e-6

    def trigger(self, high_t: float, low_t: float) -> bool:
        """A trigger pulse from high_t to low_t: count it and schedule the echo.

        Returns whether an echo pulse follows (False: too short, or the sensor is dead)."""
        if low_t - high_t < MIN_TRIGGER_S:
            self.short_triggers += 1  # ignored, as the module does
            return False
        self.fired += 1
        self._rise, self._fall = float("inf"), float("-inf")
        if self.dead:
            return False
        self._width = self.echo_width_s(low_t)
        self._rise = low_t + self.burst_s
        self._fall = self._rise + self._width
        self.echoes += 1
        return True


@dataclass
class EmulatedGpio:
    """GpioBackend: HC-SR04 echoes on the configured pins, plain levels elsewhere (polled)."""

    sensors: dict[str, EchoSensor] = field(default_factory=dict)
    clock: Callable[[], float] = time.perf_counter
    levels: dict[int, bool] = field(default_factory=dict)
    inputs: set[int] = field(default_factory=set)
    cleaned: bool = False

    echo_timing = "polled"

    def _by_trigger(self, pin: int) -> EchoSensor | None:
        return next((s for s in self.sensors.values() if s.trigger_pin == pin), None)

    def _by_echo(self, pin: int) -> EchoSensor | None:
        return next((s for s in self.sensors.values() if s.echo_pin == pin), None)

    def setup_output(self, pin: int, initial: bool = False) -> None:
        self.levels[pin] = initial

    def setup_input(self, pin: int) -> None:
        self.inputs.add(pin)

    def output(self, pin: int, high: bool) -> None:
        was = self.levels.get(pin, False)
        self.levels[pin] = high
        sensor = self._by_trigger(pin)
        if sensor is None:
            return
        now = self.clock()
        if high and not was:
            sensor._trigger_high_t = now
        elif was and not high and sensor._trigger_high_t is not None:
            high_t, sensor._trigger_high_t = sensor._trigger_high_t, None
            sensor.trigger(high_t, now)

    def input(self, pin: int) -> bool:
        sensor = self._by_echo(pin)
        if sensor is None:
            return self.levels.get(pin, False)
        now = self.clock()
        return sensor._rise <= now < sensor._fall

    def cleanup(self) -> None:
        self.cleaned = True


@dataclass
class EdgeTimedEmulatedGpio(EmulatedGpio):
    """EmulatedGpio + `time_echo`: the echo timed from stamped edges (see the module doc).

    `clock` stamps the trigger (the kernel's CLOCK_MONOTONIC in the real backend); `sleep`
    waits out the pulse on the wall clock (a fake in tests). `output`/`input` still work, so
    a driver without `time_echo` support would see the same pins polled.
    """

    sleep: Callable[[float], None] = time.sleep

    echo_timing = "edges"

    def time_echo(
        self, trigger_pin: int, echo_pin: int, pulse_s: float, start_timeout_s: float, max_s: float
    ) -> tuple[float | None, str]:
        """Fire and time one echo from its edge stamps: (seconds, outcome), as GpiodGpio."""
        sensor = self._by_trigger(trigger_pin)
        window_s = start_timeout_s + max_s  # how long the real read waits for edges
        self.levels[trigger_pin] = False
        if sensor is None or sensor.echo_pin != echo_pin:  # nothing wired to these pins
            self.sleep(window_s)
            return None, "echo_missing"
        high_t = self.clock()
        if not sensor.trigger(high_t, high_t + pulse_s):
            self.sleep(window_s)
            return None, "echo_missing"
        low_t = high_t + pulse_s
        rise, fall = sensor._rise, sensor._fall
        if rise - low_t > start_timeout_s:
            self.sleep(window_s)
            return None, "echo_missing"
        width = sensor._width  # = fall - rise, without its rounding
        if width > max_s or fall - low_t > window_s:
            self.sleep(window_s)
            return None, "no_echo"
        self.sleep(fall - high_t)
        return width, "ok"


def make_emulated_gpio(
    sensors: dict[str, EchoSensor], clock: Callable[[], float], timing: EchoTiming = "polled"
) -> EmulatedGpio:
    """The emulated GPIO for `timing` (`emulated.echo_timing`): polled or edge-timed."""
    if timing == "edges":
        return EdgeTimedEmulatedGpio(sensors=sensors, clock=clock)
    if timing == "polled":
        return EmulatedGpio(sensors=sensors, clock=clock)
    raise ValueError(f"echo_timing must be edges or polled, not {timing!r}")
