"""Deck motion: the pose and velocity of the surface the robot and target stand on, vs time.

Each degree of freedom (surge, sway, heave, roll, pitch, yaw) is a sum of N sinusoids with
random phases drawn from a seed (the MBZIRC simulator uses N = 3). Heave may instead be sampled
from a JONSWAP spectrum. Everything is analytic, so pose and velocity are exact at any t and
vectorised over t: a MuJoCo world can drive a kinematic deck (mocap or joint-driven body) with
`pose`, `quat` and `velocity`.

Conventions: the deck frame starts aligned with the world frame; positions in metres, angles in
radians; attitude is roll-pitch-yaw with R = Rz(yaw) @ Ry(pitch) @ Rx(roll) (marine/aerospace
ZYX). "amplitude" of a DOF is the amplitude of the single sinusoid with the same RMS: the DOF's
standard deviation is amplitude / sqrt(2) whatever N is.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import ConfigDict, Field

from spibot.config import ParamsModel

DOFS: tuple[str, ...] = ("surge", "sway", "heave", "roll", "pitch", "yaw")
SeaState = Literal["SS0", "SS1", "SS2", "SS3", "SS4", "pontoon"]
SEA_STATES: tuple[str, ...] = ("SS0", "SS1", "SS2", "SS3", "SS4", "pontoon")

# WMO sea-state code: significant wave height range (m), reference simulation.md.
WMO_SIGNIFICANT_WAVE_HEIGHT_M: dict[str, tuple[float, float]] = {
    "SS0": (0.0, 0.0),
    "SS1": (0.0, 0.1),
    "SS2": (0.1, 0.5),
    "SS3": (0.5, 1.25),
    "SS4": (1.25, 2.5),
}


class DofMotion(ParamsModel):
    """One degree of freedom: equivalent single-sine amplitude and dominant period."""

    model_config = ConfigDict(frozen=True)

    amplitude: float = Field(
        0.0, ge=0.0, description="Equivalent single-sine amplitude (m or rad); std = amp/sqrt(2)."
    )
    period_s: float = Field(5.0, gt=0.0, description="Dominant period (s).")


def _dof(amp: float, period: float, deg: bool = False) -> DofMotion:
    return DofMotion(amplitude=float(np.deg2rad(amp)) if deg else amp, period_s=period)


# Presets (est.; reasons in docs/parameters.md). Heave amplitude for ship decks is
# sqrt(2) * Hs / 4 (the single sine with the sea's RMS) at mid-range Hs and heave RAO ~1;
# roll/pitch chosen inside the reference's 10-20 m vessel ranges (roll 2-10 deg, pitch 1-5 deg,
# periods 4-10 s); pontoon from a large moored lake pontoon in wind chop (Hs ~0.1 m, T ~2-3 s).
SEA_STATE_PRESETS: dict[str, dict[str, DofMotion]] = {
    "SS0": {dof: DofMotion() for dof in DOFS},
    "SS1": {
        "surge": _dof(0.005, 4.0),
        "sway": _dof(0.01, 5.0),
        "heave": _dof(0.02, 3.5),
        "roll": _dof(1.0, 5.0, deg=True),
        "pitch": _dof(0.5, 3.5, deg=True),
        "yaw": _dof(0.2, 10.0, deg=True),
    },
    "pontoon": {
        "surge": _dof(0.005, 3.0),
        "sway": _dof(0.005, 3.0),
        "heave": _dof(0.03, 2.5),
        "roll": _dof(1.5, 3.0, deg=True),
        "pitch": _dof(1.0, 2.5, deg=True),
        "yaw": _dof(0.2, 8.0, deg=True),
    },
    "SS2": {
        "surge": _dof(0.02, 4.0),
        "sway": _dof(0.03, 5.0),
        "heave": _dof(0.10, 4.0),
        "roll": _dof(3.0, 5.0, deg=True),
        "pitch": _dof(1.5, 4.0, deg=True),
        "yaw": _dof(0.5, 10.0, deg=True),
    },
    "SS3": {
        "surge": _dof(0.05, 5.0),
        "sway": _dof(0.08, 6.0),
        "heave": _dof(0.30, 5.0),
        "roll": _dof(5.0, 5.5, deg=True),
        "pitch": _dof(2.5, 5.0, deg=True),
        "yaw": _dof(1.0, 10.0, deg=True),
    },
    "SS4": {
        "surge": _dof(0.10, 6.5),
        "sway": _dof(0.15, 7.0),
        "heave": _dof(0.65, 7.0),
        "roll": _dof(8.0, 6.5, deg=True),
        "pitch": _dof(4.0, 7.0, deg=True),
        "yaw": _dof(2.0, 10.0, deg=True),
    },
}


class DeckMotionParams(ParamsModel):
    """Deck motion: a preset by sea state plus optional per-DOF overrides."""

    model_config = ConfigDict(frozen=True)

    sea_state: SeaState = Field(
        "SS0",
        description="WMO sea state SS0..SS4 (ship deck presets) or 'pontoon' (lake pontoon); "
        "SS0 = no motion (land). Presets: docs/parameters.md.",
    )
    surge: DofMotion | None = Field(None, description="Override of the preset (m).")
    sway: DofMotion | None = Field(None, description="Override of the preset (m).")
    heave: DofMotion | None = Field(None, description="Override of the preset (m).")
    roll: DofMotion | None = Field(None, description="Override of the preset (rad).")
    pitch: DofMotion | None = Field(None, description="Override of the preset (rad).")
    yaw: DofMotion | None = Field(None, description="Override of the preset (rad).")
    n_components: int = Field(
        3, ge=1, le=64, description="Sinusoids per DOF; 3 as in the MBZIRC simulator (SIM)."
    )
    period_spread: float = Field(
        0.15,
        ge=0.0,
        lt=0.9,
        description="Component frequencies span f0*(1 +- spread) (est.: a narrow-band sea).",
    )
    heave_model: Literal["sines", "jonswap"] = Field(
        "sines", description="Heave as N sines, or sampled from a JONSWAP spectrum (SIM)."
    )
    jonswap_gamma: float = Field(
        3.3, ge=1.0, le=7.0, description="JONSWAP peak enhancement; 3.3 = standard North Sea."
    )
    jonswap_components: int = Field(
        40, ge=4, le=400, description="Frequencies sampled from the JONSWAP spectrum (est.)."
    )
    rotation_centre_m: tuple[float, float, float] = Field(
        (0.0, 0.0, 0.0),
        description="Point (deck frame) the deck rotates about, e.g. the vessel's centre of "
        "gravity below the deck; (0,0,0) = rotate about the work area (simplest).",
    )

    def resolved(self) -> dict[str, DofMotion]:
        """The preset with overrides applied, per DOF."""
        preset = SEA_STATE_PRESETS[self.sea_state]
        return {dof: getattr(self, dof) or preset[dof] for dof in DOFS}


def jonswap_spectrum(omega: np.ndarray, hs_m: float, tp_s: float, gamma: float) -> np.ndarray:
    """JONSWAP wave elevation spectrum S(omega) (m^2 s / rad), normalised to m0 = hs^2 / 16."""
    omega = np.asarray(omega, dtype=float)
    wp = 2.0 * np.pi / tp_s
    sigma = np.where(omega <= wp, 0.07, 0.09)
    shape = omega ** (-5.0) * np.exp(-1.25 * (wp / omega) ** 4)
    shape = shape * gamma ** np.exp(-((omega - wp) ** 2) / (2.0 * sigma**2 * wp**2))
    # Normalise numerically over a wide band: the closed-form constants differ between sources.
    grid = np.linspace(0.3 * wp, 6.0 * wp, 4000)
    sg = np.where(grid <= wp, 0.07, 0.09)
    ref = grid ** (-5.0) * np.exp(-1.25 * (wp / grid) ** 4)
    ref = ref * gamma ** np.exp(-((grid - wp) ** 2) / (2.0 * sg**2 * wp**2))
    m0 = np.trapezoid(ref, grid)
    return shape * (hs_m**2 / 16.0) / m0


def _sine_components(
    motion: DofMotion, n: int, spread: float, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Amplitudes, angular frequencies and phases of one DOF's sum of sines."""
    f0 = 1.0 / motion.period_s
    u = np.linspace(-1.0, 1.0, n) if n > 1 else np.zeros(1)
    freqs = f0 * (1.0 + spread * u)
    # Centre component strongest so the dominant period is the configured one.
    weights = np.exp(-(u**2))
    amps = motion.amplitude * weights / np.sqrt(np.sum(weights**2))
    phases = rng.uniform(0.0, 2.0 * np.pi, n)
    return amps, 2.0 * np.pi * freqs, phases


