"""The robot's simulated sensor set: HC-SR04 x 2, FSR402 tether load, MPU6050, from MuJoCo state.

Each adapter implements its protocol from `spibot/devices.py` (`read()` -> newest reading or
None) and has `update(t)`, the effect of one physics step at sim time t. The world does not
call it after every step (~30 us per physics step from Python: 15 % of a grass mission,
per-call timers): it records `data.sensordata` after each physics step of a tick and hands the block
to `advance` at the tick's end (the IMU's DLPF as one matrix product, `sim.block_filter`; the
FSR mount filter as a float loop; samples at their own rates), and calls the ultrasonics only
at the steps where one has something to do (`next_event_s`: a ping, whose ray casts need that
step's state, or an echo completing). Everything is found by name (sites `us_front`,
`us_rear`, `imu`; sensors `imu_acc`, `imu_gyro`, `tether_force`), so the adapters work on any
model that follows docs/architecture.md.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from spibot.core.fsr_model import ForceSensorParams
from spibot.sim.force_sensor import SimForceSensor
from spibot.sim.imu import ImuParams, SimImu
from spibot.sim.ultrasonic import HcSr04ModelParams, SimUltrasonic
from spibot.world.faults import SensorFaults


@dataclass
class SimRobotSensors:
    """All robot sensors of one world, each with its own child generator of one seed."""

    us_front: SimUltrasonic
    us_rear: SimUltrasonic
    force: SimForceSensor
    imu: SimImu

    def update(self, t: float) -> None:
        """One physics step (tests and tools; the world uses the two below)."""
        self.us_front.update(t)
        self.us_rear.update(t)
        self.force.update(t)
        self.imu.update(t)

    def next_ultrasonic_event_s(self) -> float:
        """Sim time before which `update_ultrasonics` would do nothing."""
        return min(self.us_front.next_event_s, self.us_rear.next_event_s)

    def update_ultrasonics(self, t: float) -> None:
        """After the physics step at t, if t >= next_ultrasonic_event_s()."""
        self.us_front.update(t)
        self.us_rear.update(t)

    def advance(self, times: np.ndarray, rows: np.ndarray) -> None:
        """The FSR and IMU over one tick's physics steps (rows: data.sensordata after each)."""
        self.force.advance(times, rows)
        self.imu.advance(times, rows)


def make_robot_sensors(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    seed: int | np.random.SeedSequence,
    ultrasonic: HcSr04ModelParams | None = None,
    force: ForceSensorParams | None = None,
    imu: ImuParams | None = None,
    faults: SensorFaults | None = None,
) -> SimRobotSensors:
    """The four sensors on `model`, with generators spawned from one seed in a fixed order."""
    seq = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    g = [np.random.default_rng(s) for s in seq.spawn(4)]
    return SimRobotSensors(
        us_front=SimUltrasonic(model, data, "front", g[0], ultrasonic, faults),
        us_rear=SimUltrasonic(model, data, "rear", g[1], ultrasonic, faults),
        force=SimForceSensor(model, data, g[2], force, faults),
        imu=SimImu(model, data, g[3], imu, faults),
    )
