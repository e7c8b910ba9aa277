"""Tripod gait for SPIBOT's 2-DOF legs: (forward speed, yaw rate) -> 12 joint targets per tick.

Tripods A = (lf, rm, lr) and B = (rf, lm, rr) alternate with duty factor 0.5. In stance a leg
sweeps its coxa linearly (the foot moves on an arc about the coxa axis); in swing it raises its
lift joint and brings the coxa back on a cosine profile. For forward motion left legs sweep
their coxa counter-clockwise and right legs clockwise (all feet move backwards); for a left turn
every foot sweeps clockwise (tangentially, the same way). With only 2 DOF the body cannot move
sideways; the feet slip a little because arcs are not straight lines (physics decides how much).

Commands are clipped to what the gait can do at its period (`max_forward_speed_mps`,
`max_yaw_rate_radps`, and their sum in coxa amplitude), and the stride amplitude ramps toward
the command (smooth start and stop). Pure numpy: no MuJoCo here.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import Field, model_validator

from spibot.config import ParamsModel
from spibot.core import leg_geometry as geo
from spibot.core.constants import CONTROL_PERIOD_S

TRIPOD_A = np.array([True, False, True, False, True, False])  # lf, rm, lr  (canonical order)
_SIDE = np.where(geo.IS_LEFT, 1.0, -1.0)
SERVO_MAX_SPEED_RADPS = np.deg2rad(60.0) / 0.18  # HX-35H no-load, reference/hardware.md
LIFT_FULL_AT_STRIDE = 0.5  # swing lift reaches full height at half of the full stride


class GaitParams(ParamsModel):
    """Tripod-gait parameters; defaults from reference/hardware.md's walking-speed estimates."""

    period_s: float = Field(
        0.6, gt=0, description="Full gait cycle (ref: T = 0.6 s -> ~0.21 m/s with a 30 deg swing)."
    )
    coxa_amplitude_rad: float = Field(
        np.deg2rad(15.0),
        gt=0,
        le=0.6,
        description="Max half-swing of the coxa (ref: 30 deg coxa swing per stroke).",
    )
    lift_rad: float = Field(
        0.35,
        gt=0,
        le=0.8,
        description="Swing lift of the femur: ~35 mm foot clearance with a 77 mm femur.",
    )
    stance_lift_rad: float = Field(
        0.0,
        ge=-0.4,
        le=0.6,
        description="Lift angle in stance; 0 = the open posture (130 mm under the body, "
        "enough to walk over the 98 mm case).",
    )
    ramp_time_s: float = Field(
        0.6, gt=0, description="Time for the stride to grow from 0 to full (smooth start/stop)."
    )
    tick_s: float = Field(
        CONTROL_PERIOD_S, gt=0, description="Control tick (JetHexa and the sim: 50 Hz)."
    )
    servo_max_speed_radps: float = Field(
        SERVO_MAX_SPEED_RADPS, gt=0, description="HX-35H no-load speed 0.18 s/60 deg."
    )

    @model_validator(mode="after")
    def _within_servo_speed(self) -> GaitParams:
        # Peak joint rates of the cosine/sine swing profiles over half a period; the lift also
        # grows with the stride ramp while a leg is in swing.
        half = self.period_s / 2
        ramp_rate = self.lift_rad / (LIFT_FULL_AT_STRIDE * self.ramp_time_s)
        peak = max(np.pi * self.coxa_amplitude_rad / half, np.pi * self.lift_rad / half + ramp_rate)
        if peak > self.servo_max_speed_radps:
            raise ValueError(
                f"period {self.period_s} s is too short: swing needs {peak:.2f} rad/s, the "
                f"servo gives {self.servo_max_speed_radps:.2f} rad/s"
            )
        return self


def max_forward_speed_mps(params: GaitParams) -> float:
    """Kinematic top speed: the middle feet's chord per half cycle, 2 r sin(A) / (T/2)."""
    r = geo.foot_radius_from_coxa(params.stance_lift_rad)
    return float(4.0 * r * np.sin(params.coxa_amplitude_rad) / params.period_s)