def _jonswap_components(
    motion: DofMotion, n: int, gamma: float, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Random-phase components of a JONSWAP sea whose RMS equals amplitude / sqrt(2)."""
    hs = 4.0 * motion.amplitude / np.sqrt(2.0)
    wp = 2.0 * np.pi / motion.period_s
    edges = np.linspace(0.5 * wp, 3.0 * wp, n + 1)
    # Frequencies jittered inside their bins so the record does not repeat with a short period.
    omegas = edges[:-1] + rng.uniform(0.0, 1.0, n) * np.diff(edges)
    dw = np.diff(edges)
    amps = np.sqrt(2.0 * jonswap_spectrum(omegas, hs, motion.period_s, gamma) * dw)
    if motion.amplitude > 0.0:
        amps *= motion.amplitude / np.sqrt(np.sum(amps**2))  # exact configured RMS
    phases = rng.uniform(0.0, 2.0 * np.pi, n)
    return amps, omegas, phases


def rotation_matrix(rpy: np.ndarray) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) for rpy of shape (..., 3); returns (..., 3, 3)."""
    rpy = np.asarray(rpy, dtype=float)
    cr, sr = np.cos(rpy[..., 0]), np.sin(rpy[..., 0])
    cp, sp = np.cos(rpy[..., 1]), np.sin(rpy[..., 1])
    cy, sy = np.cos(rpy[..., 2]), np.sin(rpy[..., 2])
    r = np.empty(rpy.shape[:-1] + (3, 3))
    r[..., 0, 0] = cy * cp
    r[..., 0, 1] = cy * sp * sr - sy * cr
    r[..., 0, 2] = cy * sp * cr + sy * sr
    r[..., 1, 0] = sy * cp
    r[..., 1, 1] = sy * sp * sr + cy * cr
    r[..., 1, 2] = sy * sp * cr - cy * sr
    r[..., 2, 0] = -sp
    r[..., 2, 1] = cp * sr
    r[..., 2, 2] = cp * cr
    return r


def rpy_to_quat(rpy: np.ndarray) -> np.ndarray:
    """MuJoCo quaternion (w, x, y, z) of R = Rz(yaw) Ry(pitch) Rx(roll); shape (..., 4)."""
    rpy = np.asarray(rpy, dtype=float)
    hr, hp, hy = rpy[..., 0] / 2, rpy[..., 1] / 2, rpy[..., 2] / 2
    cr, sr, cp, sp, cy, sy = np.cos(hr), np.sin(hr), np.cos(hp), np.sin(hp), np.cos(hy), np.sin(hy)
    return np.stack(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ],
        axis=-1,
    )


