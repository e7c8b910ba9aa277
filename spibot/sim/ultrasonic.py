"""Simulated HC-SR04 ultrasonic rangefinder: a cone of rays cast down from its MuJoCo site.

Implements `spibot.devices.Rangefinder`. The beam is a Gaussian cone of rays; echoes from
surfaces tilted too far are lost, returns within one burst length add up, the first group
strong enough trips the receiver (`first_echo`, pure). The front and rear sensors fire in turn.
The physics figures are `HcSr04ModelParams` (the estimator's own `UltrasonicParams` in
`spibot.core.estimation.ultrasonic` are a different thing: how the robot reads the pair).
"""

from __future__ import annotations

import math
from typing import Literal

import mujoco
import numpy as np
from pydantic import Field

from spibot.config import ParamsModel
from spibot.devices import RangeReading
from spibot.sim.sensor_support import find_id, next_slot, pick_fault
from spibot.world.faults import DROPPED, FaultInjector, FaultSpec, SensorFaults


class HcSr04ModelParams(ParamsModel):
    """HC-SR04 (HW reference, HC-SR04 section) and the beam model used to simulate it."""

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


def cone_rays(params: HcSr04ModelParams) -> tuple[np.ndarray, np.ndarray]:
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
    params: HcSr04ModelParams,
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
        params: HcSr04ModelParams | None = None,
        faults: FaultSpec | SensorFaults | None = None,
    ) -> None:
        if sensor not in ("front", "rear"):
            raise ValueError(f"sensor must be 'front' or 'rear', not {sensor!r}")
        self.model, self.data, self.sensor = model, data, sensor
        self.params = params or HcSr04ModelParams()
        self._rng = rng
        self._site = find_id(model, mujoco.mjtObj.mjOBJ_SITE, f"us_{sensor}")
        self._body = int(model.site_bodyid[self._site])
        self._root = int(model.body_rootid[self._body])
        # Root body of every geom: tells a hit on the robot itself without a Python lookup.
        self._geom_root = model.body_rootid[model.geom_bodyid]
        self._dirs, self._weights = cone_rays(self.params)
        p = self.params
        self._fault = FaultInjector(pick_fault(faults, f"us_{sensor}"), rng, self._garbage)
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
            self._next_ping = next_slot(t, self._first_ping, self._period)

    @property
    def next_event_s(self) -> float:
        """Before this sim time `update` does nothing (an echo completing, or the next ping)."""
        pending = self._pending[0] if self._pending is not None else math.inf
        return min(pending, self._next_ping) - 1e-6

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
