"""Target-under-the-body detection from the two downward HC-SR04 sensors, with sensor health.

Each sensor learns its ground baseline (its height above the ground while standing) after
touchdown. A valid echo shorter than the baseline by more than a margin means the 98 mm tall
case is under that sensor. Per-sensor m-of-n voting gives hysteresis; both healthy sensors
must agree to enter over_target (the paper: two sensors ensure the target is centred), it is
left only when neither sees the case any more; when one sensor is unhealthy the other one
decides alone under a stricter rule (more votes and a dwell time).
"""

from __future__ import annotations

from collections import deque
from enum import StrEnum

from pydantic import Field

from spibot.config import ParamsModel
from spibot.core.dwell import Dwell
from spibot.devices import RangeReading

SENSORS: tuple[str, str] = ("front", "rear")


class RangeHealth(StrEnum):
    UNKNOWN = "unknown"  # no reading yet
    OK = "ok"
    DEAD = "dead"  # no valid echo (or no reading at all) for too long
    STUCK = "stuck"  # identical values for too long while the robot moves
    IMPLAUSIBLE = "implausible"  # most recent readings out of range or jumping impossibly


class UltrasonicParams(ParamsModel):
    min_range_m: float = Field(0.02, gt=0, description="HC-SR04 blind zone 2 cm (HW).")
    max_range_m: float = Field(4.0, gt=0, description="HC-SR04 maximum range 4 m (HW).")
    target_margin_m: float = Field(
        0.05,
        gt=0,
        description="Reading shorter than the baseline by more than this = case under the "
        "sensor. Half the 98 mm case height (HW): clears posture bobbing and mm noise.",
    )
    baseline_samples: int = Field(
        5, ge=1, description="Valid readings (median) to learn the baseline: ~0.6 s at 8 Hz."
    )
    baseline_min_m: float = Field(
        0.05, gt=0, description="Sanity band for a learned baseline (standing 0.1-0.2 m, est.)."
    )
    baseline_max_m: float = Field(
        0.35, gt=0, description="Sanity band for a learned baseline (open height 225 mm, HW)."
    )
    baseline_tau_s: float = Field(
        2.0, gt=0, description="EMA time constant tracking slow posture/terrain changes (est.)."
    )
    relearn_after_s: float = Field(
        2.0,
        gt=0,
        description="Readings persistently LONGER than baseline+margin this long: relearn "
        "(the ground dropped away, e.g. the robot stepped off a ledge).",
    )
    vote_n: int = Field(
        4,
        ge=1,
        description="Votes window per sensor (4 readings = 0.5 s at 8 Hz). Short on purpose: "
        "the window in which both sensors are over a 214 mm case is only a few cm of travel.",
    )
    vote_on: int = Field(
        2, ge=1, description="Short votes of vote_n to switch a sensor on (mm noise vs 50 mm)."
    )
    vote_off: int = Field(
        0, ge=0, description="At most this many short votes of vote_n: switch off (hysteresis)."
    )
    vote_window_s: float = Field(
        1.0, gt=0, description="Votes older than this are dropped (stale sensor = no opinion)."
    )
    single_vote_n: int = Field(5, ge=1, description="Stricter window with one sensor only.")
    single_vote_on: int = Field(
        4, ge=1, description="Stricter on-count with one sensor only (4 of 5 vs 2 of 4)."
    )
    single_dwell_s: float = Field(
        0.2,
        ge=0,
        description="One sensor alone must keep seeing the case this long (rejects lone "
        "spurious returns that two sensors would have vetoed).",
    )
    single_front_advance_m: float = Field(
        0.12,
        ge=0,
        description="Front sensor alone: it sees the case's near edge while the body centre is "
        "still ~0.17-0.19 m short of the case centre (sensor ~0.08 m ahead of centre, est.; "
        "half case 86-107 mm, HW), so the robot must walk on this far (odometry) first. The "
        "rear sensor alone sees the case only once the centre is near it: no advance needed.",
    )
    handoff_s: float = Field(
        1.0,
        ge=0,
        description="Rear sensor switching on while the front one saw the case within this "
        "time also means centred: the case passed from the front to the rear sensor under "
        "the body. Both at once lasts only ~1 cm of travel when the 172 mm side lies along "
        "the 0.16 m sensor spacing, which the 2-of-4 vote at 8 Hz missed (seen in simulation: "
        "the robot walked over the case and lost it).",
    )
    exit_hold_s: float = Field(
        0.5,
        ge=0,
        description="Once over the target, leave only after NO usable sensor has seen the case "
        "for this long: entering needs both (centred), but while grasping, leg closing shifts "
        "the body and one sensor may slide off the case edge.",
    )
    dead_after_s: float = Field(
        1.0, gt=0, description="No valid echo this long = dead (~8 cycles at 8 Hz, HW)."
    )
    stuck_readings: int = Field(
        12, ge=2, description="Identical readings while moving = stuck (~1.5 s at 8 Hz)."
    )
    stuck_tolerance_m: float = Field(
        1e-4, ge=0, description="'Identical' = within this (noise is a few mm, HW)."
    )
    max_step_m: float = Field(
        0.15, gt=0, description="Largest legit step between readings: case edge 98 mm + margin."
    )
    max_vertical_speed_mps: float = Field(
        1.0, gt=0, description="Plus this speed x dt (drops after slack, swing) (est.)."
    )
    implausible_window: int = Field(
        8, ge=1, description="Recent readings judged for the implausible health flag."
    )
    implausible_fraction: float = Field(
        0.5, gt=0, le=1, description="Fraction of implausible recent readings = unhealthy."
    )