def euler_rates_to_omega(rpy: np.ndarray, rpy_rate: np.ndarray) -> np.ndarray:
    """World-frame angular velocity from ZYX Euler angles and their rates; shape (..., 3)."""
    rpy = np.asarray(rpy, dtype=float)
    rate = np.asarray(rpy_rate, dtype=float)
    p, y = rpy[..., 1], rpy[..., 2]
    dr, dp, dy = rate[..., 0], rate[..., 1], rate[..., 2]
    # omega = Rz(y) Ry(p) [dr,0,0] + Rz(y) [0,dp,0] + [0,0,dy]
    wx = np.cos(y) * np.cos(p) * dr - np.sin(y) * dp
    wy = np.sin(y) * np.cos(p) * dr + np.cos(y) * dp
    wz = -np.sin(p) * dr + dy
    return np.stack([wx, wy, wz], axis=-1)


class DeckMotion:
    """The deck's pose and velocity at any time; same params and seed -> same motion."""

    def __init__(self, params: DeckMotionParams, rng: np.random.Generator | int) -> None:
        self.params = params
        rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        self.dofs = params.resolved()
        self._amps: list[np.ndarray] = []
        self._omegas: list[np.ndarray] = []
        self._phases: list[np.ndarray] = []
        for dof in DOFS:  # fixed order: the draws per DOF are stable
            motion = self.dofs[dof]
            if dof == "heave" and params.heave_model == "jonswap":
                comps = _jonswap_components(
                    motion, params.jonswap_components, params.jonswap_gamma, rng
                )
            else:
                comps = _sine_components(motion, params.n_components, params.period_spread, rng)
            self._amps.append(comps[0])
            self._omegas.append(comps[1])
            self._phases.append(comps[2])
        self._centre = np.asarray(params.rotation_centre_m, dtype=float)

    def _series(self, t: np.ndarray, derivative: int) -> np.ndarray:
        """The six DOFs (order DOFS) or their time derivative at times t; shape t.shape + (6,)."""
        t = np.asarray(t, dtype=float)
        out = np.empty(t.shape + (6,))
        for i in range(6):
            arg = t[..., None] * self._omegas[i] + self._phases[i]
            if derivative == 0:
                out[..., i] = np.sum(self._amps[i] * np.sin(arg), axis=-1)
            else:
                out[..., i] = np.sum(self._amps[i] * self._omegas[i] * np.cos(arg), axis=-1)
        return out

    def dof_values(self, t: float | np.ndarray) -> np.ndarray:
        """Raw DOF values (surge, sway, heave, roll, pitch, yaw) at t; shape (..., 6)."""
        return self._series(np.asarray(t, dtype=float), 0)

    def pose(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(position xyz of the deck frame origin, rpy) at t; each of shape t.shape + (3,)."""
        s = self._series(np.asarray(t, dtype=float), 0)
        rpy = s[..., 3:6]
        rot = rotation_matrix(rpy)
        # Rotation about the centre c: origin = c + translation - R c.
        pos = s[..., 0:3] + self._centre - rot @ self._centre
        return pos, rpy

    def quat(self, t: float | np.ndarray) -> np.ndarray:
        """MuJoCo quaternion (w, x, y, z) of the deck attitude at t."""
        return rpy_to_quat(self.pose(t)[1])

    def velocity(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(linear velocity of the deck frame origin, rpy rates) at t, analytic."""
        t = np.asarray(t, dtype=float)
        s = self._series(t, 0)
        ds = self._series(t, 1)
        omega = euler_rates_to_omega(s[..., 3:6], ds[..., 3:6])
        lever = rotation_matrix(s[..., 3:6]) @ self._centre
        lin = ds[..., 0:3] - np.cross(omega, lever)
        return lin, ds[..., 3:6]

    def angular_velocity(
        self, t: float | np.ndarray, frame: Literal["world", "body"] = "world"
    ) -> np.ndarray:
        """Angular velocity (rad/s) in the world frame or the deck's own frame.

        MuJoCo free joints take the body-frame one in qvel[3:6]; slide+ball joints likewise.
        """
        t = np.asarray(t, dtype=float)
        s = self._series(t, 0)
        omega = euler_rates_to_omega(s[..., 3:6], self._series(t, 1)[..., 3:6])
        if frame == "world":
            return omega
        rot = rotation_matrix(s[..., 3:6])
        return np.einsum("...ji,...j->...i", rot, omega)

    def point_world(self, t: float | np.ndarray, point_deck: np.ndarray) -> np.ndarray:
        """World position of a point fixed in the deck frame (e.g. where to place the target)."""
        pos, rpy = self.pose(t)
        return pos + rotation_matrix(rpy) @ np.asarray(point_deck, dtype=float)

    def point_velocity(self, t: float | np.ndarray, point_deck: np.ndarray) -> np.ndarray:
        """World velocity of a point fixed in the deck frame: v + omega x (R p)."""
        lin, _ = self.velocity(t)
        rpy = self.pose(t)[1]
        omega = self.angular_velocity(t, "world")
        return lin + np.cross(omega, rotation_matrix(rpy) @ np.asarray(point_deck, dtype=float))
