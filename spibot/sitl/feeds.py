"""The emulated devices of a SITL world, fed from the simulation once per control tick.

- `ServoFeed`: the 12 HX-35H servos (`spibot.emulators.hiwonder`) on one pty. POS_READ answers
  with the simulated joint angle of the tick (a snapshot taken after each physics step, through
  the robot config's joint <-> unit calibration); MOVE_TIME_WRITEs are collected as they
  arrive and applied to the simulated bus (`SimServoBus.move`) at the tick boundary, before
  the next physics step: the same moment a simulated mission's runtime moves its servos.
- `WinchFeed`: the MX-64AR (`spibot.emulators.dynamixel`) on one pty. The drone's driver
  flies it in Extended Position mode (goal = an end stop at Profile Velocity, or goal =
  present to hold); at the tick boundary the world turns Goal Position / Profile Velocity /
  Torque Enable into the simulated winch's commanded line speed (never past the goal), and
  after the step it writes the simulated drum back: Present Position from the line paid
  out, Present Velocity from the line speed, Present Current from the winch's sensed load
  (tension x drum radius / Kt, signed as the driver reads it).
- `SensorFeed`: the robot's I2C/GPIO readings into the shared sensor block
  (`spibot.emulators.shared_state`): the simulated ultrasonic pair's latest ranges (their beam
  model, noise and rate), the FSR's ADC counts turned back into divider volts (ADS1115 at
  +-6.144 V: the driver reads the same counts), the simulated IMU's latest sample.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np

from spibot.core.leg_geometry import N_JOINTS
from spibot.emulators.dynamixel import AMPS_PER_UNIT, NO_LOAD_RPM, RPM_PER_UNIT, Mx64Emulator
from spibot.emulators.hiwonder import HiwonderBusEmulator
from spibot.emulators.shared_state import SensorBlock, SensorValues
from spibot.hardware import hiwonder_protocol as hp
from spibot.hardware.ads1115_fsr import Ads1115Config
from spibot.hardware.hiwonder_bus import HiwonderBusConfig, JointCalibration, unit_to_joint
from spibot.hardware.mx64_winch import Mx64WinchConfig, counts_to_line_m, line_m_to_counts
from spibot.sim.world import SimWorld
from spibot.sitl.lines import PtyLine

ADDR_TORQUE, ADDR_PROFILE_VELOCITY, ADDR_GOAL = 64, 112, 116
IMU_TEMPERATURE_C = 30.0  # the die temperature the emulated MPU6050 reports (est.)


class ServoFeed:
    """The servo bus pty, its emulator, and the sim servos behind it."""

    def __init__(self, world: SimWorld, bus: HiwonderBusConfig) -> None:
        self.world = world
        self.cal = JointCalibration.from_config(bus)
        self.emulator = HiwonderBusEmulator.with_ids(list(self.cal.ids), on_move=self._on_move)
        self._index = {servo_id: i for i, servo_id in enumerate(self.cal.ids)}
        self._units = np.zeros(N_JOINTS)
        for servo_id, index in self._index.items():
            self.emulator.servos[servo_id].position_source = self._source(index)
            self.emulator.servos[servo_id].vin_mv = self._vin_mv
        self._pending: dict[int, tuple[int, int]] = {}
        self.moves_applied = 0
        self.line = PtyLine("servo_bus", self.emulator)
        self.snapshot()

    def _source(self, index: int) -> Callable[[float], float]:
        return lambda t: float(self._units[index])

    def _on_move(self, servo_id: int, units: int, time_ms: int, t: float) -> None:
        index = self._index.get(servo_id)
        if index is not None:
            self._pending[index] = (units, time_ms)

    def _vin_mv(self) -> float:
        volts = self.world.servos.read_supply_v()
        return 0.0 if volts is None else volts * 1000.0

    def snapshot(self) -> None:
        """The joint angles after the physics step, as servo units (what POS_READ returns)."""
        q = self.world.servos.read_positions()  # the sim's POS_READ (0.24 deg quanta)
        if q is None:
            return  # rebooting after a brown-out: the last angles stand
        c = self.cal
        self._units = (
            hp.UNITS_CENTRE + c.offset_units + c.direction * (q - c.zero_rad) / (hp.RAD_PER_UNIT)
        )

    def apply(self) -> None:
        """The moves that arrived this tick, onto the sim servos (one move: a common time)."""
        if not self._pending:
            return
        target = self.world.servos.target
        move_ms = 0
        for index, (units, time_ms) in self._pending.items():
            target[index] = unit_to_joint(units, self.cal, index)
            move_ms = max(move_ms, time_ms)
        self.world.servos.move(target, move_ms / 1000.0)
        self._pending.clear()
        self.moves_applied += 1

    def counters(self) -> dict[str, int]:
        stats = self.emulator.stats
        return {
            **self.line.stats.to_dict(),
            "requests": stats.requests,
            "replies": stats.replies,
            "ignored": stats.ignored,
            "moves_applied": self.moves_applied,
        }


class WinchFeed:
    """The winch pty, its emulator, and the sim winch behind it."""

    def __init__(self, world: SimWorld, winch: Mx64WinchConfig, tick_s: float) -> None:
        self.world, self.config, self.tick_s = world, winch, tick_s
        self._counts = 0.0
        self._velocity = 0.0
        self._current = 0.0
        self.emulator = Mx64Emulator(
            servo_id=winch.servo_id,
            position_source=lambda t: self._counts,
            velocity_source=lambda t: self._velocity,
            load_current_a=lambda t: self._current,
        )
        self.line = PtyLine("winch", self.emulator)
        self.commanded_mps = 0.0
        self.snapshot()

    def _line_m_to_counts(self, m: float) -> float:
        return self.config.payout_direction * line_m_to_counts(m, self.config.motor.drum_radius_m)

    def snapshot(self) -> None:
        """Present Position / Velocity / Current from the sim winch after the physics step."""
        winch, motor = self.world.winch, self.config.motor
        self._counts = self._line_m_to_counts(winch.paid_out_m)
        self._velocity = self._line_m_to_counts(winch.line_speed_mps)
        reading = winch.read()
        if reading is not None:
            # The driver reads load = -direction * Kt * I / r: invert it (a wire cannot push).
            amps = -self.config.payout_direction * reading.load_n * motor.drum_radius_m
            self._current = amps / motor.torque_constant_nm_per_a
            self._current = round(self._current / AMPS_PER_UNIT) * AMPS_PER_UNIT

    def apply(self) -> None:
        """Goal Position / Profile Velocity / Torque Enable -> the sim winch's line speed."""
        e, drum = self.emulator, self.config.motor.drum_radius_m
        if not e.table[ADDR_TORQUE]:
            self.commanded_mps = 0.0
        else:
            error_counts = e.get(ADDR_GOAL, 4) - self._counts
            profile = e.get(ADDR_PROFILE_VELOCITY, 4, signed=False)
            rpm = NO_LOAD_RPM if profile == 0 else min(profile * RPM_PER_UNIT, NO_LOAD_RPM)
            speed = rpm / 60.0 * 2.0 * math.pi * drum
            remaining = abs(counts_to_line_m(error_counts, drum))
            speed = min(speed, remaining / self.tick_s)
            sense = math.copysign(1.0, error_counts) if error_counts else 0.0
            self.commanded_mps = self.config.payout_direction * sense * speed
        self.world.winch.set_line_speed(self.commanded_mps)

    def counters(self) -> dict[str, int]:
        return {**self.line.stats.to_dict(), "instructions": len(self.emulator.instructions)}


