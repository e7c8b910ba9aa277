"""Simulated MPU6050 IMU: the MuJoCo accelerometer and gyro through the part's errors and DLPF.

Implements `spibot.devices.Imu`. Per-unit bias, scale and mounting errors are drawn once per
seed; the digital low-pass integrates at every physics step; samples are quantised to the
int16 registers.
"""

from __future__ import annotations

import math
from typing import Literal

import mujoco
import numpy as np
from pydantic import Field

from spibot.config import ParamsModel
from spibot.core.constants import STANDARD_GRAVITY_MPS2
from spibot.devices import ImuReading
from spibot.sim.block_filter import LowPassBlock
from spibot.sim.sensor_support import find_id, next_slot, pick_fault
from spibot.world.faults import DROPPED, FaultInjector, FaultSpec, SensorFaults


class ImuParams(ParamsModel):
    """MPU6050 (datasheet figures; HW reference IMU section) as configured on the robot."""

    rate_hz: float = Field(
        100.0, gt=0, description="Sample rate read by the robot (task: ~100 Hz)."
    )
    dlpf_hz: float = Field(
        44.0, gt=0, description="Digital low-pass bandwidth (MPU6050 DLPF_CFG=3: 44 Hz accel)."
    )
    accel_range_g: Literal[2, 4, 8, 16] = Field(
        8, description="+-8 g (4096 LSB/g): +-2 g saturates on landing impacts."
    )
    gyro_range_dps: Literal[250, 500, 1000, 2000] = Field(
        500, description="+-500 deg/s (65.5 LSB per deg/s): covers a tumbling robot on the wire."
    )
    accel_noise_ug_rthz: float = Field(400.0, ge=0, description="MPU6050 sheet: 400 ug/sqrt(Hz).")
    gyro_noise_dps_rthz: float = Field(
        0.005, ge=0, description="MPU6050 sheet: 0.005 deg/s/sqrt(Hz)."
    )
    accel_bias_sigma_mg: tuple[float, float, float] = Field(
        (20.0, 20.0, 30.0),
        description="Per-unit zero-g offset sigma (est.: typical parts well inside the sheet's "
        "+-50 mg x/y, +-80 mg z tolerance, which clips it; no offset calibration assumed).",
    )
    accel_bias_limit_mg: tuple[float, float, float] = Field(
        (50.0, 50.0, 80.0), description="MPU6050 sheet zero-g initial tolerance (clip)."
    )
    gyro_bias_sigma_dps: float = Field(
        0.3,
        ge=0,
        description="Residual zero-rate offset after the usual at-rest startup calibration "
        "(est.; the raw +-20 deg/s sheet tolerance is removed by it, temperature drift remains).",
    )
    scale_error_sigma: float = Field(
        0.01, ge=0, description="Per-axis sensitivity error sigma, clipped at the sheet's +-3 %."
    )
    misalignment_sigma_deg: float = Field(
        0.5, ge=0, description="Mounting misalignment per axis (est., a screwed PCB)."
    )


