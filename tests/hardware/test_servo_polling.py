"""PolledServoBus: one position read per tick, complete sweeps, a silent bus probed once a second."""

from __future__ import annotations

import numpy as np
import pytest

from spibot.emulators.hiwonder import HiwonderBusEmulator
from spibot.emulators.serial_link import InMemorySerial
from spibot.hardware import hiwonder_protocol as hp
from spibot.hardware.hiwonder_bus import HiwonderServoBus
from spibot.hardware.servo_polling import PolledServoBus
from spibot.robot.device_watch import DeviceWatch, fault_text


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t

    def advance(self, dt: float) -> None:
        self.t += dt


def polled(fault=None):
    emulator = HiwonderBusEmulator.with_ids(range(1, 13), fault=fault)
    clock = Clock()
    port = InMemorySerial(emulator, clock, advance=clock.advance)
    bus = HiwonderServoBus(port, clock=clock)
    return PolledServoBus(bus, clock=clock), emulator, clock


def test_a_sweep_takes_twelve_calls_of_one_read_each():
    view, _, clock = polled()
    results = []
    for _ in range(12):
        clock.advance(0.02)
        results.append(view.read_positions())
    assert all(r is None for r in results[:11])
    assert np.allclose(results[11], 0.0) and view.bus.stats.replies == 12
    assert view.health().state == "ok" and view.health().answering == 12


def test_a_stale_sweep_starts_again():
    view, _, clock = polled()
    for _ in range(5):
        clock.advance(0.02)
        view.read_positions()
    clock.advance(0.5)  # the runtime stopped asking
    for _ in range(11):
        clock.advance(0.02)
        assert view.read_positions() is None
    clock.advance(0.02)
    assert view.read_positions() is not None
    assert view.bus.stats.replies == 5 + 12


def test_a_silent_bus_costs_one_short_timeout_a_second():
    view, _, clock = polled(fault="silent")
    spent = []
    for _ in range(150):  # 3 s of 20 ms ticks
        clock.advance(0.02)
        before = clock()
        assert view.read_positions() is None
        spent.append(clock() - before)
    reads = view.bus.stats.timeouts
    assert reads <= 3 + 3  # three to decide it is silent, then one probe a second
    assert max(spent) <= view.config.tick_reply_timeout_s + 0.003
    assert view.health().state == "silent"


def test_garbage_is_told_from_silence_and_recovery_is_seen():
    view, emulator, clock = polled(fault="garbage")
    for _ in range(10):
        clock.advance(0.02)
        view.read_positions()
    assert view.health().state == "garbage"
    emulator.fault = None
    for _ in range(60):
        clock.advance(0.02)
        view.read_positions()
    assert view.health().state == "ok"


def test_device_watch_reports_changes_once():
    watch = DeviceWatch(log_period_s=1.0)
    texts, log_now = watch.update({"servo_bus": {"state": "ok"}}, 0.0)
    assert texts == [] and log_now
    texts, log_now = watch.update({"servo_bus": {"state": "silent", "timeouts": 3}}, 0.02)
    assert texts == ["servo_bus silent (3 timeouts)"] and log_now
    texts, log_now = watch.update({"servo_bus": {"state": "silent", "timeouts": 4}}, 0.04)
    assert texts == [] and not log_now
    texts, _ = watch.update({"servo_bus": {"state": "ok"}}, 2.0)
    assert texts == ["servo_bus ok again"] and watch.faults == {"servo_bus": 1}
    assert fault_text("imu", {"state": "errors", "io_errors": 5}) == "imu errors (5 io errors)"


def test_stalled_by_position_is_pure():
    assert not hp.stalled_by_position(600, 560, move_done=False, threshold_units=33)
    assert hp.stalled_by_position(600, 560, move_done=True, threshold_units=33)
    assert not hp.stalled_by_position(600, 590, move_done=True, threshold_units=33)
    assert not hp.stalled_by_position(float("nan"), 560, move_done=True, threshold_units=33)


def test_vin_limit_write_frame():
    frame = hp.vin_limit_write(1, 9000, 12900)
    assert frame[4] == hp.Command.VIN_LIMIT_WRITE and frame[3] == 7
    assert frame[5:9] == (9000).to_bytes(2, "little") + (12900).to_bytes(2, "little")
    with pytest.raises(hp.ProtocolError):
        hp.vin_limit_write(1, 13000, 12000)


def test_the_supply_is_read_from_one_servo_at_most_twice_a_second():
    view, emulator, clock = polled()
    for servo in emulator.servos.values():
        servo.vin_mv = 10800.0
    replies = view.bus.stats.replies
    readings = []
    for _ in range(50):  # one second of 50 Hz ticks
        clock.advance(0.02)
        readings.append(view.read_supply_v())
    assert readings[0] == pytest.approx(10.8)
    assert all(r == pytest.approx(10.8) for r in readings)  # the newest between reads
    assert view.bus.stats.replies - replies == 2  # one VIN_READ per 0.5 s
