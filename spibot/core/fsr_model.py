"""The FSR402 tether-load sensor chain as plain functions (shared by the simulation and the
robot's estimator).

Chain: tether tension -> compliance of the platelet/wire mount (two-pole low-pass) ->
mechanical load share onto the FSR's active area -> FSR resistance (power law through the
FSR402 datasheet points, ~10 MOhm below actuation) -> voltage divider (5 V, 10 kOhm
pull-down) -> ADS1115 counts (+-6.144 V PGA, 187.5 uV/LSB, 16-bit signed).

The estimator uses `expected_counts_for_mass` / `tether_force_from_counts` with the nominal
part; the simulation draws a `FsrPart` per seed (part-to-part gain, supply and resistor
tolerances) and adds per-reading repeatability noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import cast

import numpy as np
from pydantic import Field

from spibot.config import ParamsModel
from spibot.core.constants import STANDARD_GRAVITY_MPS2

# FSR402 datasheet / Interlink integration guide: (force N, resistance Ohm).
DATASHEET_POINTS: tuple[tuple[float, float], ...] = (
    (0.2, 30e3),
    (1.0, 6e3),
    (10.0, 1e3),
    (100.0, 250.0),
)


def fit_power_law(
    points: tuple[tuple[float, float], ...] = DATASHEET_POINTS,
) -> tuple[float, float]:
    """Least-squares fit of log R = log k + b log F; returns (k = R at 1 N in Ohm, b)."""
    f = np.log([p[0] for p in points])
    r = np.log([p[1] for p in points])
    b, log_k = np.polyfit(f, r, 1)
    return float(math.exp(log_k)), float(b)


class ForceSensorParams(ParamsModel):
    """FSR402 on the tether platelet, read through a divider by an ADS1115."""

    rate_hz: float = Field(50.0, gt=0, description="Sample rate (task brief; ADS1115 at 128 SPS).")
    mount_tau_s: float = Field(
        0.05,
        gt=0,
        description="Time constant of each of two cascaded first-order stages modelling the "
        "compliance of the platelet/wire mount (est.; 10-90 % rise ~0.17 s, attenuates the "
        "~60 Hz tendon-limit chatter seen in MuJoCo by ~300x).",
    )
    load_share: float = Field(
        0.05,
        gt=0,
        le=1,
        description="Fraction of the tether tension carried by the FSR's active area (a 1:20 "
        "lever / parallel elastomer pad; design choice so 2 kg and 3 kg hanging land near 1 N "
        "and 1.5 N, the steep part of the divider curve; see docs/parameters.md).",
    )
    r_open_ohm: float = Field(
        10e6, gt=0, description="Unloaded resistance (FSR402 sheet: >10 MOhm)."
    )
    actuation_force_n: float = Field(
        0.15, ge=0, description="Force on the FSR below which it stays open (sheet: 0.1-0.2 N)."
    )
    law_k_ohm: float = Field(
        7138.0,
        gt=0,
        description="Power law R = k F^b: k, R at 1 N (log-log least squares through the "
        "sheet points 0.2 N/30k, 1 N/6k, 10 N/1k, 100 N/250 Ohm).",
    )
    law_exponent: float = Field(-0.765, lt=0, description="Power law exponent b (same fit).")
    repeatability: float = Field(
        0.01,
        ge=0,
        description="Sigma of the slowly varying relative resistance error (sheet: +-2 % "
        "single-part repeatability, taken as 2 sigma); a Gauss-Markov process, so averaging "
        "does not remove it.",
    )
    repeatability_tau_s: float = Field(
        1.0, gt=0, description="Correlation time of that error (est.: a loading episode)."
    )
    resolution_noise: float = Field(
        0.0025,
        ge=0,
        description="White relative resistance noise per reading (sheet: force resolution "
        "better than 0.5 % of full scale; half of it as 1 sigma).",
    )
    part_to_part: float = Field(
        0.10,
        ge=0,
        lt=1,
        description="Per-part resistance gain drawn uniformly in 1 +- this (HW: ~10 %).",
    )
    supply_v: float = Field(5.0, gt=0, description="Divider supply V+ (HW: 5 V).")
    supply_tolerance: float = Field(
        0.01, ge=0, description="Per-unit supply error, uniform +- (est.: regulated 5 V, 1 %)."
    )
    r_m_ohm: float = Field(10e3, gt=0, description="Pull-down R_M (HW: 10 kOhm).")
    r_m_tolerance: float = Field(
        0.01, ge=0, description="Pull-down tolerance, uniform +- (1 % part)."
    )
    adc_full_scale_v: float = Field(
        6.144, gt=0, description="ADS1115 PGA range +-6.144 V (covers the 0-5 V divider)."
    )
    adc_bits: int = Field(16, ge=8, le=24, description="ADS1115: 16-bit signed two's complement.")
    adc_noise_lsb: float = Field(
        0.5, ge=0, description="ADC input noise sigma in LSB (ADS1115 at +-6.144 V: < 1 LSB)."
    )

    @property
    def lsb_v(self) -> float:
        return cast(float, self.adc_full_scale_v / 2 ** (self.adc_bits - 1))

    @property
    def counts_max(self) -> int:
        return cast(int, 2 ** (self.adc_bits - 1) - 1)

    @property
    def counts_min(self) -> int:
        return cast(int, -(2 ** (self.adc_bits - 1)))


@dataclass(frozen=True)
class FsrPart:
    """One physical unit: FSR resistance gain, actual supply voltage and pull-down value."""

    gain: float
    supply_v: float
    r_m_ohm: float


def nominal_part(params: ForceSensorParams) -> FsrPart:
    return FsrPart(gain=1.0, supply_v=params.supply_v, r_m_ohm=params.r_m_ohm)


def draw_part(params: ForceSensorParams, rng: np.random.Generator) -> FsrPart:
    """A unit off the shelf: tolerances drawn uniformly within their bands."""

    def within(tol: float) -> float:
        return 1.0 + float(rng.uniform(-tol, tol))

    return FsrPart(
        gain=within(params.part_to_part),
        supply_v=params.supply_v * within(params.supply_tolerance),
        r_m_ohm=params.r_m_ohm * within(params.r_m_tolerance),
    )


def fsr_resistance_ohm(fsr_force_n: float, params: ForceSensorParams, gain: float = 1.0) -> float:
    """Resistance for a force on the FSR's active area (noise-free)."""
    if fsr_force_n < params.actuation_force_n or fsr_force_n <= 0.0:
        return params.r_open_ohm
    r_law = gain * params.law_k_ohm * fsr_force_n**params.law_exponent
    # Leakage through the open film stays in parallel with the conducting path.
    return cast(float, 1.0 / (1.0 / r_law + 1.0 / params.r_open_ohm))


