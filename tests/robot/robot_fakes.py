"""Fake robot devices and a fake link for runtime tests: a scripted world, no MuJoCo.

`FakeWorld` holds the clock and what the sensors should see (tether load, range to ground,
body tilt, joints blocked by a case); each fake device implements one protocol of
`spibot.devices` and stamps its readings with the world's clock. Readings carry a little
seeded noise because the estimator's health checks treat identical samples as a stuck sensor.
`FakeLink` stands in for the MAVLink endpoint: the test queues drone messages, the runtime
polls them, and everything it sends is recorded; the drone's heartbeat is heard at every poll
unless the test makes the link `silent` (then everything in both directions is lost). `FakeRadioPort.pair()` joins two real
endpoints when the MAVLink path itself is under test.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TypeVar

import numpy as np

from spibot.core.messages import AppMessage
from spibot.devices import ForceReading, ImuReading, RangeReading

GRAVITY_MPS2 = 9.81
HANGING_COUNTS = 15000  # the robot's weight on the FSR (well above the slack level ~0)
SLACK_COUNTS = 20  # tether slack after touchdown
GROUND_RANGE_M = 0.15  # ultrasonic range to the ground while standing
AIR_RANGE_M = 2.0  # range to the ground while hanging under the drone

MessageT = TypeVar("MessageT")


@dataclass
class FakeWorld:
    """What the fake sensors report; a test changes these fields between ticks."""

    t: float = 0.0
    force_counts: int = HANGING_COUNTS
    range_m: dict[str, float | None] = field(
        default_factory=lambda: {"front": AIR_RANGE_M, "rear": AIR_RANGE_M}
    )
    tilt_rad: float = 0.0  # body roll about x
    # Lift angle at which closing legs meet the case (they stall there, short of the grasp
    # posture's -1.0 rad); None = nothing under the body, every leg reaches its target.
    case_stops_lift_rad: float | None = None
    supply_v: float | None = 11.4  # the pack as VIN_READ reports it
    rng: np.random.Generator = field(default_factory=lambda: np.random.default_rng(7))

    def jitter(self, sigma: float) -> float:
        return float(self.rng.normal(0.0, sigma))


class FakeServoBus:
    """ServoBus: records every move; read_positions answers what the legs actually reached."""

    def __init__(self, world: FakeWorld) -> None:
        self.world = world
        self.moves: list[tuple[float, np.ndarray, float]] = []
        self.position_reads = 0

    def move(self, positions_rad: np.ndarray, move_time_s: float) -> None:
        self.moves.append((self.world.t, np.array(positions_rad, dtype=float), move_time_s))

    def read_positions(self) -> np.ndarray | None:
        self.position_reads += 1
        if not self.moves:
            return None
        reached = self.moves[-1][1].copy()
        if self.world.case_stops_lift_rad is not None:
            reached[1::2] = np.maximum(reached[1::2], self.world.case_stops_lift_rad)
        return reached

    def read_supply_v(self) -> float | None:
        return self.world.supply_v

    @property
    def last_joints(self) -> np.ndarray:
        return self.moves[-1][1]


class FakeRangefinder:
    """Rangefinder: one HC-SR04 looking down ("front" or "rear")."""

    def __init__(self, world: FakeWorld, sensor: str) -> None:
        self.world = world
        self.sensor = sensor

    def read(self) -> RangeReading | None:
        distance = self.world.range_m[self.sensor]
        if distance is not None:
            distance += self.world.jitter(0.002)
        return RangeReading(self.world.t, self.sensor, distance)


class FakeForceSensor:
    """ForceSensor: the FSR402 in the tether, as ADC counts."""

    def __init__(self, world: FakeWorld) -> None:
        self.world = world

    def read(self) -> ForceReading | None:
        return ForceReading(self.world.t, int(self.world.force_counts + self.world.jitter(5.0)))


class FakeImu:
    """Imu: gravity seen in a body rolled by world.tilt_rad, plus a little noise."""

    def __init__(self, world: FakeWorld) -> None:
        self.world = world

    def read(self) -> ImuReading | None:
        roll = self.world.tilt_rad
        accel = (
            self.world.jitter(0.02),
            GRAVITY_MPS2 * math.sin(roll) + self.world.jitter(0.02),
            GRAVITY_MPS2 * math.cos(roll) + self.world.jitter(0.02),
        )
        gyro = (self.world.jitter(1e-4), self.world.jitter(1e-4), self.world.jitter(1e-4))
        return ImuReading(self.world.t, accel, gyro)


class FakeRadioPort:
    """RadioPort: one end of a lossless, instant byte pipe (`pair()` makes both ends)."""

    def __init__(self) -> None:
        self.peer: FakeRadioPort | None = None
        self.incoming = bytearray()
        self.bytes_written = 0

    @classmethod
    def pair(cls) -> tuple[FakeRadioPort, FakeRadioPort]:
        a, b = cls(), cls()
        a.peer, b.peer = b, a
        return a, b

    def write(self, data: bytes) -> None:
        self.bytes_written += len(data)
        if self.peer is not None:
            self.peer.incoming += data

    def read(self) -> bytes:
        data, self.incoming = bytes(self.incoming), bytearray()
        return data


class FakeLink:
    """The runtime's link endpoint: queued drone messages in, sent messages recorded."""

    def __init__(self) -> None:
        self.inbox: list[AppMessage] = []
        self.sent: list[tuple[float, AppMessage]] = []
        self.texts: list[tuple[float, str]] = []
        self.lost: list[tuple[float, AppMessage]] = []  # sent while silent: never arrived
        self.ticks = 0
        self.silent = False
        self.last_peer_heartbeat_t: float | None = None

    def deliver(self, *messages: AppMessage) -> None:
        """Hand these to the runtime at its next poll."""
        self.inbox.extend(messages)

    def send(self, msg: AppMessage, t: float) -> object:
        (self.lost if self.silent else self.sent).append((t, msg))
        return None

    def send_text(self, text: str, t: float) -> None:
        if not self.silent:
            self.texts.append((t, text))

    def poll(self, t: float) -> list[AppMessage]:
        messages, self.inbox = self.inbox, []
        if self.silent:
            return []
        self.last_peer_heartbeat_t = t
        return messages

    def tick(self, t: float) -> None:
        self.ticks += 1

    def sent_of(self, kind: type[MessageT]) -> list[MessageT]:
        """The messages of one type the runtime sent, in order."""
        return [msg for _, msg in self.sent if isinstance(msg, kind)]