def max_yaw_rate_radps(params: GaitParams) -> float:
    """Kinematic top yaw rate: the middle feet's arc 2 A r about a radius R per half cycle."""
    r = geo.foot_radius_from_coxa(params.stance_lift_rad)
    radius = float(geo.MOUNT_XY[1, 1]) + r
    return float(4.0 * params.coxa_amplitude_rad * r / (radius * params.period_s))


def _stride_fractions(v: float, omega: float, v_max: float, w_max: float) -> tuple[float, float]:
    fv, fw = v / v_max, omega / w_max
    total = abs(fv) + abs(fw)
    if total > 1.0:
        fv, fw = fv / total, fw / total
    return fv, fw


def clip_command(v: float, omega: float, params: GaitParams) -> tuple[float, float]:
    """Scale (v, omega) so that the combined coxa amplitude fits within the gait's maximum."""
    v_max, w_max = max_forward_speed_mps(params), max_yaw_rate_radps(params)
    fv, fw = _stride_fractions(v, omega, v_max, w_max)
    return fv * v_max, fw * w_max


class TripodGait:
    """Stateful generator: call `step(v, omega)` once per control tick."""

    def __init__(self, params: GaitParams | None = None) -> None:
        self.params = params or GaitParams()
        self.max_forward_speed_mps = max_forward_speed_mps(self.params)
        self.max_yaw_rate_radps = max_yaw_rate_radps(self.params)
        self.reset()

    def reset(self, phase: float = 0.0) -> None:
        self.phase = phase % 1.0
        self._amp_v = 0.0  # coxa amplitude for forward motion, rad (signed)
        self._amp_w = 0.0  # coxa amplitude for turning, rad (signed)

    @property
    def moving(self) -> bool:
        """True while the stride has not yet decayed to zero."""
        return abs(self._amp_v) + abs(self._amp_w) > 1e-6

    def executed_command(self) -> tuple[float, float]:
        """(v, omega) the stride is executing now (ramped), for odometry."""
        amp = self.params.coxa_amplitude_rad
        return (
            self._amp_v / amp * self.max_forward_speed_mps,
            self._amp_w / amp * self.max_yaw_rate_radps,
        )

    def step(self, v: float, omega: float, dt: float | None = None) -> np.ndarray:
        """Advance by one tick (dt, default params.tick_s) and return the 12 joint targets."""
        p = self.params
        dt = p.tick_s if dt is None else dt
        fv, fw = _stride_fractions(v, omega, self.max_forward_speed_mps, self.max_yaw_rate_radps)
        amp = p.coxa_amplitude_rad
        rate = amp / p.ramp_time_s * dt  # amplitude slew per tick
        self._amp_v += min(max(amp * fv - self._amp_v, -rate), rate)
        self._amp_w += min(max(amp * fw - self._amp_w, -rate), rate)
        self.phase = (self.phase + dt / p.period_s) % 1.0
        return self.joints_at(self.phase)

    def joints_at(self, phase: float) -> np.ndarray:
        """Joint targets (12) for the current amplitudes at gait phase `phase` of tripod A."""
        p = self.params
        # Feet lift in proportion to the stride until half of full stride, so a robot that is
        # stopping settles onto all six feet instead of marching in place.
        stride = abs(self._amp_v) + abs(self._amp_w)
        lift = p.lift_rad * min(1.0, stride / (LIFT_FULL_AT_STRIDE * p.coxa_amplitude_rad))
        u_a, lift_a = _leg_profile(phase % 1.0, lift)
        u_b, lift_b = _leg_profile((phase + 0.5) % 1.0, lift)
        u = np.where(TRIPOD_A, u_a, u_b)
        joints = np.empty(geo.N_JOINTS)
        joints[0::2] = u * (_SIDE * self._amp_v - self._amp_w)
        joints[1::2] = p.stance_lift_rad + np.where(TRIPOD_A, lift_a, lift_b)
        return joints


def _leg_profile(phase: float, lift: float) -> tuple[float, float]:
    """(u, lift offset) of a leg at its own phase: u sweeps -1 -> +1 linearly in stance
    (constant foot speed), then back on a cosine while the leg lifts on a sine."""
    if phase < 0.5:
        return -1.0 + 4.0 * phase, 0.0
    s = (phase - 0.5) / 0.5
    return math.cos(math.pi * s), lift * math.sin(math.pi * s)
