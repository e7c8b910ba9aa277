"""Target position from the drone's poses, carried by dead reckoning between them.

The robot keeps a local odometry frame: yaw from the gyro (rate about the vertical, bias
learnt while standing still; the commanded yaw rate if the gyro is stale) and forward travel
from the commanded gait speed times an efficiency factor (foot slip makes the real speed
lower: a known source of error, corrected by every fresh pose). A short pose history places
each observation with the robot pose at its capture time (latency compensation). The target is
static on the deck, so its odometry-frame position is filtered by a tiny isotropic Kalman
filter whose variance grows with time and distance walked; innovations beyond a physical
bound are rejected and counted. Distance and signed heading error come from the current pose
at any time, dead-reckoned through occlusions, until the target is declared lost.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Protocol

from pydantic import Field

from spibot.config import ParamsModel
from spibot.core.angles import wrap_angle
from spibot.core.dwell import Dwell


class PoseLike(Protocol):
    """A TargetPose or TargetObservation (frozen dataclasses: read-only members)."""

    @property
    def t_capture(self) -> float: ...

    @property
    def x_m(self) -> float: ...

    @property
    def y_m(self) -> float: ...

    @property
    def yaw_rad(self) -> float: ...


class TrackerParams(ParamsModel):
    speed_efficiency: float = Field(
        0.9,
        gt=0,
        le=1.5,
        description="Real/commanded forward speed (tripod-gait slip on mats/grass ~0-20 %, "
        "est.). A systematic error of dead reckoning; fresh poses correct it.",
    )
    yaw_efficiency: float = Field(
        0.8, gt=0, le=1.5, description="Same for the commanded yaw rate (used only without gyro)."
    )
    gyro_timeout_s: float = Field(
        0.1, gt=0, description="Gyro older than this: use the commanded yaw rate (IMU 100 Hz)."
    )
    history_s: float = Field(
        2.0,
        gt=0,
        description="Pose history for latency compensation: covers the 100-250 ms camera "
        "latency and radio bursts of up to ~0.9 s (LINK).",
    )
    max_future_s: float = Field(
        0.05, ge=0, description="Accept capture times this far ahead of the robot clock (skew)."
    )
    meas_sigma_m: float = Field(
        0.05, gt=0, description="Drone pose noise, 1 sigma (est.: tags seen from ~2.5 m)."
    )
    process_sigma_mps: float = Field(
        0.02, ge=0, description="Random walk of the target in the odom frame (deck motion, est.)."
    )
    odom_error_frac: float = Field(
        0.15,
        ge=0,
        description="Dead-reckoning error per metre walked (1 sigma), > 1 - speed_efficiency.",
    )
    gate_m: float = Field(
        0.3,
        gt=0,
        description="Physical bound: the case does not move 0.3 m on the deck between poses.",
    )
    gate_sigma: float = Field(3.0, gt=0, description="... plus this many sigma of the innovation.")
    reinit_after: int = Field(
        5,
        ge=2,
        description="This many consecutive rejected poses that agree among themselves (within "
        "gate_m of their median) replace the estimate: recovers from a bad first fix.",
    )
    fresh_s: float = Field(
        0.5,
        gt=0,
        description="Pose age (since capture) below this = fresh: 250 ms latency + 2-3 missed "
        "frames at 10-20 Hz (brief, LINK).",
    )
    lost_s: float = Field(
        5.0, gt=0, description="No accepted pose this long (and not over target) = lost (brief)."
    )
    bias_tau_s: float = Field(
        5.0, gt=0, description="Gyro z bias EMA while standing still (averages deck yaw out)."
    )
    still_settle_s: float = Field(
        0.5, ge=0, description="Commanded still this long before the bias is learnt (gait stops)."
    )
    still_max_rate_radps: float = Field(
        0.1, gt=0, description="Bias learning only if |rate| below this (no real rotation)."
    )


@dataclass(frozen=True)
class OdomPose:
    t: float
    x: float
    y: float
    yaw: float


class TargetTracker:
    """Odometry + latency-compensated, gated, smoothed target position."""

    def __init__(self, params: TrackerParams | None = None) -> None:
        self.p = params or TrackerParams()
        self.reset_odometry(0.0)
        self.reset_target()
        self.gyro_bias = 0.0
        self.n_accepted = 0
        self.n_rejected = 0
        self.n_too_old = 0
        self.n_reinit = 0

    # -- odometry ----------------------------------------------------------------------------
    def reset_odometry(self, t: float) -> None:
        self.pose = OdomPose(t, 0.0, 0.0, 0.0)
        self._hist: deque[OdomPose] = deque([self.pose])
        self._v = 0.0
        self._omega_cmd = 0.0
        self._gyro: float | None = None
        self._t_gyro: float | None = None
        # Gyro bias is learnt only while the gait is stopped; a fresh start counts as stopped.
        self._commanded_still = Dwell(self.p.still_settle_s)
        self._commanded_still.restart(t)
        self._walked_since_update = 0.0
        self.travel_m = 0.0  # cumulative signed forward travel (m)
        self._started = False

    def _rate(self, t: float) -> float:
        fresh = self._t_gyro is not None and t - self._t_gyro <= self.p.gyro_timeout_s
        if self._gyro is not None and fresh:
            return self._gyro - self.gyro_bias
        return self._omega_cmd * self.p.yaw_efficiency

    def advance(self, t: float) -> OdomPose:
        """Integrate the motion (zero-order hold of the latest rates) up to t."""
        if not self._started:
            self.pose = OdomPose(t, self.pose.x, self.pose.y, self.pose.yaw)
            self._hist = deque([self.pose])
            self._started = True
            return self.pose
        if t <= self.pose.t:
            return self.pose
        # Sub-steps keep the arc accurate and the history dense enough to interpolate.
        while self.pose.t < t:
            t1 = min(t, self.pose.t + 0.05)
            dt = t1 - self.pose.t
            w = self._rate(self.pose.t)
            ds = self._v * self.p.speed_efficiency * dt
            yaw_mid = self.pose.yaw + 0.5 * w * dt
            self.pose = OdomPose(
                t1,
                self.pose.x + ds * math.cos(yaw_mid),
                self.pose.y + ds * math.sin(yaw_mid),
                self.pose.yaw + w * dt,
            )
            self._walked_since_update += abs(ds)
            self.travel_m += ds
            self._hist.append(self.pose)
        while len(self._hist) > 2 and t - self._hist[1].t > self.p.history_s:
            self._hist.popleft()
        return self.pose

    def on_motion_command(self, t: float, v_mps: float, omega_radps: float) -> None:
        self.advance(t)
        self._v, self._omega_cmd = float(v_mps), float(omega_radps)
        moving = abs(self._v) > 1e-6 or abs(self._omega_cmd) > 1e-6
        self._commanded_still.update(t, not moving)

    def on_yaw_rate(self, t: float, rate_radps: float, learn_bias: bool = True) -> None:
        """Gyro rate about the vertical (rad/s), as measured (bias is removed here)."""
        self.advance(t)
        dt = 0.0 if self._t_gyro is None else max(t - self._t_gyro, 0.0)
        self._gyro, self._t_gyro = float(rate_radps), t
        still = self._commanded_still.has_held(t)
        if learn_bias and still and abs(rate_radps - self.gyro_bias) < self.p.still_max_rate_radps:
            alpha = min(1.0, min(dt, self.p.gyro_timeout_s) / self.p.bias_tau_s)
            self.gyro_bias += alpha * (rate_radps - self.gyro_bias)

    def pose_at(self, t: float) -> OdomPose | None:
        """Odometry pose at a past time (linear interpolation), None if older than history."""
        h = self._hist
        if t >= h[-1].t:
            return h[-1]
        if t < h[0].t:
            return None
        lo, hi = 0, len(h) - 1
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if h[mid].t <= t:
                lo = mid
            else:
                hi = mid
        a, b = h[lo], h[hi]
        f = 0.0 if b.t == a.t else (t - a.t) / (b.t - a.t)
        return OdomPose(
            t, a.x + f * (b.x - a.x), a.y + f * (b.y - a.y), a.yaw + f * (b.yaw - a.yaw)
        )

    # -- target ------------------------------------------------------------------------------
    def reset_target(self) -> None:
        self.target: tuple[float, float] | None = None
        self.var = 0.0
        self._t_var: float | None = None
        self._walked_since_update = 0.0
        self.t_last_capture: float | None = None
        self._rejects: list[tuple[float, float]] = []
        self.last_yaw_body: float | None = None

    def inflate(self, sigma_m: float) -> None:
        """Raise the target's uncertainty to at least sigma_m (the robot moved unseen)."""
        if self.target is not None:
            self.var = max(self.var, sigma_m**2)

    def _grow(self, t: float) -> None:
        if self._t_var is None:
            self._t_var = t
        dt = max(t - self._t_var, 0.0)
        self.var += self.p.process_sigma_mps**2 * dt
        self.var += (self.p.odom_error_frac * self._walked_since_update) ** 2
        self._walked_since_update = 0.0
        self._t_var = t

    def on_target_pose(self, pose: PoseLike, t_now: float, replace: bool = False) -> bool:
        """Fuse one drone observation; `replace` skips smoothing/gating (robot in the air).

        Returns True if the observation was accepted.
        """
        self.advance(t_now)
        tc = pose.t_capture
        if tc > t_now + self.p.max_future_s:
            self.n_too_old += 1
            return False
        at = self.pose_at(min(tc, t_now))
        if at is None:
            self.n_too_old += 1
            return False
        c, s = math.cos(at.yaw), math.sin(at.yaw)
        z = (at.x + c * pose.x_m - s * pose.y_m, at.y + s * pose.x_m + c * pose.y_m)
        r = self.p.meas_sigma_m**2
        self._grow(t_now)
        if self.target is None or replace:
            return self._accept_fresh(z, r, pose, tc)
        nu = (z[0] - self.target[0], z[1] - self.target[1])
        dist = math.hypot(*nu)
        if dist > self.p.gate_m + self.p.gate_sigma * math.sqrt(self.var + r):
            self.n_rejected += 1
            self._rejects.append(z)
            if len(self._rejects) >= self.p.reinit_after:
                xs = sorted(q[0] for q in self._rejects)
                ys = sorted(q[1] for q in self._rejects)
                med = (xs[len(xs) // 2], ys[len(ys) // 2])
                if all(
                    math.hypot(q[0] - med[0], q[1] - med[1]) <= self.p.gate_m for q in self._rejects
                ):
                    self.n_reinit += 1
                    return self._accept_fresh(med, r, pose, tc)
                self._rejects = self._rejects[1:]
            return False
        self._rejects = []
        k = self.var / (self.var + r)
        self.target = (self.target[0] + k * nu[0], self.target[1] + k * nu[1])
        self.var = (1.0 - k) * self.var
        self._note(pose, tc)
        return True

    def _accept_fresh(self, z: tuple[float, float], r: float, pose: PoseLike, tc: float) -> bool:
        self.target, self.var = z, r
        self._rejects = []
        self._note(pose, tc)
        return True

    def _note(self, pose: PoseLike, tc: float) -> None:
        self.n_accepted += 1
        if self.t_last_capture is None or tc > self.t_last_capture:
            self.t_last_capture = tc
            self.last_yaw_body = pose.yaw_rad

    # -- output ------------------------------------------------------------------------------
    def relative(self, t: float) -> tuple[float, float] | None:
        """(distance_m, heading_error_rad) of the target from the current pose, or None."""
        if self.target is None:
            return None
        pose = self.advance(t)
        dx, dy = self.target[0] - pose.x, self.target[1] - pose.y
        c, s = math.cos(pose.yaw), math.sin(pose.yaw)
        bx, by = c * dx + s * dy, -s * dx + c * dy
        return math.hypot(bx, by), wrap_angle(math.atan2(by, bx))

    def pose_age_s(self, t: float) -> float | None:
        return None if self.t_last_capture is None else max(t - self.t_last_capture, 0.0)

    def pose_fresh(self, t: float) -> bool:
        age = self.pose_age_s(t)
        return age is not None and age <= self.p.fresh_s

    def lost(self, t: float) -> bool:
        age = self.pose_age_s(t)
        return age is None or age > self.p.lost_s

    def sigma_m(self, t: float) -> float | None:
        """Position uncertainty now; pure (a status read for a log must not change the filter:
        _grow splits the walked distance, so calling it more often would shrink the variance)."""
        if self.target is None:
            return None
        dt = 0.0 if self._t_var is None else max(t - self._t_var, 0.0)
        var = self.var + self.p.process_sigma_mps**2 * dt
        var += (self.p.odom_error_frac * self._walked_since_update) ** 2
        return math.sqrt(var)

    def status(self, t: float) -> dict:
        rel = self.relative(t)
        return {
            "known": self.target is not None,
            "distance_m": None if rel is None else rel[0],
            "heading_error_rad": None if rel is None else rel[1],
            "sigma_m": self.sigma_m(t),
            "pose_age_s": self.pose_age_s(t),
            "pose_fresh": self.pose_fresh(t),
            "accepted": self.n_accepted,
            "outliers_rejected": self.n_rejected,
            "too_old": self.n_too_old,
            "reinit": self.n_reinit,
            "odom": {"x": self.pose.x, "y": self.pose.y, "yaw": self.pose.yaw},
            "gyro_z_bias_radps": self.gyro_bias,
        }
