"""Tilt against gravity from the MPU6050 (a small Mahony filter) and the instability rule.

Only the body's 'up' direction is estimated (yaw is not observable from gravity). Tilt is the
angle between body z and the estimated up vector. The instability rule must not trip on a
rolling deck (up to ~10 deg, 4-10 s periods at sea state 4): the tilt must exceed a threshold
(a parameter owned by the selection area) for a persistence time; a capsized body (beyond
`capsize_rad`) trips after a much shorter confirmation.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from spibot.devices import ImuReading

GRAVITY = 9.81


class TiltParams(BaseModel):
    model_config = ConfigDict(extra="forbid")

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
    """Up vector in the body frame from accel + gyro; tilt angle; instability rule."""

    def __init__(
        self, tilt_threshold_rad: float = math.radians(30.0), params: TiltParams | None = None
    ) -> None:
        self.p = params or TiltParams()
        self.threshold_rad = float(tilt_threshold_rad)
        self.reset()

    def reset(self) -> None:
        self.up = np.array([0.0, 0.0, 1.0])
        self.gyro_bias = np.zeros(3)
        self._t: float | None = None
        self._initialised = False
        self._above_since: float | None = None
        self._capsize_since: float | None = None
        self.n_samples = 0

    @property
    def tilt_rad(self) -> float:
        return float(math.acos(max(-1.0, min(1.0, self.up[2]))))

    def on_imu(self, i: ImuReading) -> float:
        a = np.asarray(i.accel_mps2, dtype=float)
        w = np.asarray(i.gyro_radps, dtype=float)
        self.n_samples += 1
        an = float(np.linalg.norm(a))
        if not self._initialised:
            if an > 1e-6:
                self.up = a / an  # at rest the specific force points up
            self._initialised = True
            self._t = i.t
            self._rule(i.t)
            return self.tilt_rad
        dt = i.t - (self._t if self._t is not None else i.t)
        self._t = i.t
        if dt <= 0 or dt > self.p.max_dt_s:
            dt = 0.0 if dt <= 0 else self.p.max_dt_s
        err = np.zeros(3)
        if an > 1e-6:
            gate = abs(an / GRAVITY - 1.0) / self.p.accel_gate
            weight = max(0.0, 1.0 - gate) if gate < 1.0 else 0.0
            err = weight * np.cross(a / an, self.up)
        self.gyro_bias -= self.p.ki * err * dt
        w_c = w - self.gyro_bias + self.p.kp * err
        # v_dot = v x w for a vector fixed in the world seen from the rotating body; one
        # exact rotation step keeps |up| = 1.
        theta = float(np.linalg.norm(w_c)) * dt
        if theta > 1e-12:
            axis = w_c / np.linalg.norm(w_c)
            v = self.up
            # rotate v by -theta about axis (Rodrigues)
            c, s = math.cos(-theta), math.sin(-theta)
            v = v * c + np.cross(axis, v) * s + axis * float(np.dot(axis, v)) * (1 - c)
            self.up = v / np.linalg.norm(v)
        self._rule(i.t)
        return self.tilt_rad

    def _rule(self, t: float) -> None:
        tilt = self.tilt_rad
        if tilt > self.threshold_rad:
            if self._above_since is None:
                self._above_since = t
        else:
            self._above_since = None
        if tilt > self.p.capsize_rad:
            if self._capsize_since is None:
                self._capsize_since = t
        else:
            self._capsize_since = None

    def unstable(self, t: float) -> bool:
        """True once the tilt has stayed above threshold for the persistence time."""
        if self._above_since is not None and t - self._above_since >= self.p.persistence_s:
            return True
        return (
            self._capsize_since is not None
            and t - self._capsize_since >= self.p.capsize_persistence_s
        )

    def stale(self, t: float) -> bool:
        return self._t is None or t - self._t > self.p.stale_after_s

    def yaw_rate_world(self, gyro_radps: tuple[float, float, float]) -> float:
        """Bias-corrected rate about the world vertical (for heading integration)."""
        w = np.asarray(gyro_radps, dtype=float) - self.gyro_bias
        return float(np.dot(w, self.up))

    def status(self, t: float) -> dict:
        return {
            "tilt_rad": self.tilt_rad,
            "threshold_rad": self.threshold_rad,
            "above_for_s": 0.0 if self._above_since is None else t - self._above_since,
            "unstable_raw": self.unstable(t),
            "stale": self.stale(t),
            "gyro_bias_radps": [float(x) for x in self.gyro_bias],
        }
