"""Simulated robot sensors (HC-SR04 x 2, FSR402 tether load, MPU6050) from MuJoCo state.

Each adapter implements its protocol from `spibot/devices.py` (`read()` -> newest reading or
None) and has `update(t)`, which the world calls after EVERY physics step with the sim time:
the IMU's DLPF and the FSR mount filter integrate there, and a measurement is taken only when
one is due (ray casts only at ping times). Everything is found by name (sites `us_front`,
`us_rear`, `imu`; sensors `imu_acc`, `imu_gyro`, `tether_force`), so the adapters work on any
model that follows docs/architecture.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import mujoco
import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from spibot.core import fsr_model
from spibot.core.constants import STANDARD_GRAVITY_MPS2
from spibot.core.fsr_model import ForceSensorParams
from spibot.devices import ForceReading, ImuReading, RangeReading
from spibot.world.faults import DROPPED, FaultInjector, FaultSpec, SensorFaults


def _id(model: mujoco.MjModel, kind: mujoco.mjtObj, name: str) -> int:
    idx = mujoco.mj_name2id(model, kind, name)
    if idx < 0:
        raise KeyError(f"MuJoCo model has no {kind.name.removeprefix('mjOBJ_').lower()} {name!r}")
    return idx


def _pick_fault(faults: FaultSpec | SensorFaults | None, field: str) -> FaultSpec:
    if isinstance(faults, SensorFaults):
        return getattr(faults, field)
    return faults if faults is not None else FaultSpec()


def _next_slot(t: float, first: float, period: float) -> float:
    """First time first + k*period (k integer >= 0) strictly after t."""
    if t < first:
        return first
    return first + (math.floor((t - first) / period + 1e-9) + 1) * period


# --- HC-SR04 ----------------------------------------------------------------------------------


class UltrasonicParams(BaseModel):
    """HC-SR04 (HW reference, HC-SR04 section) and the beam model used to simulate it."""

    model_config = ConfigDict(extra="forbid")

    min_range_m: float = Field(0.02, gt=0, description="Blind zone edge (HW: 2 cm).")
    max_range_m: float = Field(4.0, gt=0, description="Farthest echo (HW: 4 m).")
    cone_deg: float = Field(
        15.0, gt=0, lt=90, description="Full beam width at half sensitivity (HW: ~15 deg)."
    )
    rays_per_ring: int = Field(6, ge=3, description="Rays on each of two rings in the cone.")
    cycle_s: float = Field(
        0.0625,
        ge=0.06,
        description="Time between consecutive pings of the PAIR (HW: >= 60 ms per cycle); "
        "front and rear fire in turn, so each sensor pings every 2 * cycle_s (8 Hz).",
    )
    echo_timeout_s: float = Field(
        0.038, gt=0, description="Echo pin drops after this with no echo (HW: ~38 ms)."
    )
    resolution_m: float = Field(0.003, gt=0, description="Reading quantum (HW: ~3 mm).")
    noise_sigma_m: float = Field(
        0.003, ge=0, description="Range noise sigma, normal incidence (est.)."
    )
    noise_fraction: float = Field(
        0.002, ge=0, description="Extra noise sigma per metre of range (est., timing jitter)."
    )
    angle_noise_gain: float = Field(
        3.0, ge=0, description="Noise sigma grows by (1 + gain tan(incidence)) (est.)."
    )
    max_incidence_deg: float = Field(
        40.0,
        gt=0,
        lt=90,
        description="Surfaces tilted more than this from a ray reflect its sound away (est., "
        "HC-SR04 bench reports of flat walls lost beyond ~30-45 deg).",
    )
    min_echo_fraction: float = Field(
        0.1,
        gt=0,
        le=1,
        description="Share of the beam's (weighted) rays that must return within one burst "
        "length to trip the receiver; a smaller or more tilted reflector is not heard (est.).",
    )
    full_echo_fraction: float = Field(
        0.6,
        gt=0,
        le=1,
        description="Echo share above which a reflector is always heard; between min and "
        "this it is heard with probability share/full (small/angled surfaces drop out, est.).",
    )
    echo_window_m: float = Field(
        0.034, gt=0, description="Range spread of one 8-cycle 40 kHz burst (200 us * c / 2)."
    )
    dropout_probability: float = Field(
        0.02, ge=0, lt=1, description="Pings lost for no geometric reason (est., noise, EMI)."
    )
    blind_zone: Literal["no_echo", "garbage"] = Field(
        "no_echo",
        description="Reflector closer than min_range: 'no_echo' (the echo returns while the "
        "transducer still rings; libraries such as NewPing report 0 = no ping) or 'garbage' "
        "(a random reading in [min, 3 min]).",
    )
    air_temp_c: float = Field(20.0, description="Actual air temperature (speed of sound).")
    assumed_temp_c: float = Field(
        20.0, description="Temperature the driver assumes (HW: ~0.17 %/deg C error)."
    )


def speed_of_sound_mps(temp_c: float) -> float:
    return 331.3 * math.sqrt(1.0 + temp_c / 273.15)


def cone_rays(params: UltrasonicParams) -> tuple[np.ndarray, np.ndarray]:
    """Ray directions in the site frame (looking along -z) and their beam weights."""
    half = math.radians(params.cone_deg) / 2.0
    dirs, weights = [np.array([0.0, 0.0, -1.0])], [1.0]
    for ring, phi in enumerate((0.5 * half, half)):
        for k in range(params.rays_per_ring):
            psi = 2 * math.pi * (k + 0.5 * ring) / params.rays_per_ring
            dirs.append(
                np.array(
                    [math.sin(phi) * math.cos(psi), math.sin(phi) * math.sin(psi), -math.cos(phi)]
                )
            )
            # Gaussian beam: sensitivity halves at the cone edge.
            weights.append(math.exp(-math.log(2.0) * (phi / half) ** 2))
    w = np.array(weights)
    return np.array(dirs), w / w.sum()


def first_echo(
    dist_m: np.ndarray,
    cos_incidence: np.ndarray,
    weights: np.ndarray,
    params: UltrasonicParams,
    rng: np.random.Generator,
) -> tuple[float, float] | None:
    """Pure echo logic: the leading edge the receiver trips on, as (range, cos incidence).

    dist_m < 0 means the ray hit nothing. Rays whose returns fall within one burst length
    add up; the first group strong enough (and lucky enough) is the reading.
    """
    if rng.random() < params.dropout_probability:
        return None
    cos_max = math.cos(math.radians(params.max_incidence_deg))
    reflect = np.clip((cos_incidence - cos_max) / (1.0 - cos_max), 0.0, 1.0)
    ok = (dist_m >= 0.0) & (dist_m <= params.max_range_m) & (reflect > 0.0)
    if not ok.any():
        return None
    d, s, c = dist_m[ok], (weights * reflect)[ok], cos_incidence[ok]
    order = np.argsort(d)
    d, s, c = d[order], s[order], c[order]
    i = 0
    while i < len(d):
        window = d <= d[i] + params.echo_window_m
        window[:i] = False
        share = float(s[window].sum())
        if share >= params.min_echo_fraction and (
            share >= params.full_echo_fraction or rng.random() < share / params.full_echo_fraction
        ):
            return float(d[i]), float(c[i])
        i = int(np.flatnonzero(window)[-1]) + 1
    return None


class SimUltrasonic:
    """One HC-SR04 (`front` or `rear`) looking down along its site's -z axis."""

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        sensor: Literal["front", "rear"],
        rng: np.random.Generator,
        params: UltrasonicParams | None = None,
        faults: FaultSpec | SensorFaults | None = None,
    ) -> None:
        if sensor not in ("front", "rear"):
            raise ValueError(f"sensor must be 'front' or 'rear', not {sensor!r}")
        self.model, self.data, self.sensor = model, data, sensor
        self.params = params or UltrasonicParams()
        self._rng = rng
        self._site = _id(model, mujoco.mjtObj.mjOBJ_SITE, f"us_{sensor}")
        self._body = int(model.site_bodyid[self._site])
        self._root = int(model.body_rootid[self._body])
        # Root body of every geom: tells a hit on the robot itself without a Python lookup.
        self._geom_root = model.body_rootid[model.geom_bodyid]
        self._dirs, self._weights = cone_rays(self.params)
        p = self.params
        self._fault = FaultInjector(_pick_fault(faults, f"us_{sensor}"), rng, self._garbage)
        # Fired in turn: front in the even slots, rear in the odd ones.
        self._first_ping = 0.0 if sensor == "front" else p.cycle_s
        self._period = 2.0 * p.cycle_s
        self._next_ping = self._first_ping
        self._pending: tuple[float, RangeReading] | None = None
        self._out: RangeReading | None = None
        self._scale = speed_of_sound_mps(p.air_temp_c) / speed_of_sound_mps(p.assumed_temp_c)
        self._c = speed_of_sound_mps(p.air_temp_c)
        self._geomid = np.zeros(1, dtype=np.int32)
        self._normal = np.zeros(3)

    def _garbage(self, rng: np.random.Generator) -> float | None:
        p = self.params
        return None if rng.random() < 0.2 else float(rng.uniform(p.min_range_m, p.max_range_m))

    def update(self, t: float) -> None:
        if self._pending is not None and t >= self._pending[0]:
            self._out, self._pending = self._pending[1], None
        if t + 1e-9 >= self._next_ping:
            self._ping(t)
            self._next_ping = _next_slot(t, self._first_ping, self._period)

    def read(self) -> RangeReading | None:
        out, self._out = self._out, None
        return out

    def _cast(
        self, origin: np.ndarray, direction: np.ndarray, travelled: float
    ) -> tuple[float, float]:
        """Nearest non-robot surface along a ray: (distance or -1, cos incidence)."""
        m, d = self.model, self.data
        start = origin
        for _ in range(8):
            dist = mujoco.mj_ray(
                m, d, start, direction, None, 1, self._body, self._geomid, self._normal
            )
            if dist < 0:
                return -1.0, 0.0
            geom = int(self._geomid[0])
            if int(m.body_rootid[m.geom_bodyid[geom]]) != self._root:
                return travelled + dist, abs(float(self._normal @ direction))
            step = dist + 1e-4
            travelled += step
            start = start + step * direction
        return -1.0, 0.0

    def _cast_cone(self) -> tuple[np.ndarray, np.ndarray]:
        """All cone rays in one C call; rays stopped by the robot's own parts are re-cast
        past them (the legs and plates are not in the acoustic path: the sensor looks out of
        an opening in the body)."""
        m, d = self.model, self.data
        origin = d.site_xpos[self._site].copy()
        dirs = self._dirs @ d.site_xmat[self._site].reshape(3, 3).T
        n = len(dirs)
        geomid = np.zeros(n, dtype=np.int32)
        dist = np.zeros(n)
        normal = np.zeros(3 * n)
        cutoff = self.params.max_range_m + 0.1
        mujoco.mj_multiRay(
            m, d, origin, dirs.ravel(), None, 1, self._body, geomid, dist, normal, n, cutoff
        )
        normal = normal.reshape(n, 3)
        cos_inc = np.abs(np.einsum("ij,ij->i", normal, dirs))
        own = (geomid >= 0) & (self._geom_root[geomid] == self._root)
        for i in np.flatnonzero(own):
            step = dist[i] + 1e-4
            dist[i], cos_inc[i] = self._cast(origin + step * dirs[i], dirs[i], step)
        dist[geomid < 0] = -1.0
        return dist, cos_inc

    def _ping(self, t: float) -> None:
        p = self.params
        dist, cos_inc = self._cast_cone()
        echo = first_echo(dist, cos_inc, self._weights, p, self._rng)
        distance: float | None = None
        if echo is not None:
            rng_m, cos_inc = echo
            if rng_m < p.min_range_m:
                if p.blind_zone == "garbage":
                    distance = float(self._rng.uniform(p.min_range_m, 3 * p.min_range_m))
            else:
                tan_inc = math.sqrt(max(1.0 - cos_inc**2, 0.0)) / max(cos_inc, 1e-6)
                sigma = (p.noise_sigma_m + p.noise_fraction * rng_m) * (
                    1 + p.angle_noise_gain * tan_inc
                )
                measured = rng_m * self._scale + sigma * float(self._rng.standard_normal())
                measured = round(measured / p.resolution_m) * p.resolution_m
                distance = float(min(max(measured, p.min_range_m), p.max_range_m))
        faulted = self._fault.apply(t, distance)
        distance = None if faulted is DROPPED else faulted  # type: ignore[assignment]
        # The echo pin is high for the round trip, or until the timeout when nothing returns.
        busy = 2.0 * distance / self._c if distance is not None else p.echo_timeout_s
        self._pending = (
            t + busy + 1e-4,
            RangeReading(t=t, sensor=self.sensor, distance_m=distance),
        )


