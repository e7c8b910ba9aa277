"""Tether load state (slack / hanging / hanging with target) from the FSR402, plus a fallback.

The FSR chain is non-linear and saturating, so the classifier works on levels calibrated
online rather than on newtons: the 'hanging' level is learned from the first readings after
boot (the robot starts stowed under the drone, its weight on the wire), the 'slack' level
while slack after touchdown; 'hanging with target' is a level above 'hanging' by a margin.
Nominal counts from a config can seed or replace the calibration. When the FSR is unhealthy,
`GroundContactFallback` decides 'landed' from the ultrasonic range to ground (short and
stable) and the IMU, and 'grip secure' from the case held at a constant short range under the
body plus the legs stalled on it (the paper: assess the grip by other means).
"""

from __future__ import annotations

import math
from collections import deque
from enum import StrEnum

from pydantic import Field

from spibot.config import ParamsModel
from spibot.core.constants import GRAVITY_MPS2
from spibot.core.dwell import Dwell
from spibot.core.load_state import LoadState
from spibot.devices import ForceReading, ImuReading


class ForceHealth(StrEnum):
    UNKNOWN = "unknown"
    OK = "ok"
    DEAD = "dead"  # no readings
    STUCK = "stuck"  # the same loaded code for too long
    OUT_OF_RANGE = "out_of_range"  # outside the ADC's plausible span (rail, wiring)
    IMPLAUSIBLE = "implausible"  # no load seen while the robot is known to hang


class TetherLoadParams(ParamsModel):
    nominal_slack_counts: float = Field(
        0.0,
        description="Unloaded FSR (~10 MOhm) over a 10 kOhm pull-down reads ~5 mV = ~0 counts "
        "(HW); replaced online by the measured slack level.",
    )
    nominal_hanging_counts: float | None = Field(
        None, description="Optional config value; otherwise learned from the boot readings."
    )
    nominal_with_target_counts: float | None = Field(
        None, description="Optional config value; the with-target threshold is then the midpoint."
    )
    adc_min_counts: int = Field(-200, description="Below: wiring fault (ADS1115 offset ~0).")
    adc_max_counts: int = Field(
        32000, description="Above: ADC at its 32767 rail, not a load (ADS1115 16-bit signed)."
    )
    fast_tau_s: float = Field(
        0.1, gt=0, description="Low-pass for slack/hanging (SIM: tendon force chatters)."
    )
    slow_tau_s: float = Field(
        0.3,
        gt=0,
        description="Low-pass for the with-target decision: smooths tether jerks; the slower "
        "pendulum swing (~0.35 Hz at 2 m) is covered by the margin and the dwell.",
    )
    hang_calib_samples: int = Field(
        25, ge=3, description="Boot readings for the hanging level (0.5 s at 50 Hz)."
    )
    min_span_counts: float = Field(
        500.0,
        gt=0,
        description="Hanging must read this far above slack, else the FSR sees no load while "
        "the robot hangs: implausible (FSR 0.2 N -> 1.3 V, far above it, HW).",
    )
    enter_hanging_frac: float = Field(
        0.6, gt=0, lt=1, description="Hysteresis: slack->hanging above this fraction of span."
    )
    exit_hanging_frac: float = Field(
        0.4, gt=0, lt=1, description="Hysteresis: hanging->slack below this fraction of span."
    )
    target_margin_counts: float = Field(
        150.0,
        gt=0,
        description="With-target = hanging + margin. The FSR saturates (HW): 20 N vs 30 N is "
        "only ~400 counts at 5 V/10 kOhm, so the margin is small and absolute.",
    )
    target_margin_sigma: float = Field(
        4.0, ge=0, description="... or this many std of the hanging calibration, if larger."
    )
    target_exit_frac: float = Field(
        0.5, gt=0, lt=1, description="Leave with-target below hanging + this x margin."
    )
    dwell_slack_s: float = Field(0.3, ge=0, description="Slack must persist this long (est.).")
    dwell_hanging_s: float = Field(0.2, ge=0, description="Hanging must persist (est.).")
    dwell_target_s: float = Field(0.5, ge=0, description="With-target must persist (est.).")
    hanging_tau_s: float = Field(5.0, gt=0, description="Slow tracking of the hanging level.")
    slack_tau_s: float = Field(2.0, gt=0, description="Slow tracking of the slack level.")
    dead_after_s: float = Field(0.5, gt=0, description="No reading this long = dead (50 Hz).")
    stuck_after_s: float = Field(
        1.5,
        gt=0,
        description="Identical code this long while loaded = stuck: tether tension always "
        "fluctuates; an unloaded FSR may legitimately sit at one code.",
    )
    stuck_min_counts: float = Field(200.0, description="Stuck check only above this code.")
    range_window: int = Field(25, ge=1, description="Readings judged for out-of-range health.")


