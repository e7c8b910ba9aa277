"""Wind gusts and a hovering drone's station-keeping error under them.

`WindField`: mean wind plus turbulence, each axis a first-order Gauss-Markov (Ornstein-Uhlenbeck)
process, the Dryden model reduced to first order. Sampled on a fixed grid (dt) with the exact
discretisation, deterministically from the seed, extended lazily in fixed chunks (so the series
does not depend on the order in which times are queried), read by linear interpolation.

`DroneStationKeeping`: the drone's position error about its hover set-point. Per axis, a PID
position loop closes around a point mass pushed by quadratic drag in the wind:
    e'' = -wn^2 e - 2 zeta wn e' - ki * int(e) + F_drag(w - e') / m,   ki = wn^2 / T_i
The integral term trims out the mean wind (so the mean error tends to zero, as on a real
autopilot); gusts leave the residual error. The loop closes on the drone's *estimate* of its
position, which carries a slow Gauss-Markov navigation wander n (GNSS/vision error): the loop
sees e + n, so the airframe follows -n through the loop's own dynamics (its bandwidth filters
the wander; adding n to the position directly gave the airframe the white-noise velocity of the
wander's increments, ~0.1-0.16 m/s changing every 20 ms, which shook the robot on its stiff
wire: slack a quarter of the time, 0-190 N). The tilt the thrust must take is reported too.
Frames: world, x/y horizontal, z up; wind vectors say where the air moves TO (m/s).
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import ConfigDict, Field
from scipy.linalg import expm

from spibot.config import ParamsModel
from spibot.core.constants import CONTROL_PERIOD_S, GRAVITY_MPS2

_CHUNK_S = 60.0  # lazy extension step: draws happen in fixed-size blocks -> order-independent


class WindParams(ParamsModel):
    """Mean wind and gusts (Dryden-like, first order)."""

    model_config = ConfigDict(frozen=True)

    mean_speed_mps: float = Field(0.0, ge=0.0, le=30.0, description="Mean horizontal speed.")
    direction_rad: float = Field(
        0.0, description="Direction the air moves towards, CCW from world +x (rad)."
    )
    gust_std_mps: float | None = Field(
        None,
        ge=0.0,
        description="Along-wind gust standard deviation; None = turbulence_intensity * mean.",
    )
    turbulence_intensity: float = Field(
        0.2,
        ge=0.0,
        le=1.0,
        description="sigma_u / U near the ground: MIL-F-8785C low-altitude model at h ~2.5 m "
        "gives sigma_u ~ 0.1 U / 0.18^0.4 ~ 0.2 U.",
    )
    lateral_ratio: float = Field(
        0.8, ge=0.0, le=1.5, description="sigma_v / sigma_u (IEC 61400-1 Kaimal: 0.8)."
    )
    vertical_ratio: float = Field(
        0.5, ge=0.0, le=1.5, description="sigma_w / sigma_u (IEC 61400-1 Kaimal: 0.5)."
    )
    length_scale_m: float = Field(
        20.0,
        gt=0.0,
        description="Gust length scale; MIL-F-8785C L_u = h/(0.177+0.000823h)^1.2 ft at "
        "h = 8 ft (2.5 m) is ~19 m. Time constant = L / max(U, min_speed).",
    )
    min_speed_for_tau_mps: float = Field(
        2.0, gt=0.0, description="Floor on U in L/U so calm air keeps a finite time constant."
    )
    time_constant_s: float | None = Field(
        None, gt=0.0, description="Explicit gust time constant; None = length_scale / U."
    )
    dt_s: float = Field(
        CONTROL_PERIOD_S, gt=0.0, le=0.5, description="Sampling step (control tick, 50 Hz)."
    )

    def sigma(self) -> np.ndarray:
        """Gust std along-wind, cross-wind, vertical (m/s)."""
        su = (
            self.gust_std_mps
            if self.gust_std_mps is not None
            else self.turbulence_intensity * self.mean_speed_mps
        )
        return np.array([su, su * self.lateral_ratio, su * self.vertical_ratio])

    def tau(self) -> float:
        """Gust correlation time (s)."""
        if self.time_constant_s is not None:
            return self.time_constant_s
        return self.length_scale_m / max(self.mean_speed_mps, self.min_speed_for_tau_mps)

    def mean_vector(self) -> np.ndarray:
        """Mean wind vector in the world frame (m/s)."""
        c, s = np.cos(self.direction_rad), np.sin(self.direction_rad)
        return np.array([c, s, 0.0]) * self.mean_speed_mps


class _Grid:
    """A lazily extended uniformly sampled series, read by linear interpolation."""

    def __init__(self, dt: float, width: int) -> None:
        self.dt = dt
        self.values = np.empty((0, width))
        # The simulation asks for the same instant several times per control tick.
        self._last_t: float | None = None
        self._last_row = np.empty(width)
        self._covered_t = -math.inf  # series known up to here (set by extend_to)

    def sample(self, t: float | np.ndarray, lead: float, make_chunk) -> np.ndarray:
        """Values at t (clamped to t >= 0), extending the series to t + lead first."""
        if isinstance(t, (int, float)):  # one instant (np.float64 too): cheap scalar path
            t = max(float(t), 0.0)
            if t != self._last_t:
                if t + lead > self._covered_t:
                    self.extend_to(t + lead, make_chunk)
                row = self.row(t)
                row.flags.writeable = False  # shared by the callers of this instant
                self._last_t, self._last_row = t, row
            return self._last_row
        t = np.maximum(np.asarray(t, dtype=float), 0.0)
        self.extend_to(float(np.max(t)) + lead, make_chunk)
        return self.interp(t)

    def extend_to(self, t_max: float, make_chunk) -> None:
        n_chunk = int(round(_CHUNK_S / self.dt))
        while (self.values.shape[0] - 1) * self.dt < t_max:
            self.values = np.concatenate([self.values, make_chunk(n_chunk)], axis=0)
        self._covered_t = (self.values.shape[0] - 1) * self.dt

    def interp(self, t: np.ndarray) -> np.ndarray:
        k = t / self.dt
        i0 = np.clip(np.floor(k).astype(int), 0, self.values.shape[0] - 2)
        frac = (k - i0)[..., None]
        return self.values[i0] * (1.0 - frac) + self.values[i0 + 1] * frac

    def row(self, t: float) -> np.ndarray:
        """interp() for one time, with the same arithmetic but no index arrays."""
        k = t / self.dt
        i0 = min(max(math.floor(k), 0), self.values.shape[0] - 2)
        frac = k - i0
        return self.values[i0] * (1.0 - frac) + self.values[i0 + 1] * frac


def _ou_chunk(
    rng: np.random.Generator, state: np.ndarray, n: int, a: float, sigma: np.ndarray
) -> np.ndarray:
    """n further samples of independent OU processes (exact update), continuing from state."""
    noise = rng.standard_normal((n, state.size)) * sigma * np.sqrt(1.0 - a * a)
    out = np.empty((n, state.size))
    x = state.copy()
    for k in range(n):
        x = a * x + noise[k]
        out[k] = x
    state[:] = x
    return out


class WindField:
    """Wind velocity vector (m/s, world frame) at any time t >= 0."""

    def __init__(self, params: WindParams, rng: np.random.Generator | int) -> None:
        self.params = params
        self._rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        self._sigma = params.sigma()
        self._a = float(np.exp(-params.dt_s / params.tau()))
        self._grid = _Grid(params.dt_s, 3)
        # Stationary start: the first sample is drawn from the process's own distribution.
        self._state = self._rng.standard_normal(3) * self._sigma
        self._grid.values = self._state[None, :].copy()
        c, s = np.cos(params.direction_rad), np.sin(params.direction_rad)
        self._to_world = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        self._mean = params.mean_vector()

    def _chunk(self, n: int) -> np.ndarray:
        return _ou_chunk(self._rng, self._state, n, self._a, self._sigma)

    def gust_wind_frame(self, t: float | np.ndarray) -> np.ndarray:
        """Gust (along-wind, cross-wind, vertical) at t, without the mean."""
        return self._grid.sample(t, self.params.dt_s, self._chunk)

    def velocity(self, t: float | np.ndarray) -> np.ndarray:
        """Wind velocity (m/s, world frame) at t; shape t.shape + (3,)."""
        return self._mean + self.gust_wind_frame(t) @ self._to_world.T


class DroneHoverParams(ParamsModel):
    """A hovering multirotor's position loop and drag (all est.; docs/parameters.md)."""

    model_config = ConfigDict(frozen=True)

    mass_kg: float = Field(
        8.0,
        gt=0.0,
        description="Carrier UAV with winch and robot (est.: 404x502 mm gear, "
        "carries ~2 kg robot + 1 kg target).",
    )
    drag_area_m2: float = Field(
        0.25, gt=0.0, description="Cd*A of drone + stowed robot, side-on (est.)."
    )
    air_density_kgpm3: float = Field(1.225, gt=0.0, description="ISA sea level.")
    natural_freq_radps: float = Field(
        1.2,
        gt=0.0,
        description="Horizontal position-loop natural frequency (est.: ~0.2 Hz, typical of a "
        "heavy multirotor's GNSS position hold).",
    )
    damping_ratio: float = Field(0.8, gt=0.0, description="Horizontal loop damping (est.).")
    integral_time_s: float = Field(
        4.0, gt=0.0, description="Integral (wind trim) time constant T_i; ki = wn^2/T_i (est.)."
    )
    vertical_natural_freq_radps: float = Field(
        2.0, gt=0.0, description="Altitude loop natural frequency (est.: stiffer than xy)."
    )
    vertical_damping_ratio: float = Field(0.9, gt=0.0, description="Altitude loop damping.")
    nav_wander_std_m: float = Field(
        0.05,
        ge=0.0,
        description="Navigation estimate error (RTK GNSS / visual hold ~cm; plain GNSS would be "
        "~0.3-1 m) as a Gauss-Markov wander, horizontal axes (est.).",
    )
    nav_wander_tau_s: float = Field(10.0, gt=0.0, description="Wander time constant (est.).")
    vertical_nav_wander_std_m: float = Field(
        0.03, ge=0.0, description="Altitude estimate wander (rangefinder/baro fusion, est.)."
    )