def divider_voltage_v(r_fsr_ohm: float, supply_v: float, r_m_ohm: float) -> float:
    """Vout = V+ R_M / (R_M + R_FSR) (FSR on the high side, R_M to ground)."""
    return supply_v * r_m_ohm / (r_m_ohm + r_fsr_ohm)


def adc_counts(voltage_v: float, params: ForceSensorParams) -> int:
    """Ideal ADS1115 conversion with saturation at the code limits."""
    code = round(voltage_v / params.lsb_v)
    return int(min(max(code, params.counts_min), params.counts_max))


def counts_for_tether_force(
    tether_force_n: float, params: ForceSensorParams, part: FsrPart | None = None
) -> int:
    """Noise-free counts for a steady tether tension (N)."""
    part = part or nominal_part(params)
    r = fsr_resistance_ohm(max(tether_force_n, 0.0) * params.load_share, params, part.gain)
    return adc_counts(divider_voltage_v(r, part.supply_v, part.r_m_ohm), params)


def expected_counts_for_mass(
    mass_kg: float,
    params: ForceSensorParams,
    part: FsrPart | None = None,
    g: float = STANDARD_GRAVITY_MPS2,
) -> int:
    """Counts when `mass_kg` hangs still from the tether (0 = slack)."""
    return counts_for_tether_force(mass_kg * g, params, part)


def tether_force_from_counts(
    counts: float, params: ForceSensorParams, part: FsrPart | None = None
) -> float:
    """Approximate inverse of the chain: tether tension (N) from counts; 0 below actuation."""
    part = part or nominal_part(params)
    v = counts * params.lsb_v
    if v <= 0.0:
        return 0.0
    if v >= part.supply_v:
        return math.inf
    r_fsr = part.r_m_ohm * (part.supply_v / v - 1.0)
    r_act = fsr_resistance_ohm(max(params.actuation_force_n, 1e-9), params, part.gain)
    if r_fsr > r_act:
        return 0.0
    r_law = 1.0 / (1.0 / r_fsr - 1.0 / params.r_open_ohm)
    f_fsr = (r_law / (part.gain * params.law_k_ohm)) ** (1.0 / params.law_exponent)
    return cast(float, f_fsr / params.load_share)


def repeatability_step(
    error: float, dt: float, params: ForceSensorParams, rng: np.random.Generator
) -> float:
    """Advance the slow relative resistance error (exact Ornstein-Uhlenbeck step)."""
    rho = math.exp(-max(dt, 0.0) / params.repeatability_tau_s)
    sigma = params.repeatability * math.sqrt(1.0 - rho * rho)
    return rho * error + sigma * float(rng.standard_normal())


def sample_counts(
    tether_force_n: float,
    params: ForceSensorParams,
    part: FsrPart,
    rng: np.random.Generator,
    slow_error: float = 0.0,
) -> int:
    """One noisy conversion for the (already mount-filtered) tether tension.

    `slow_error` is the current value of `repeatability_step`'s process.
    """
    r = fsr_resistance_ohm(max(tether_force_n, 0.0) * params.load_share, params, part.gain)
    r *= max(1.0 + slow_error + params.resolution_noise * float(rng.standard_normal()), 0.05)
    v = divider_voltage_v(r, part.supply_v, part.r_m_ohm)
    v += params.adc_noise_lsb * params.lsb_v * float(rng.standard_normal())
    return adc_counts(v, params)


class MountFilter:
    """Two cascaded first-order lags (critically damped second order), exact per step.

    Models the compliance of the platelet/wire mount: the force on the FSR cannot follow the
    impulsive tendon-limit force that MuJoCo produces while the wire is paid out.
    """

    def __init__(self, tau_s: float, initial: float = 0.0) -> None:
        self.tau_s = tau_s
        self.stage1 = initial
        self.stage2 = initial
        self._dt, self._a = -1.0, 0.0

    def step(self, x: float, dt: float) -> float:
        if dt > 0.0:
            if dt != self._dt:  # cache the exact step gain for a fixed timestep
                self._dt, self._a = dt, 1.0 - math.exp(-dt / self.tau_s)
            a = self._a
            self.stage1 += a * (x - self.stage1)
            self.stage2 += a * (self.stage1 - self.stage2)
        return self.stage2

    @property
    def value(self) -> float:
        return self.stage2