class RangeSensorMonitor:
    """One sensor: plausibility, health, baseline, votes."""

    def __init__(self, name: str, params: UltrasonicParams) -> None:
        self.name = name
        self.p = params
        self.frozen = False  # posture changing: keep the baseline as it is
        self.reset_health()
        self.reset_baseline()

    # -- lifecycle ---------------------------------------------------------------------------
    def reset_health(self) -> None:
        self._t_first: float | None = None
        self._t_last_reading: float | None = None
        self._t_last_valid: float | None = None
        self._last_accepted: tuple[float, float] | None = None
        self._pending_jump: float | None = None
        self._last_value: float | None = None
        self._same_moving = 0
        self._plaus: deque[bool] = deque(maxlen=self.p.implausible_window)
        self.n_readings = 0
        self.n_no_echo = 0
        self.n_implausible = 0

    def reset_baseline(self) -> None:
        self.baseline_m: float | None = None
        self._learning = False
        self._learn: deque[float] = deque(maxlen=self.p.baseline_samples)
        # Readings past the ground level this long = the ground dropped away: learn it anew.
        self._beyond_baseline = Dwell(self.p.relearn_after_s)
        self._t_last_use: float | None = None
        self._votes: deque[tuple[float, bool]] = deque(
            maxlen=max(self.p.vote_n, self.p.single_vote_n)
        )
        self.on = False
        self.t_on_since: float | None = None
        self.run_start_t: float | None = None

    def start_baseline(self) -> None:
        self.reset_baseline()
        self._learning = True

    # -- input -------------------------------------------------------------------------------
    def note_time(self, t: float) -> None:
        """Start the health clock even if this sensor never produces a reading."""
        if self._t_first is None:
            self._t_first = t

    def update(self, r: RangeReading, moving: bool) -> None:
        t, d = r.t, r.distance_m
        if self._t_first is None:
            self._t_first = t
        self._t_last_reading = t
        self.n_readings += 1
        if d is None:
            self.n_no_echo += 1
            return
        self._t_last_valid = t
        # Stuck: a driver returning a cached value. Only counted while moving, because a
        # quantised sensor over a still floor may legitimately repeat itself.
        if self._last_value is not None and abs(d - self._last_value) <= self.p.stuck_tolerance_m:
            if moving:
                self._same_moving += 1
        else:
            self._same_moving = 0
        self._last_value = d
        ok = self._plausible(t, d)
        self._plaus.append(ok)
        if not ok:
            self.n_implausible += 1
            return
        self._last_accepted = (t, d)
        self._use(t, d)

    def _plausible(self, t: float, d: float) -> bool:
        if not (self.p.min_range_m <= d <= self.p.max_range_m):
            return False
        if self._last_accepted is None:
            return True
        t0, d0 = self._last_accepted
        bound = self.p.max_step_m + self.p.max_vertical_speed_mps * max(t - t0, 0.0)
        if abs(d - d0) <= bound:
            self._pending_jump = None
            return True
        # Two consecutive readings agreeing on the new level: a real step, accept it.
        if self._pending_jump is not None and abs(d - self._pending_jump) <= self.p.max_step_m:
            self._pending_jump = None
            return True
        self._pending_jump = d
        return False

    def _use(self, t: float, d: float) -> None:
        p = self.p
        if self._learning:
            # Sliding median until it falls in the sanity band (a swing or a leg in the beam
            # during the first readings must not become the ground level).
            self._learn.append(d)
            if len(self._learn) == p.baseline_samples:
                med = sorted(self._learn)[p.baseline_samples // 2]
                if p.baseline_min_m <= med <= p.baseline_max_m:
                    self.baseline_m = med
                    self._learning = False
                    self._t_last_use = t
            return
        if self.baseline_m is None:
            return
        short = d < self.baseline_m - p.target_margin_m
        self._votes.append((t, short))
        # Start of the current sighting (for the front-only advance rule).
        if short and self.run_start_t is None:
            self.run_start_t = t
        elif not short and not any(v for _, v in list(self._votes)[-p.vote_n :]):
            self.run_start_t = None
        if self.frozen:
            self._beyond_baseline.reset()
        elif abs(d - self.baseline_m) <= p.target_margin_m:
            # Ground reading: track slow posture and terrain changes.
            prev = self._t_last_use if self._t_last_use is not None else t
            alpha = min(1.0, max(t - prev, 0.0) / p.baseline_tau_s)
            self.baseline_m += alpha * (d - self.baseline_m)
            self._beyond_baseline.reset()
        elif d > self.baseline_m + p.target_margin_m:
            # relearn_after_s > 0, so the reading that starts the spell never completes it.
            if self._beyond_baseline.update(t, True):
                self.start_baseline()
                self._learn.append(d)
                return
        else:
            self._beyond_baseline.reset()
        self._t_last_use = t

    # -- output ------------------------------------------------------------------------------
    @property
    def last_m(self) -> float | None:
        """The newest valid range (m), None before any."""
        return self._last_value

    def health(self, t: float) -> RangeHealth:
        p = self.p
        if self._t_first is None:
            return RangeHealth.UNKNOWN
        ref = self._t_last_valid if self._t_last_valid is not None else self._t_first
        if t - ref > p.dead_after_s:
            return RangeHealth.DEAD
        if self._same_moving + 1 >= p.stuck_readings:
            return RangeHealth.STUCK
        if len(self._plaus) >= min(4, p.implausible_window):
            bad = sum(1 for ok in self._plaus if not ok) / len(self._plaus)
            if bad >= p.implausible_fraction:
                return RangeHealth.IMPLAUSIBLE
        return RangeHealth.OK

    def recent_votes(self, t: float, n: int) -> list[bool]:
        fresh = [s for (tv, s) in self._votes if t - tv <= self.p.vote_window_s]
        return fresh[-n:]

    def opinion(self, t: float, n: int, m_on: int, m_off: int) -> bool | None:
        """Latched per-sensor decision, or None when this sensor cannot vote."""
        if self.health(t) != RangeHealth.OK or self.baseline_m is None:
            return None
        votes = self.recent_votes(t, n)
        if len(votes) < min(n, m_on):
            return None
        k = sum(votes)
        if not self.on and k >= m_on:
            self.on = True
            self.t_on_since = self._votes[-1][0]
        elif self.on and k <= m_off:
            self.on = False
            self.t_on_since = None
        return self.on

    def status(self, t: float) -> dict:
        return {
            "health": str(self.health(t)),
            "baseline_m": self.baseline_m,
            "last_m": self._last_value,
            "sees_target": self.on,
            "readings": self.n_readings,
            "no_echo": self.n_no_echo,
            "implausible": self.n_implausible,
        }


class OverTargetDetector:
    """Both sensors combined into `over_target`, with the single-sensor fallback."""

    def __init__(self, params: UltrasonicParams | None = None) -> None:
        self.p = params or UltrasonicParams()
        self.sensors = {name: RangeSensorMonitor(name, self.p) for name in SENSORS}
        self.over_target = False
        self.rule = "none"
        self._none_sees_target = Dwell(self.p.exit_hold_s)  # over it: then left it
        self._travel: deque[tuple[float, float]] = deque(maxlen=200)  # 4 s at 50 Hz
        self.held = False
        self._t_front_seen: float | None = None

    def set_hold(self, held: bool) -> None:
        """Grasp stroke under way: keep over_target and stop tracking the baseline.

        Opening and closing the legs raises the body by 1-3 cm (the feet push down as they
        swing in), so readings over the case drift towards the ground baseline, and the
        baseline itself would learn the case top as ground (seen in simulation: the grasp was
        abandoned half-closed). While the legs move, the grasp check is the better sensor.
        """
        self.held = bool(held)
        for s in self.sensors.values():
            s.frozen = self.held

    def on_range(self, r: RangeReading, moving: bool = False) -> None:
        if r.sensor in self.sensors:
            self.sensors[r.sensor].update(r, moving)

    def start_baseline(self) -> None:
        """Call at touchdown: learn the ground level under each sensor from now on."""
        for s in self.sensors.values():
            s.start_baseline()
        self.over_target = False
        self._none_sees_target.reset()
        self._t_front_seen = None

    def reset(self) -> None:
        """Call at lift-off: the baselines mean nothing in the air."""
        for s in self.sensors.values():
            s.reset_baseline()
        self.over_target = False
        self._none_sees_target.reset()
        self._t_front_seen = None

    def healthy(self, t: float) -> list[str]:
        return [n for n, s in self.sensors.items() if s.health(t) == RangeHealth.OK]

    def update(self, t: float, travel_m: float | None = None) -> bool:
        """Re-evaluate at time t (call every tick); returns over_target.

        travel_m: cumulative forward odometry (m), used by the front-only rule; without it
        that rule falls back to the dwell time alone.
        """
        p = self.p
        for s in self.sensors.values():
            s.note_time(t)
        if travel_m is not None:
            self._travel.append((t, travel_m))
        usable = [n for n in self.healthy(t) if self.sensors[n].baseline_m is not None]
        if self.held and self.over_target:
            self._none_sees_target.reset()
            return True
        if len(usable) == 2:
            self.rule = "both"
            ops = [self.sensors[n].opinion(t, p.vote_n, p.vote_on, p.vote_off) for n in usable]
            all_on = all(o is True for o in ops)
            front, rear = self.sensors["front"], self.sensors["rear"]
            if front.on:
                self._t_front_seen = t
            handed_off = (
                rear.on and self._t_front_seen is not None and t - self._t_front_seen <= p.handoff_s
            )
            all_on = all_on or handed_off
            any_off = not any(o is True for o in ops)  # exit only when none sees the case
        elif len(usable) == 1:
            name = usable[0]
            self.rule = f"single:{name}"
            s = self.sensors[name]
            o = s.opinion(t, p.single_vote_n, p.single_vote_on, p.vote_off)
            strict = sum(s.recent_votes(t, p.single_vote_n)) >= p.single_vote_on
            start = self._travel_at(s.run_start_t)
            advanced = (
                name != "front"
                or travel_m is None
                or start is None
                or travel_m - start >= p.single_front_advance_m
            )
            all_on = (
                o is True
                and strict
                and advanced
                and s.t_on_since is not None
                and t - s.t_on_since >= p.single_dwell_s
            )
            any_off = o is not True
        else:
            self.rule = "none"
            self.over_target = False
            self._none_sees_target.reset()
            return False
        if not self.over_target:
            if all_on:
                self.over_target = True
                self._none_sees_target.reset()
        elif self._none_sees_target.update(t, any_off):
            self.over_target = False
            self._none_sees_target.reset()
        return self.over_target

    def _travel_at(self, t: float | None) -> float | None:
        """Odometry travel at time t (the first update at or after it)."""
        if t is None:
            return None
        for tt, travel in self._travel:
            if tt >= t:
                return travel
        return self._travel[-1][1] if self._travel else None

    def status(self, t: float) -> dict:
        return {
            "over_target": self.over_target,
            "rule": self.rule,
            **{n: s.status(t) for n, s in self.sensors.items()},
        }