def _loop_matrices(
    wn: float, zeta: float, ki: float, dt: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation of the loop's state [int(e + n), e, e'].

    Inputs: an acceleration u (drag / mass) and the navigation error n of the estimate the
    loop closes on: int' = e + n, e'' = -ki int - wn^2 (e + n) - 2 zeta wn e' + u. (The
    damping term uses the true velocity: the velocity estimate comes from the IMU-aided
    filter, not from differentiating the wandering position.)
    """
    a = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-ki, -(wn**2), -2.0 * zeta * wn]])
    b = np.array([0.0, 0.0, 1.0])
    e = np.array([1.0, 0.0, -(wn**2)])
    m = np.zeros((5, 5))
    m[:3, :3] = a
    m[:3, 3] = b
    m[:3, 4] = e
    em = expm(m * dt)
    return em[:3, :3], em[:3, 3], em[:3, 4]


class DroneStationKeeping:
    """The drone's offset from its hover set-point (m, world frame) vs time, under wind."""

    def __init__(
        self, params: DroneHoverParams, wind: WindField, rng: np.random.Generator | int
    ) -> None:
        self.params = params
        self.wind = wind
        self._rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        self.dt = wind.params.dt_s
        p = params
        ki_xy = p.natural_freq_radps**2 / p.integral_time_s
        ki_z = p.vertical_natural_freq_radps**2 / p.integral_time_s
        self._gains = [
            (p.natural_freq_radps, p.damping_ratio, ki_xy),
            (p.natural_freq_radps, p.damping_ratio, ki_xy),
            (p.vertical_natural_freq_radps, p.vertical_damping_ratio, ki_z),
        ]
        disc = [_loop_matrices(wn, z, ki, self.dt) for wn, z, ki in self._gains]
        # One block-diagonal step for the three axes (state order: axis-major
        # [int(e + n), e, e']), driven by the drag acceleration (b9) and the wander n (e9).
        self._a9 = np.zeros((9, 9))
        self._b9 = np.zeros((9, 3))
        self._e9 = np.zeros((9, 3))
        for axis, (ad, bd, ed) in enumerate(disc):
            self._a9[3 * axis : 3 * axis + 3, 3 * axis : 3 * axis + 3] = ad
            self._b9[3 * axis : 3 * axis + 3, axis] = bd
            self._e9[3 * axis : 3 * axis + 3, axis] = ed
        self._wn = np.array([g[0] for g in self._gains])
        self._zeta = np.array([g[1] for g in self._gains])
        self._ki = np.array([g[2] for g in self._gains])
        self._nav_sigma = np.array(
            [p.nav_wander_std_m, p.nav_wander_std_m, p.vertical_nav_wander_std_m]
        )
        self._nav_a = float(np.exp(-self.dt / p.nav_wander_tau_s))
        self._nav = self._rng.standard_normal(3) * self._nav_sigma
        # Start settled (the drone has been hovering a while): trimmed for the mean wind, and
        # where its estimate puts the set-point (e = -n).
        a_mean = self._drag(wind.params.mean_vector()) / p.mass_kg
        self._x = np.zeros((3, 3))
        for axis, (_, _, ki) in enumerate(self._gains):
            self._x[axis, 0] = a_mean[axis] / ki
            self._x[axis, 1] = -self._nav[axis]
        # Columns: offset xyz, velocity xyz, roll, pitch.
        self._grid = _Grid(self.dt, 8)
        self._grid.values = self._rows(
            wind.velocity(0.0)[None, :], self._x[None], self._nav[None, :]
        )
        self._t_next = self.dt

    def _drag(self, rel_air: np.ndarray) -> np.ndarray:
        p = self.params
        return 0.5 * p.air_density_kgpm3 * p.drag_area_m2 * np.linalg.norm(rel_air) * rel_air

    def _rows(self, winds: np.ndarray, xs: np.ndarray, nav: np.ndarray) -> np.ndarray:
        """Output rows (offset, velocity, roll, pitch) for states xs (n, 3 axes, 3)."""
        rel = winds - xs[:, :, 2]
        p = self.params
        force = 0.5 * p.air_density_kgpm3 * p.drag_area_m2 * np.linalg.norm(rel, axis=1)[:, None]
        force = force * rel
        ki, wn, zeta = self._ki, self._wn, self._zeta
        # The loop acts on the estimated error e + n (the integral state already is of it).
        acc = -ki * xs[:, :, 0] - wn**2 * (xs[:, :, 1] + nav) - 2 * zeta * wn * xs[:, :, 2]
        acc = acc + force / p.mass_kg
        # Thrust = m (a + g z) - F_drag; body z must point along it (yaw held at zero).
        thrust = p.mass_kg * (acc + np.array([0.0, 0.0, GRAVITY_MPS2])) - force
        pitch = np.arctan2(thrust[:, 0], thrust[:, 2])
        roll = np.arctan2(-thrust[:, 1], np.hypot(thrust[:, 0], thrust[:, 2]))
        return np.column_stack([xs[:, :, 1], xs[:, :, 2], roll, pitch])

    def _chunk(self, n: int) -> np.ndarray:
        noise = self._rng.standard_normal((n, 3)) * self._nav_sigma
        noise *= np.sqrt(1.0 - self._nav_a**2)
        nav = np.empty((n, 3))
        for k in range(n):
            self._nav = self._nav_a * self._nav + noise[k]
            nav[k] = self._nav
        times = self._t_next + self.dt * np.arange(n)
        winds = self.wind.velocity(np.concatenate([[times[0] - self.dt], times]))
        xs = np.empty((n, 9))
        x = self._x.reshape(9).copy()
        a9, b9, e9 = self._a9, self._b9, self._e9
        c = 0.5 * self.params.air_density_kgpm3 * self.params.drag_area_m2 / self.params.mass_kg
        for k in range(n):
            # Drag and the wander held over the step (zero-order hold), taken at its start.
            rel = winds[k] - x[2::3]
            x = a9 @ x + b9 @ (c * np.sqrt(rel @ rel) * rel) + e9 @ nav[k]
            xs[k] = x
        self._x = x.reshape(3, 3).copy()
        self._t_next = float(times[-1] + self.dt)
        return self._rows(winds[1:], xs.reshape(n, 3, 3), nav)

    def _at(self, t: float | np.ndarray) -> np.ndarray:
        return self._grid.sample(t, self.dt, self._chunk)

    def drone_offset(self, t: float | np.ndarray) -> np.ndarray:
        """Position error of the drone from its set-point (m, world xyz) at t."""
        return self._at(t)[..., 0:3]

    def drone_velocity(self, t: float | np.ndarray) -> np.ndarray:
        """Velocity of the drone (m/s, world) at t (the set-point is still)."""
        return self._at(t)[..., 3:6]

    def drone_rpy(self, t: float | np.ndarray) -> np.ndarray:
        """Drone attitude (roll, pitch, yaw=0) the thrust needs at t (rad)."""
        rp = self._at(t)[..., 6:8]
        return np.concatenate([rp, np.zeros(rp.shape[:-1] + (1,))], axis=-1)