class SimImu:
    """MPU6050 at site `imu` from the MuJoCo `imu_acc` and `imu_gyro` sensors (IMU = body frame)."""

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        rng: np.random.Generator,
        params: ImuParams | None = None,
        faults: FaultSpec | SensorFaults | None = None,
    ) -> None:
        self.model, self.data = model, data
        self.params = p = params or ImuParams()
        self._rng = rng
        acc = find_id(model, mujoco.mjtObj.mjOBJ_SENSOR, "imu_acc")
        gyro = find_id(model, mujoco.mjtObj.mjOBJ_SENSOR, "imu_gyro")
        self._acc_adr, self._gyro_adr = int(model.sensor_adr[acc]), int(model.sensor_adr[gyro])
        # Per-unit errors, drawn once (the "part" of this seed).
        limit = np.array(p.accel_bias_limit_mg)
        bias_mg = np.clip(rng.normal(0.0, p.accel_bias_sigma_mg), -limit, limit)
        self.accel_bias_mps2 = bias_mg * 1e-3 * STANDARD_GRAVITY_MPS2
        self.gyro_bias_radps = np.radians(rng.normal(0.0, p.gyro_bias_sigma_dps, 3))
        scale = 1.0 + np.clip(rng.normal(0.0, p.scale_error_sigma, 6), -0.03, 0.03)
        angles = np.radians(rng.normal(0.0, p.misalignment_sigma_deg, 3))
        quat = np.zeros(4)
        mujoco.mju_axisAngle2Quat(
            quat, angles / max(np.linalg.norm(angles), 1e-12), np.linalg.norm(angles)
        )
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, quat)
        rot = rot.reshape(3, 3)
        # One 6x6 map for [accel, gyro]: per-axis scale times the mounting rotation.
        self._map = np.zeros((6, 6))
        self._map[:3, :3] = np.diag(scale[:3]) @ rot
        self._map[3:, 3:] = np.diag(scale[3:]) @ rot
        self._bias = np.concatenate((self.accel_bias_mps2, self.gyro_bias_radps))
        # White noise after the DLPF: sigma = density * sqrt(pi/2 * f_c) (first-order ENBW).
        enbw = math.sqrt(math.pi / 2.0 * p.dlpf_hz)
        acc_sigma = p.accel_noise_ug_rthz * 1e-6 * STANDARD_GRAVITY_MPS2 * enbw
        gyro_sigma = math.radians(p.gyro_noise_dps_rthz) * enbw
        self._sigma = np.repeat([acc_sigma, gyro_sigma], 3)
        self._lsb = np.repeat(
            [
                p.accel_range_g * STANDARD_GRAVITY_MPS2 / 32768.0,
                math.radians(p.gyro_range_dps) / 32768.0,
            ],
            3,
        )
        self._lsb_list = self._lsb.tolist()
        self._idx = np.r_[self._acc_adr : self._acc_adr + 3, self._gyro_adr : self._gyro_adr + 3]
        if self._gyro_adr == self._acc_adr + 3:  # the usual layout: one slice, no gather
            self._idx = slice(self._acc_adr, self._acc_adr + 6)
        self._sensordata = data.sensordata  # a view into MuJoCo's buffer, fetched once
        self._fault = FaultInjector(pick_fault(faults, "imu"), rng, self._garbage)
        self._state: np.ndarray | None = None
        self._last_t: float | None = None
        self._alpha_dt, self._alpha = -1.0, 0.0
        self._period = 1.0 / p.rate_hz
        self._next_sample = 0.0
        self._out: ImuReading | None = None
        self._block: LowPassBlock | None = None

    def _garbage(self, rng: np.random.Generator) -> tuple[tuple[float, ...], tuple[float, ...]]:
        values = (rng.integers(-32768, 32768, 6) * self._lsb).tolist()
        return tuple(values[:3]), tuple(values[3:])

    def update(self, t: float) -> None:
        """One physics step at sim time t (tests and tools; the world uses `advance`)."""
        raw = self._sensordata[self._idx]
        if self._state is None:
            self._state = raw.copy()  # raw may be a view of the live sensor buffer
        elif self._last_t is not None and t > self._last_t:
            dt = t - self._last_t
            if dt != self._alpha_dt:  # the DLPF's exact step, cached for the fixed timestep
                self._alpha_dt, self._alpha = dt, self._dlpf_alpha(dt)
            self._state += self._alpha * (raw - self._state)
        self._last_t = t
        if t + 1e-9 >= self._next_sample:
            self._sample(t, self._state)

    def advance(self, times: np.ndarray, rows: np.ndarray) -> None:
        """The physics steps of one tick at once: `times[k]` and `rows[k]` (data.sensordata
        after step k). Same DLPF and samples as `update` at every step (block_filter)."""
        raw = rows[:, self._idx]
        if self._state is None:
            self._state = raw[0].copy()  # as update's first call: start settled
        if self._block is None or self._block.n != len(times):
            self._block = LowPassBlock(self._dlpf_alpha(self.model.opt.timestep), len(times))
        states = self._block.run(self._state, raw)
        self._state = states[-1].copy()
        self._last_t = float(times[-1])
        for k in np.flatnonzero(times + 1e-9 >= self._next_sample):
            t = float(times[k])
            if t + 1e-9 >= self._next_sample:  # samples come at 100 Hz: one or two per tick
                self._sample(t, states[k])

    def _dlpf_alpha(self, dt: float) -> float:
        """The DLPF's exact step gain over dt (first-order, bandwidth dlpf_hz)."""
        return 1.0 - math.exp(-2.0 * math.pi * self.params.dlpf_hz * dt)

    def _sample(self, t: float, state: np.ndarray) -> None:
        self._next_sample = next_slot(t, 0.0, self._period)
        x = self._map @ state + self._bias + self._sigma * self._rng.standard_normal(6)
        # Quantised to the int16 registers on plain floats (Python's round, like np.round,
        # rounds half to even: the same codes, without four numpy calls per sample).
        values = [
            _int16(v) * lsb for v, lsb in zip((x / self._lsb).tolist(), self._lsb_list, strict=True)
        ]
        faulted = self._fault.apply(t, (tuple(values[:3]), tuple(values[3:])))
        if faulted is DROPPED:
            return
        acc, gyro = faulted  # type: ignore[misc]
        self._out = ImuReading(t=t, accel_mps2=acc, gyro_radps=gyro)

    def read(self) -> ImuReading | None:
        out, self._out = self._out, None
        return out


def _int16(v: float) -> float:
    """The register's code for v LSBs: rounded half to even (as np.round), clipped; NaN stays."""
    clipped = min(max(v, -32768.0), 32767.0)
    return float(round(clipped)) if clipped == clipped else clipped