def _lp(prev: float | None, x: float, dt: float, tau: float) -> float:
    if prev is None:
        return x
    return prev + min(1.0, max(dt, 0.0) / tau) * (x - prev)


class TetherLoadClassifier:
    """FSR counts -> LoadState with calibration, hysteresis, dwell and health."""

    def __init__(self, params: TetherLoadParams | None = None) -> None:
        self.p = params or TetherLoadParams()
        self.slack_level = self.p.nominal_slack_counts
        self.hanging_level: float | None = self.p.nominal_hanging_counts
        self.hanging_sigma = 0.0
        self._calib: list[int] | None = [] if self.hanging_level is None else None
        self.calibration_failed = False
        self.state = LoadState.UNKNOWN
        self._cand: LoadState | None = None
        self._cand_since = 0.0
        self._fast: float | None = None
        self._slow: float | None = None
        self._t_prev: float | None = None
        self._t_first: float | None = None
        self._t_last: float | None = None
        self._same_code = Dwell(self.p.stuck_after_s)  # the ADC repeating one code
        self._last_code: int | None = None
        self._inrange: deque[bool] = deque(maxlen=self.p.range_window)
        self.n_readings = 0
        self.n_out_of_range = 0

    def note_time(self, t: float) -> None:
        if self._t_first is None:
            self._t_first = t

    def begin_hanging_calibration(self) -> None:
        """The robot is known to hang right now (stowed, or lifted after a retry)."""
        self._calib = []

    # -- input -------------------------------------------------------------------------------
    def on_force(self, f: ForceReading) -> LoadState:
        p, t, c = self.p, f.t, f.adc_counts
        self.note_time(t)
        self._t_last = t
        self.n_readings += 1
        self._same_code.update(t, c == self._last_code)
        self._last_code = c
        ok = p.adc_min_counts <= c <= p.adc_max_counts
        self._inrange.append(ok)
        if not ok:
            self.n_out_of_range += 1
            return self.state
        dt = 0.0 if self._t_prev is None else t - self._t_prev
        self._t_prev = t
        self._fast = _lp(self._fast, c, dt, p.fast_tau_s)
        self._slow = _lp(self._slow, c, dt, p.slow_tau_s)
        if self._calib is not None:
            self._calibrate(c)
        if self.hanging_level is not None:
            self._classify(t, dt)
        return self.state

    def _calibrate(self, c: int) -> None:
        assert self._calib is not None
        self._calib.append(c)
        if len(self._calib) < self.p.hang_calib_samples:
            return
        xs = sorted(self._calib)
        med = xs[len(xs) // 2]
        mad = sorted(abs(x - med) for x in xs)[len(xs) // 2]
        self._calib = None
        if med - self.slack_level < self.p.min_span_counts:
            self.calibration_failed = True
            return
        self.calibration_failed = False
        self.hanging_level = float(med)
        self.hanging_sigma = 1.4826 * mad
        self.state = LoadState.HANGING

    def target_margin(self) -> float:
        p = self.p
        if p.nominal_with_target_counts is not None and self.hanging_level is not None:
            return max(1.0, 0.5 * (p.nominal_with_target_counts - self.hanging_level))
        return max(p.target_margin_counts, p.target_margin_sigma * self.hanging_sigma)

    def _classify(self, t: float, dt: float) -> None:
        p = self.p
        assert self.hanging_level is not None and self._fast is not None
        assert self._slow is not None
        span = self.hanging_level - self.slack_level
        margin = self.target_margin()
        loaded_thr = p.exit_hanging_frac if self.state != LoadState.SLACK else p.enter_hanging_frac
        loaded = self._fast > self.slack_level + loaded_thr * span
        if not loaded:
            cand = LoadState.SLACK
        else:
            in_target = self.state == LoadState.HANGING_WITH_TARGET
            thr = self.hanging_level + (p.target_exit_frac * margin if in_target else margin)
            cand = LoadState.HANGING_WITH_TARGET if self._slow > thr else LoadState.HANGING
        if cand == self.state:
            self._cand = None
        else:
            if cand != self._cand:
                self._cand, self._cand_since = cand, t
            dwell = {
                LoadState.SLACK: p.dwell_slack_s,
                LoadState.HANGING: p.dwell_hanging_s,
                LoadState.HANGING_WITH_TARGET: p.dwell_target_s,
            }[cand]
            if t - self._cand_since >= dwell:
                self.state, self._cand = cand, None
        # Slow level tracking on readings that clearly belong to a level.
        if (
            self.state == LoadState.SLACK
            and cand == LoadState.SLACK
            and abs(self._fast - self.slack_level) < 0.1 * span
        ):
            self.slack_level = _lp(self.slack_level, self._fast, dt, p.slack_tau_s)
        elif (
            self.state == LoadState.HANGING
            and cand == LoadState.HANGING
            and -max(margin, 0.05 * span) < self._slow - self.hanging_level < 0.5 * margin
            and abs(self._fast - self._slow) < margin
        ):
            self.hanging_level = _lp(self.hanging_level, self._slow, dt, p.hanging_tau_s)

    # -- output ------------------------------------------------------------------------------
    def health(self, t: float) -> ForceHealth:
        p = self.p
        if self._t_first is None:
            return ForceHealth.UNKNOWN
        ref = self._t_last if self._t_last is not None else self._t_first
        if t - ref > p.dead_after_s:
            return ForceHealth.DEAD
        if self._inrange and sum(1 for ok in self._inrange if not ok) * 2 >= len(self._inrange):
            return ForceHealth.OUT_OF_RANGE
        if (
            self._same_code.has_held(t)
            and self._last_code is not None
            and self._last_code > p.stuck_min_counts
        ):
            return ForceHealth.STUCK
        if self.calibration_failed:
            return ForceHealth.IMPLAUSIBLE
        return ForceHealth.OK

    def status(self, t: float) -> dict:
        return {
            "state": str(self.state),
            "health": str(self.health(t)),
            "filtered_counts": self._fast,
            "slack_level": self.slack_level,
            "hanging_level": self.hanging_level,
            "target_threshold": (
                None if self.hanging_level is None else self.hanging_level + self.target_margin()
            ),
            "readings": self.n_readings,
            "out_of_range": self.n_out_of_range,
        }


class FallbackParams(ParamsModel):
    ground_max_m: float = Field(
        0.35, gt=0, description="Range to ground 'short' when standing (open height 225 mm, HW)."
    )
    stable_span_m: float = Field(
        0.03, gt=0, description="Max-min of recent ranges for 'stable' (noise a few mm, HW)."
    )
    window_s: float = Field(1.0, gt=0, description="Range window for short-and-stable.")
    min_readings: int = Field(5, ge=2, description="Readings in the window (~8 Hz each, HW).")
    liftoff_range_m: float = Field(
        0.45, gt=0, description="All ranges longer than this for liftoff_s = airborne."
    )
    liftoff_s: float = Field(0.5, gt=0, description="Persistence of the long range (est.).")
    swing_gyro_radps: float = Field(
        1.0,
        gt=0,
        description="Low-passed |gyro| above this = swinging/twisting on the wire, not standing "
        "(a rolling deck stays below ~0.2 rad/s: 10 deg at 6 s, SIM).",
    )
    impact_mps2: float = Field(
        4.0, gt=0, description="| |a| - g | spike above this = touchdown impact (est., 0.4 g)."
    )
    quiet_gyro_radps: float = Field(0.2, gt=0, description="IMU-only route: quiet after impact.")
    quiet_s: float = Field(1.0, gt=0, description="IMU-only route: quiet this long.")
    case_max_m: float = Field(
        0.12,
        gt=0,
        description="Case held under the body reads at most this (standing 0.1-0.2 m minus the "
        "98 mm case, HW).",
    )
    case_span_m: float = Field(0.01, gt=0, description="Held case: range constant within 1 cm.")


class GroundContactFallback:
    """Landed / airborne / grip-secure without the FSR: ultrasonic range and IMU."""

    def __init__(self, params: FallbackParams | None = None) -> None:
        self.p = params or FallbackParams()
        self.reset()

    def reset(self) -> None:
        self.landed = False
        self._ranges: dict[str, deque[tuple[float, float]]] = {}
        # While landed: every healthy sensor's newest range long, this long = airborne.
        self._ranges_long = Dwell(self.p.liftoff_s)
        self._gyro_lp = 0.0
        self._t_imu: float | None = None
        self._t_impact: float | None = None
        self._imu_quiet = Dwell(self.p.quiet_s)  # broken off by every impact
        self.legs_stalled = False
        self.reason = "none"

    def on_imu(self, i: ImuReading) -> None:
        dt = 0.01 if self._t_imu is None else max(i.t - self._t_imu, 0.0)
        self._t_imu = i.t
        w = math.sqrt(sum(x * x for x in i.gyro_radps))
        self._gyro_lp = _lp(self._gyro_lp, w, dt, 0.3)
        amag = math.sqrt(sum(x * x for x in i.accel_mps2))
        impact = abs(amag - GRAVITY_MPS2) > self.p.impact_mps2
        if impact:
            self._t_impact = i.t
        quiet = self._gyro_lp < self.p.quiet_gyro_radps and abs(amag - GRAVITY_MPS2) < 1.0
        self._imu_quiet.update(i.t, not impact and quiet)

    def on_range(self, sensor: str, t: float, distance_m: float | None) -> None:
        if distance_m is None:
            return
        q = self._ranges.setdefault(sensor, deque(maxlen=32))
        q.append((t, distance_m))

    def _recent(self, sensor: str, t: float) -> list[float]:
        q = self._ranges.get(sensor, ())
        return [d for (tr, d) in q if t - tr <= self.p.window_s]

    def _short_stable(self, xs: list[float], hi: float, span: float) -> bool:
        return len(xs) >= self.p.min_readings and max(xs) <= hi and max(xs) - min(xs) <= span

    def update(self, t: float, healthy_sensors: list[str]) -> bool:
        p = self.p
        recents = {s: self._recent(s, t) for s in healthy_sensors}
        swinging = self._gyro_lp > p.swing_gyro_radps
        if not self.landed:
            if not swinging and any(
                self._short_stable(xs, p.ground_max_m, p.stable_span_m) for xs in recents.values()
            ):
                self.landed, self.reason = True, "range_short_stable"
            elif (
                not healthy_sensors
                and self._t_impact is not None
                and (quiet_since := self._imu_quiet.since) is not None
                # Later in time too: a repeated or out-of-order IMU timestamp does not count.
                and quiet_since > self._t_impact
                and self._imu_quiet.has_held(t)
            ):
                self.landed, self.reason = True, "imu_impact_then_quiet"
        else:
            lasts = [xs[-1] for xs in recents.values() if xs]
            ranges_long = bool(lasts) and all(d > p.liftoff_range_m for d in lasts)
            if self._ranges_long.update(t, ranges_long):
                self.landed, self.reason = False, "range_long"
        return self.landed

    def grip_secure(self, t: float, healthy_sensors: list[str]) -> bool:
        """Legs stalled on the case and the case at a constant short range under the body."""
        if not self.legs_stalled:
            return False
        return any(
            self._short_stable(self._recent(s, t), self.p.case_max_m, self.p.case_span_m)
            for s in healthy_sensors
        )

    def load_state(self, t: float, healthy_sensors: list[str], lifted: bool) -> LoadState:
        """Best LoadState without the FSR; `lifted` = the mission says we are being reeled in."""
        if self.grip_secure(t, healthy_sensors) and lifted:
            return LoadState.HANGING_WITH_TARGET
        if self.landed:
            return LoadState.SLACK
        lasts = [xs[-1] for s in healthy_sensors if (xs := self._recent(s, t))]
        if lifted or (lasts and all(d > self.p.liftoff_range_m for d in lasts)):
            return LoadState.HANGING
        return LoadState.UNKNOWN