# --- FSR402 -----------------------------------------------------------------------------------


class SimForceSensor:
    """FSR402 on the tether platelet, sampled through the ADC at `params.rate_hz`.

    The tether tension comes from the `tether_force` (tendonlimitfrc) sensor; the mount filter
    integrates it at every `update`, so call it after every physics step (calling it only at
    the control tick would alias the tendon-limit chatter).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        rng: np.random.Generator,
        params: ForceSensorParams | None = None,
        faults: FaultSpec | SensorFaults | None = None,
        part: fsr_model.FsrPart | None = None,
    ) -> None:
        self.model, self.data = model, data
        self.params = params or ForceSensorParams()
        self._rng = rng
        self.part = part or fsr_model.draw_part(self.params, rng)  # truth: not for the estimator
        sid = _id(model, mujoco.mjtObj.mjOBJ_SENSOR, "tether_force")
        self._adr = int(model.sensor_adr[sid])
        self._sensordata = data.sensordata  # a view into MuJoCo's buffer, fetched once
        p = self.params
        self._fault = FaultInjector(
            _pick_fault(faults, "force"),
            rng,
            lambda g: int(g.integers(p.counts_min, p.counts_max + 1)),
        )
        self._filter: fsr_model.MountFilter | None = None
        self._slow_error = float(rng.normal(0.0, p.repeatability))
        self._last_t: float | None = None
        self._last_sample_t = 0.0
        self._period = 1.0 / p.rate_hz
        self._next_sample = 0.0
        self._out: ForceReading | None = None

    @property
    def tether_force_n(self) -> float:
        """The raw (unfiltered) tether tension now (N)."""
        return max(float(self._sensordata[self._adr]), 0.0)

    @property
    def mount_force_n(self) -> float:
        """The tension after the mount's compliance (N) (truth, for tests and logs)."""
        return self._filter.value if self._filter is not None else 0.0

    def update(self, t: float) -> None:
        raw = self.tether_force_n
        if self._filter is None:
            # Start in steady state: the world starts at rest, not mid-payout.
            self._filter = fsr_model.MountFilter(self.params.mount_tau_s, raw)
        dt = 0.0 if self._last_t is None else t - self._last_t
        self._last_t = t
        self._filter.step(raw, dt)
        if t + 1e-9 >= self._next_sample:
            # The slow error's exact step spans the whole time since the previous sample.
            self._slow_error = fsr_model.repeatability_step(
                self._slow_error, t - self._last_sample_t, self.params, self._rng
            )
            self._last_sample_t = t
            counts = fsr_model.sample_counts(
                self._filter.value, self.params, self.part, self._rng, self._slow_error
            )
            faulted = self._fault.apply(t, counts)
            if faulted is not DROPPED:
                self._out = ForceReading(t=t, adc_counts=int(faulted))  # type: ignore[arg-type]
            self._next_sample = _next_slot(t, 0.0, self._period)

    def read(self) -> ForceReading | None:
        out, self._out = self._out, None
        return out


