"""HC-SR04 driver against a fake GPIO that produces echo pulses on a fake clock."""

from __future__ import annotations

import threading
import time

import pytest
from hw_fakes import FakeClock

from spibot.hardware.hcsr04 import HcSr04Array, HcSr04Config, echo_to_distance_m

ECHO_DELAY_S = 0.0004  # burst time before Echo rises (est. for the fake)


class FakeSonarGpio:
    """Trigger pins start a measurement on their falling edge; echo pins answer per `targets`.

    targets[name]: distance in m, "none" (Echo held 38 ms+: nothing in range) or "dead"
    (Echo never rises).
    """

    def __init__(self, config: HcSr04Config, clock: FakeClock, targets: dict) -> None:
        self.clock = clock
        self.targets = targets
        self.by_trigger = {p.trigger_pin: n for n, p in config.sensors.items()}
        self.by_echo = {p.echo_pin: n for n, p in config.sensors.items()}
        self.outputs: set[int] = set()
        self.inputs: set[int] = set()
        self.level: dict[int, bool] = {}
        self.trigger_rise: dict[int, float] = {}
        self.pulse_widths: list[float] = []
        self.fired: list[tuple[float, str]] = []
        self.echo_window: dict[str, tuple[float, float]] = {}
        self.fail_input = False
        self.cleaned = False
        self.lock = threading.Lock()

    def setup_output(self, pin: int, initial: bool = False) -> None:
        self.outputs.add(pin)
        self.level[pin] = initial

    def setup_input(self, pin: int) -> None:
        self.inputs.add(pin)

    def output(self, pin: int, high: bool) -> None:
        assert pin in self.outputs
        now = self.clock.t
        if high and not self.level.get(pin):
            self.trigger_rise[pin] = now
        if not high and self.level.get(pin) and pin in self.by_trigger:
            self.pulse_widths.append(now - self.trigger_rise[pin])
            name = self.by_trigger[pin]
            # No other sensor's echo may still be in flight: they would hear each other.
            for other, (_, end) in self.echo_window.items():
                assert other == name or end < now, "sensors fired together"
            self.fired.append((now, name))
            target = self.targets[name]
            if target == "dead":
                self.echo_window[name] = (float("inf"), float("-inf"))
            else:
                width = 0.045 if target == "none" else target * 100 * 58e-6
                start = now + ECHO_DELAY_S
                self.echo_window[name] = (start, start + width)
        self.level[pin] = high

    def input(self, pin: int) -> bool:
        if self.fail_input:
            raise OSError(5, "Input/output error")
        assert pin in self.inputs
        start, end = self.echo_window.get(self.by_echo[pin], (0.0, -1.0))
        return start <= self.clock() < end

    def cleanup(self) -> None:
        self.cleaned = True


def make(targets, **cfg):
    config = HcSr04Config(**cfg)
    clock = FakeClock(dt=2e-6)
    gpio = FakeSonarGpio(config, clock, targets)
    array = HcSr04Array(gpio, config, clock=clock, timestamp=lambda: clock.t)
    return array, gpio, clock


@pytest.mark.parametrize("distance", [0.05, 0.137, 1.0, 3.9])
def test_distance_from_echo_width(distance):
    array, gpio, _ = make({"front": distance, "rear": 0.5})
    reading = array.fire("front")
    assert reading.sensor == "front"
    # Polling costs a few us per loop -> well under 1 mm at 58 us/cm.
    assert reading.distance_m == pytest.approx(distance, abs=2e-3)
    assert gpio.pulse_widths[-1] >= 10e-6


def test_no_echo_and_out_of_range_give_none():
    array, _, clock = make({"front": "none", "rear": 4.5})
    assert array.fire("front").distance_m is None
    clock.advance(0.061)  # fire() leaves the spacing to the caller
    assert array.fire("rear").distance_m is None
    assert array.stats.no_echo == 2


def test_dead_sensor_gives_none_and_is_counted_separately():
    array, _, _ = make({"front": "dead", "rear": 1.0})
    assert array.fire("front").distance_m is None
    assert array.stats.echo_missing == 1 and array.stats.no_echo == 0


def test_gpio_error_is_counted():
    array, gpio, _ = make({"front": 1.0, "rear": 1.0})
    gpio.fail_input = True
    assert array.fire("front").distance_m is None
    assert array.stats.io_errors == 1


def test_sensors_fire_in_turn_one_per_cycle():
    array, gpio, clock = make({"front": 1.2, "rear": 0.3})
    front = array.rangefinder("front")
    rear = array.rangefinder("rear")
    assert array.step().sensor == "front"
    assert array.step() is None  # the 60 ms slot has not passed
    clock.advance(0.061)
    assert array.step().sensor == "rear"
    clock.advance(0.061)
    assert array.step().sensor == "front"
    names = [n for _, n in gpio.fired]
    assert names == ["front", "rear", "front"]
    times = [t for t, _ in gpio.fired]
    assert min(b - a for a, b in zip(times, times[1:], strict=False)) >= 0.060
    r = front.read()
    assert r is not None and r.distance_m == pytest.approx(1.2, abs=2e-3)
    assert front.read() is None  # nothing new since
    assert rear.read().distance_m == pytest.approx(0.3, abs=2e-3)


def test_unknown_sensor_name():
    array, _, _ = make({"front": 1.0, "rear": 1.0})
    with pytest.raises(KeyError):
        array.rangefinder("left")


def test_background_thread_produces_readings_and_stops():
    array, gpio, _ = make({"front": 0.8, "rear": 0.8}, cycle_s=0.06)
    array.start()
    try:
        view = array.rangefinder("front")
        deadline = time.monotonic() + 5.0
        reading = None
        while reading is None and time.monotonic() < deadline:
            reading = view.read()
            time.sleep(0.001)
    finally:
        array.close()
    assert reading is not None and reading.distance_m == pytest.approx(0.8, abs=2e-3)
    assert gpio.cleaned


def test_pure_conversion():
    cfg = HcSr04Config()
    assert echo_to_distance_m(5800e-6, cfg) == pytest.approx(1.0)
    assert echo_to_distance_m(0.0381, cfg) is None
    assert echo_to_distance_m(4.01 * 5800e-6, cfg) is None
