"""The emulated HC-SR04 echo, both ways the robot can time it: polled pins and stamped edges.

`polled` (`EmulatedGpio`) is the Jetson.GPIO case: the driver's busy-poll measures the width,
so a poller that sees the pin late measures it wrong. `edges` (`EdgeTimedEmulatedGpio`) is the
libgpiod case: `time_echo` gives the module's exact width for the distance at the firing time
and then blocks for about the pulse's duration, as the real read does.
"""

from __future__ import annotations

import threading
import time

import pytest
import yaml

from spibot.config import ConfigError
from spibot.emulators.bench import BenchState, bench_gpio, device_stats
from spibot.emulators.gpio import (
    NO_ECHO_S,
    US_PER_CM,
    EchoSensor,
    EdgeTimedEmulatedGpio,
    EmulatedGpio,
    make_emulated_gpio,
)
from spibot.hardware.hcsr04 import EdgeTimedGpio, HcSr04Array, HcSr04Config
from spibot.hardware.robot_devices import HardwareConfig, load_hardware_config

BURST_S = 0.00045


class SteppingClock:
    """A clock that advances `dt` per call: a poller that sees the pin only every dt."""

    def __init__(self, dt: float) -> None:
        self.t, self.dt = 100.0, dt

    def __call__(self) -> float:
        self.t += self.dt
        return self.t


def _sensors(distance, dead=False):
    config = HcSr04Config()
    return config, {
        name: EchoSensor(p.trigger_pin, p.echo_pin, lambda t: distance, dead=dead)
        for name, p in config.sensors.items()
    }


def _edges_array(distance, dead=False, clock=None):
    config, sensors = _sensors(distance, dead)
    slept: list[float] = []
    gpio = EdgeTimedEmulatedGpio(sensors=sensors, clock=clock or time.perf_counter)
    gpio.sleep = slept.append
    return HcSr04Array(gpio, config), gpio, slept


def test_edges_give_the_exact_width_and_block_for_the_pulse():
    array, gpio, slept = _edges_array(0.42)
    assert isinstance(gpio, EdgeTimedGpio) and not isinstance(EmulatedGpio(), EdgeTimedGpio)
    reading = array.fire("front")
    assert reading.distance_m == pytest.approx(0.42, abs=1e-9)
    width = 0.42 * 100 * US_PER_CM * 1e-6
    (waited,) = slept  # trigger pulse + burst + echo: the real read's duration
    assert waited == pytest.approx(HcSr04Config().trigger_pulse_s + BURST_S + width, abs=1e-9)
    front = gpio.sensors["front"]
    assert (front.fired, front.echoes, front.short_triggers) == (1, 1, 0)


def test_a_late_poller_measures_wrong_the_stamped_edges_do_not():
    # A poller that sees the echo pin only every 1 ms (a thread waiting for the GIL or a CPU):
    # polled, the width comes out up to 1 ms = 17 cm off; stamped, it is exact.
    config, sensors = _sensors(0.5)
    clock = SteppingClock(0.001)
    polled = HcSr04Array(EmulatedGpio(sensors=sensors, clock=clock), config, clock=clock)
    assert polled.fire("front").distance_m == pytest.approx(0.345, abs=0.001)  # 15.5 cm short
    array, _, _ = _edges_array(0.5, clock=SteppingClock(0.001))
    assert all(array.fire("front").distance_m == pytest.approx(0.5, abs=1e-9) for _ in range(5))


def test_edges_out_of_range_dead_and_short_trigger():
    array, gpio, slept = _edges_array(None)  # nothing within 4 m: Echo held high 38 ms
    assert array.fire("rear").distance_m is None and array.stats.no_echo == 1
    assert slept[-1] == pytest.approx(HcSr04Config().trigger_pulse_s + BURST_S + NO_ECHO_S)
    array, gpio, slept = _edges_array(6.0)  # beyond the range: the same
    assert array.fire("rear").distance_m is None and array.stats.no_echo == 1
    array, gpio, slept = _edges_array(0.3, dead=True)
    assert array.fire("rear").distance_m is None and array.stats.echo_missing == 1
    config = HcSr04Config()
    assert slept[-1] == pytest.approx(config.echo_start_timeout_s + config.echo_max_s)
    assert gpio.sensors["rear"].fired == 1 and gpio.sensors["rear"].echoes == 0
    pins = config.sensors["front"]
    assert gpio.time_echo(pins.trigger_pin, pins.echo_pin, 5e-6, 0.005, 0.038) == (
        None,
        "echo_missing",
    )
    assert gpio.sensors["front"].short_triggers == 1 and gpio.sensors["front"].fired == 0
    # a shorter echo_max_s than the module's 38 ms: no echo from the driver's own rule
    _, gpio, _ = _edges_array(None)
    assert gpio.time_echo(pins.trigger_pin, pins.echo_pin, 12e-6, 0.005, 0.030) == (
        None,
        "no_echo",
    )
    assert gpio.time_echo(pins.trigger_pin, 99, 12e-6, 0.005, 0.038) == (None, "echo_missing")


def test_edges_in_a_real_thread_next_to_a_gil_hog_stay_exact():
    # The ranging thread as the robot program runs it, while another thread keeps the
    # interpreter busy (the 50 Hz loop's share of the GIL, a loaded CPU): every reading exact.
    config, sensors = _sensors(1.234)
    config = config.model_copy(update={"cycle_s": 0.06})
    array = HcSr04Array(make_emulated_gpio(sensors, time.perf_counter, "edges"), config)
    stop = threading.Event()

    def hog() -> None:
        x = 0
        while not stop.is_set():
            x += 1

    threads = [threading.Thread(target=hog) for _ in range(2)]
    for thread in threads:
        thread.start()
    array.start()
    readings = []
    deadline = time.monotonic() + 3.0
    try:
        while len(readings) < 6 and time.monotonic() < deadline:
            for name in array.names:
                reading = array.take(name)
                if reading is not None:
                    readings.append(reading.distance_m)
            time.sleep(0.01)
    finally:
        array.stop()
        stop.set()
        for thread in threads:
            thread.join()
    assert len(readings) >= 4
    assert all(d == pytest.approx(1.234, abs=1e-9) for d in readings)


def test_the_hardware_config_picks_the_timing(tmp_path):
    default = HardwareConfig(gpio_backend="emulated")
    assert default.emulated.echo_timing == "polled"  # the Jetson.GPIO case, as before
    gpio = bench_gpio(default, BenchState(distances_m={"front": 0.2, "rear": 0.3}))
    assert type(gpio) is EmulatedGpio
    edges = HardwareConfig(gpio_backend="emulated", emulated={"echo_timing": "edges"})
    state = BenchState(distances_m={"front": 0.2, "rear": 0.3})
    gpio = bench_gpio(edges, state)
    assert isinstance(gpio, EdgeTimedEmulatedGpio)
    gpio.sleep = lambda s: None
    array = HcSr04Array(gpio, edges.ultrasonic)
    assert array.fire("rear").distance_m == pytest.approx(0.3, abs=1e-9)
    stats = device_stats(state)["ultrasonic_rear"]
    assert stats == {"triggers": 1, "echoes": 1, "short_triggers": 0, "echo_timing": "edges"}
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump({"gpio_backend": "emulated", "emulated": {"echo_timing": "x"}}))
    with pytest.raises(ConfigError, match="echo_timing"):
        load_hardware_config(path)
    with pytest.raises(ValueError, match="edges or polled"):
        make_emulated_gpio({}, time.perf_counter, "sometimes")  # type: ignore[arg-type]