class SensorFeed:
    """The sim's robot sensors into the shared block the robot's emulated I2C/GPIO read."""

    def __init__(self, world: SimWorld, path: Path, adc: Ads1115Config) -> None:
        self.world = world
        self.volts_per_count = adc.pga_fsr_v / 32768.0
        self._ranges: list[float | None] = [None, None]
        self._fsr_volts = 0.0
        self._accel = (0.0, 0.0, 9.80665)
        self._gyro = (0.0, 0.0, 0.0)
        self.block = SensorBlock.create(path, self._values(0, 0.0))

    def _values(self, tick: int, t: float) -> SensorValues:
        front, rear = self._ranges
        return SensorValues(
            tick, t, (front, rear), self._fsr_volts, self._accel, self._gyro, IMU_TEMPERATURE_C
        )

    def publish(self, tick: int, t: float) -> None:
        sensors = self.world.sensors
        for i, rangefinder in enumerate(self.world.rangefinders):
            reading = rangefinder.read()
            if reading is not None:
                self._ranges[i] = reading.distance_m
        force = sensors.force.read()
        if force is not None:
            self._fsr_volts = force.adc_counts * self.volts_per_count
        imu = sensors.imu.read()
        if imu is not None:
            self._accel, self._gyro = tuple(imu.accel_mps2), tuple(imu.gyro_radps)  # type: ignore[assignment]
        self.block.write(self._values(tick, t))

    def counters(self) -> dict[str, int]:
        return {"writes": self.block.writes}
