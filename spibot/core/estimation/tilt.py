"""Tilt against gravity from the MPU6050 (a small Mahony filter) and the instability rule.

Only the body's 'up' direction is estimated (yaw is not observable from gravity). Tilt is the
angle between body z and the estimated up vector. The instability rule must not trip on a
rolling deck (up to ~10 deg, 4-10 s periods at sea state 4): the tilt must exceed a threshold
(a parameter owned by the selection area) for a persistence time; a capsized body (beyond
`capsize_rad`) trips after a much shorter confirmation.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import cast

import numpy as np
from pydantic import Field

from spibot.config import ParamsModel
from spibot.core.constants import GRAVITY_MPS2
from spibot.core.dwell import Dwell
from spibot.devices import ImuReading

Vec3 = tuple[float, float, float]


def _vec(v: Sequence[float]) -> Vec3:
    x, y, z = v
    return float(x), float(y), float(z)


def _dot(a: Vec3, b: Vec3) -> float:
    # numpy's dot (BLAS, fused multiply-adds), not a + b + c: keeps the estimate bit-identical
    # to the plain numpy version, so seeded missions do not change.
    return float(np.dot(a, b))


def _norm(a: Vec3) -> float:
    return math.sqrt(_dot(a, a))


def _scale(a: Vec3, k: float) -> Vec3:
    return a[0] * k, a[1] * k, a[2] * k


def _div(a: Vec3, k: float) -> Vec3:
    return a[0] / k, a[1] / k, a[2] / k


def _cross(a: Vec3, b: Vec3) -> Vec3:
    return a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]


class TiltParams(ParamsModel):
    kp: float = Field(
        1.0,
        gt=0,
        description="Mahony proportional gain [1/s]: ~1 s time constant, slow enough to "
        "average walking jolts, fast enough to follow a 4-10 s deck roll.",
    )
    ki: float = Field(0.05, ge=0, description="Mahony integral gain (gyro x/y bias) [1/s^2].")
    accel_gate: float = Field(
        0.2,
        gt=0,
        description="Trust the accelerometer fully only while | |a|/g - 1 | < this; beyond, the "
        "correction fades out (impacts, tether jerks).",
    )
    max_dt_s: float = Field(
        0.05,
        gt=0,
        description="Longest gyro integration step (IMU 100 Hz, HW); larger gaps "
        "are treated as a restart of the integration step.",
    )
    persistence_s: float = Field(
        0.75,
        gt=0,
        description="Tilt above threshold this long = unstable (brief: 0.5-1.0 s). A deck roll "
        "never exceeds ~10 deg, so persistence only guards against walking transients.",
    )
    capsize_rad: float = Field(
        math.radians(80.0),
        gt=0,
        description="Beyond this the robot is on its side or upside down: trip quickly.",
    )
    capsize_persistence_s: float = Field(0.1, ge=0, description="Confirmation for capsize.")
    stale_after_s: float = Field(0.2, gt=0, description="No IMU sample this long = stale.")


class TiltEstimator:
    """Up vector in the body frame from accel + gyro; tilt angle; instability rule.

    The vectors are kept as float triples: one update is a few dozen flops, and numpy's
    per-call overhead on 3-vectors costs several times more (it runs at 100 Hz in every
    mission). Dot products still use np.dot, so the numbers are those of the numpy version.
    """

    def __init__(
        self, tilt_threshold_rad: float = math.radians(30.0), params: TiltParams | None = None
    ) -> None:
        self.p = params or TiltParams()
        self.threshold_rad = float(tilt_threshold_rad)
        self.reset()

    def reset(self) -> None:
        self._up: Vec3 = (0.0, 0.0, 1.0)
        self._bias: Vec3 = (0.0, 0.0, 0.0)
        self._t: float | None = None
        self._initialised = False
        self._above_threshold = Dwell(self.p.persistence_s)
        self._capsized = Dwell(self.p.capsize_persistence_s)
        self.n_samples = 0

    @property
    def up(self) -> np.ndarray:
        """Estimated world up direction in the body frame (unit vector)."""
        return np.array(self._up)

    @property
    def gyro_bias(self) -> np.ndarray:
        """Estimated gyro bias (rad/s, body frame); z is not observable from gravity."""
        return np.array(self._bias)

    @property
    def tilt_rad(self) -> float:
        return math.acos(max(-1.0, min(1.0, self._up[2])))

    def on_imu(self, i: ImuReading) -> float:
        a = _vec(i.accel_mps2)
        w = _vec(i.gyro_radps)
        self.n_samples += 1
        an = _norm(a)
        if not self._initialised:
            if an > 1e-6:
                self._up = _div(a, an)  # at rest the specific force points up
            self._initialised = True
            self._t = i.t
            self._rule(i.t)
            return self.tilt_rad
        dt = i.t - (self._t if self._t is not None else i.t)
        self._t = i.t
        if dt <= 0 or dt > self.p.max_dt_s:
            dt = 0.0 if dt <= 0 else self.p.max_dt_s
        err: Vec3 = (0.0, 0.0, 0.0)
        if an > 1e-6:
            gate = abs(an / GRAVITY_MPS2 - 1.0) / self.p.accel_gate
            weight = max(0.0, 1.0 - gate) if gate < 1.0 else 0.0
            err = _scale(_cross(_div(a, an), self._up), weight)
        ki, kp = self.p.ki, self.p.kp
        # cast: tuple() of a generator is typed tuple[float, ...]; these have 3 entries.
        self._bias = cast(
            Vec3, tuple(b - ki * e * dt for b, e in zip(self._bias, err, strict=True))
        )
        w_c = cast(
            Vec3, tuple(wk - b + kp * e for wk, b, e in zip(w, self._bias, err, strict=True))
        )
        # v_dot = v x w for a vector fixed in the world seen from the rotating body; one
        # exact rotation step keeps |up| = 1.
        rate = _norm(w_c)
        theta = rate * dt
        if theta > 1e-12:
            axis = _div(w_c, rate)
            v = self._up
            # rotate v by -theta about axis (Rodrigues)
            c, s = math.cos(-theta), math.sin(-theta)
            along = _dot(axis, v)
            axv = _cross(axis, v)
            v = cast(
                Vec3,
                tuple(
                    vk * c + xk * s + ak * along * (1 - c)
                    for vk, xk, ak in zip(v, axv, axis, strict=True)
                ),
            )
            self._up = _div(v, _norm(v))
        self._rule(i.t)
        return self.tilt_rad

    def _rule(self, t: float) -> None:
        tilt = self.tilt_rad
        self._above_threshold.update(t, tilt > self.threshold_rad)
        self._capsized.update(t, tilt > self.p.capsize_rad)

    def unstable(self, t: float) -> bool:
        """True once the tilt has stayed above threshold for the persistence time."""
        return self._above_threshold.has_held(t) or self._capsized.has_held(t)

    def stale(self, t: float) -> bool:
        return self._t is None or t - self._t > self.p.stale_after_s

    def yaw_rate_world(self, gyro_radps: tuple[float, float, float]) -> float:
        """Bias-corrected rate about the world vertical (for heading integration)."""
        w = cast(Vec3, tuple(g - b for g, b in zip(_vec(gyro_radps), self._bias, strict=True)))
        return _dot(w, self._up)

    def status(self, t: float) -> dict:
        return {
            "tilt_rad": self.tilt_rad,
            "threshold_rad": self.threshold_rad,
            "above_for_s": self._above_threshold.held_for(t),
            "unstable_raw": self.unstable(t),
            "stale": self.stale(t),
            "gyro_bias_radps": list(self._bias),
        }
