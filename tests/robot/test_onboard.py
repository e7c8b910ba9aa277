"""The onboard loop runs the same runtime against any devices: here fakes and a loop:// radio."""

from __future__ import annotations

import numpy as np

from spibot.devices import ForceReading, ImuReading, RangeReading
from spibot.link.keys import ephemeral_key
from spibot.link.serial_port import SerialRadioPort
from spibot.logs.mcap_log import read_log
from spibot.robot.devices import RobotDevices
from spibot.robot.onboard import run_onboard


class FakeClock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now

    def sleep(self, dt: float) -> None:
        self.now += dt


class FakeServos:
    def __init__(self) -> None:
        self.moves: list[tuple[np.ndarray, float]] = []

    def move(self, positions_rad, move_time_s):
        self.moves.append((np.asarray(positions_rad), move_time_s))

    def read_positions(self):
        return self.moves[-1][0] if self.moves else None

    def read_supply_v(self):
        return 11.4


class Sensor:
    def __init__(self, clock, make):
        self.clock, self.make = clock, make

    def read(self):
        return self.make(self.clock())


def test_onboard_loop_ticks_at_50_hz_commands_servos_and_logs(tmp_path):
    clock = FakeClock()
    servos = FakeServos()
    devices = RobotDevices(
        servos=servos,
        ranges=[
            Sensor(clock, lambda t: RangeReading(t, "front", 0.9)),
            Sensor(clock, lambda t: RangeReading(t, "rear", 0.9)),
        ],
        force=Sensor(clock, lambda t: ForceReading(t, 15000)),  # hanging
        imu=Sensor(clock, lambda t: ImuReading(t, (0.0, 0.0, 9.81), (0.0, 0.0, 0.0))),
    )
    radio = SerialRadioPort("loop://")
    stats = run_onboard(
        devices,
        radio,
        log_path=tmp_path / "robot.mcap",
        duration_s=2.0,
        clock=clock,
        sleep=clock.sleep,
        key=ephemeral_key(),
    )
    assert 99 <= stats.ticks <= 101 and stats.overruns == 0
    assert len(servos.moves) == stats.ticks
    assert all(m[0].shape == (12,) for m in servos.moves)
    messages = list(read_log(tmp_path / "robot.mcap"))
    topics = [topic for topic, _, _ in messages]
    assert topics.count("/robot/tick") == stats.ticks
    assert topics.count("/robot/readings") == stats.ticks
    assert "/link/robot" in topics  # heartbeats and status went out as MAVLink frames
    # The same link payload as a simulated mission's (spibot.logs.link_topics).
    frame = next(payload for topic, _, payload in messages if topic == "/link/robot")
    assert set(frame) == {"direction", "msg_type", "sysid", "compid", "hex"}


def test_onboard_loop_saves_the_signing_state_when_it_stops(tmp_path):
    # Ctrl-C or the end of a run must leave the last sent timestamp on disk: the next boot
    # signs above it even on a Jetson whose clock went back (no RTC battery).
    import json

    from spibot.link.keys import generate_key, load_key

    clock = FakeClock()
    devices = RobotDevices(
        servos=FakeServos(),
        ranges=[
            Sensor(clock, lambda t: RangeReading(t, "front", 0.9)),
            Sensor(clock, lambda t: RangeReading(t, "rear", 0.9)),
        ],
        force=Sensor(clock, lambda t: ForceReading(t, 15000)),
        imu=Sensor(clock, lambda t: ImuReading(t, (0.0, 0.0, 9.81), (0.0, 0.0, 0.0))),
    )
    key_path = generate_key(tmp_path / "link.key")
    key = load_key(key_path)
    run_onboard(
        devices,
        SerialRadioPort("loop://"),
        duration_s=12.0,  # past the first periodic save, so the final one must add to it
        clock=clock,
        sleep=clock.sleep,
        key=key,
    )
    saved = json.loads((tmp_path / "link.key.state").read_text())
    assert saved["tx"], saved
    assert max(saved["tx"].values()) == max(key.state.tx.values())  # the very last frame sent