# --- MPU6050 ----------------------------------------------------------------------------------


class ImuParams(BaseModel):
    """MPU6050 (datasheet figures; HW reference IMU section) as configured on the robot."""

    model_config = ConfigDict(extra="forbid")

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
        acc = _id(model, mujoco.mjtObj.mjOBJ_SENSOR, "imu_acc")
        gyro = _id(model, mujoco.mjtObj.mjOBJ_SENSOR, "imu_gyro")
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
        self._idx = np.r_[self._acc_adr : self._acc_adr + 3, self._gyro_adr : self._gyro_adr + 3]
        if self._gyro_adr == self._acc_adr + 3:  # the usual layout: one slice, no gather
            self._idx = slice(self._acc_adr, self._acc_adr + 6)
        self._sensordata = data.sensordata  # a view into MuJoCo's buffer, fetched once
        self._fault = FaultInjector(_pick_fault(faults, "imu"), rng, self._garbage)
        self._state: np.ndarray | None = None
        self._last_t: float | None = None
        self._alpha_dt, self._alpha = -1.0, 0.0
        self._period = 1.0 / p.rate_hz
        self._next_sample = 0.0
        self._out: ImuReading | None = None

    def _garbage(self, rng: np.random.Generator) -> tuple[tuple[float, ...], tuple[float, ...]]:
        values = (rng.integers(-32768, 32768, 6) * self._lsb).tolist()
        return tuple(values[:3]), tuple(values[3:])

    def update(self, t: float) -> None:
        raw = self._sensordata[self._idx]
        if self._state is None:
            self._state = raw.copy()  # raw may be a view of the live sensor buffer
        elif self._last_t is not None and t > self._last_t:
            dt = t - self._last_t
            if dt != self._alpha_dt:  # the DLPF's exact step, cached for the fixed timestep
                self._alpha_dt = dt
                self._alpha = 1.0 - math.exp(-2.0 * math.pi * self.params.dlpf_hz * dt)
            self._state += self._alpha * (raw - self._state)
        self._last_t = t
        if t + 1e-9 < self._next_sample:
            return
        self._next_sample = _next_slot(t, 0.0, self._period)
        x = self._map @ self._state + self._bias + self._sigma * self._rng.standard_normal(6)
        # The int16 register's range (np.minimum/maximum: np.clip's wrapper costs more here).
        codes = np.minimum(np.maximum(np.round(x / self._lsb), -32768.0), 32767.0)
        values = (codes * self._lsb).tolist()
        faulted = self._fault.apply(t, (tuple(values[:3]), tuple(values[3:])))
        if faulted is DROPPED:
            return
        acc, gyro = faulted  # type: ignore[misc]
        self._out = ImuReading(t=t, accel_mps2=acc, gyro_radps=gyro)

    def read(self) -> ImuReading | None:
        out, self._out = self._out, None
        return out


# --- the set the robot carries ----------------------------------------------------------------


@dataclass
class SimRobotSensors:
    """All robot sensors of one world, each with its own child generator of one seed."""

    us_front: SimUltrasonic
    us_rear: SimUltrasonic
    force: SimForceSensor
    imu: SimImu

    def update(self, t: float) -> None:
        """Call after every physics step."""
        self.us_front.update(t)
        self.us_rear.update(t)
        self.force.update(t)
        self.imu.update(t)


def make_robot_sensors(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    seed: int | np.random.SeedSequence,
    ultrasonic: UltrasonicParams | None = None,
    force: ForceSensorParams | None = None,
    imu: ImuParams | None = None,
    faults: SensorFaults | None = None,
) -> SimRobotSensors:
    seq = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    g = [np.random.default_rng(s) for s in seq.spawn(4)]
    return SimRobotSensors(
        us_front=SimUltrasonic(model, data, "front", g[0], ultrasonic, faults),
        us_rear=SimUltrasonic(model, data, "rear", g[1], ultrasonic, faults),
        force=SimForceSensor(model, data, g[2], force, faults),
        imu=SimImu(model, data, g[3], imu, faults),
    )
