"""The robot's own fault detection: which device failed, how, when; reported once each.

Fed every tick by the runtime with what it already has: the estimator (IMU, ultrasonic and FSR
health), the servo positions it read (None: the bus did not answer; NaN: one servo did not),
the joints it commanded and the servos' supply voltage (VIN_READ). A fault is a (device, kind) pair, e.g. ("imu", "dead"),
("servo:lf", "not_following"); `update` returns the faults that are new this tick, each once,
and keeps them in `detected` (report.json `faults_detected`). Pure: no devices, no clock.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np
from pydantic import Field

from spibot.config import ParamsModel
from spibot.core.estimation.estimator import MissionStateEstimator
from spibot.core.estimation.tether_load import ForceHealth
from spibot.core.estimation.ultrasonic import RangeHealth
from spibot.core.fault_report import FaultReport
from spibot.core.leg_geometry import LEG_NAMES


class FaultWatchParams(ParamsModel):
    """Thresholds of the robot's fault detection (est.; measured in simulation)."""

    warmup_s: float = Field(1.0, ge=0, description="No verdicts before this (sensors start).")
    servo_check_period_s: float = Field(
        0.1,
        gt=0,
        description="POS_READ sweep for the watch at most this often (HW: one sweep ~70 ms).",
    )
    bus_silent_s: float = Field(
        0.5, gt=0, description="Every read unanswered this long = the servo bus is silent."
    )
    servo_silent_s: float = Field(
        0.5, gt=0, description="One servo unanswered this long (NaN) = that servo is dead."
    )
    tracking_error_rad: float = Field(
        0.35,
        gt=0,
        description="|measured - commanded| above this = a servo not following. Free and "
        "walking legs stay under 0.3 rad but for <= 0.25 s (gait transients, 2 missions).",
    )
    tracking_s: float = Field(
        1.0, gt=0, description="... for this long (4x the longest healthy transient)."
    )
    range_max_tilt_rad: float = Field(
        0.26,
        gt=0,
        description="Ultrasonic health is judged only below this tilt (15 deg): beyond, no echo "
        "is what a healthy HC-SR04 (15 deg beam) gives (uneven_landing's tipped robot).",
    )
    supply_sag_v: float = Field(
        9.0,
        gt=0,
        description="VIN below this under load = the pack sags: 3.0 V per cell of the 3S "
        "pack, the usual LiPo cut-off under load; there six servos squeezing at stall would "
        "pull the pack under the HX-35H's brown-out while the case is in the air (est.).",
    )
    supply_sag_readings: int = Field(
        3, ge=1, description="... in this many readings (one tick's dip is not a sag) ..."
    )
    supply_window_s: float = Field(1.0, gt=0, description="... within this long.")
    range_fault_s: float = Field(
        5.0,
        gt=0,
        description="An ultrasonic unhealthy this long (standing, the other one healthy) = "
        "faulty: a rear sensor over a hummock's edge gave no echo for seconds in a healthy "
        "uneven_landing mission (1 s reported two false faults in 6 fingerprint missions).",
    )


@dataclass
class RobotFaultWatch:
    """Call `update` every tick; `detected` lists every fault found, oldest first."""

    p: FaultWatchParams = field(default_factory=FaultWatchParams)
    detected: list[FaultReport] = field(default_factory=list)
    _seen: set[tuple[str, str]] = field(default_factory=set)
    _t_bus_ok: float | None = None  # last time the bus answered (or the first check)
    _t_joint_ok: np.ndarray | None = None  # per joint: last reply
    _t_tracking_ok: np.ndarray | None = None  # per joint: last time within the error band
    _t_read: float | None = None
    _t_range_bad: dict[str, float] = field(default_factory=dict)  # since when unhealthy
    _t_low_supply: deque[float] = field(default_factory=deque)  # ticks with VIN < supply_sag_v

    def wants_positions(self, t: float) -> bool:
        return self._t_read is None or t - self._t_read >= self.p.servo_check_period_s - 1e-9

    def _note(self, t: float, device: str, kind: str, new: list[FaultReport]) -> None:
        if (device, kind) in self._seen:
            return
        self._seen.add((device, kind))
        report = FaultReport(t, device, kind)
        self.detected.append(report)
        new.append(report)

    def update(
        self,
        t: float,
        estimator: MissionStateEstimator,
        positions: np.ndarray | None | bool,
        commanded: np.ndarray | None,
        tracking_expected: bool,
    ) -> list[FaultReport]:
        """New faults this tick. `positions`: the read (False: no read this tick);
        `tracking_expected`: the legs should follow their commands (not closed on a case)."""
        new: list[FaultReport] = []
        if t < self.p.warmup_s:
            return new
        self._sensors(t, estimator, tracking_expected, new)
        if positions is not False:
            self._t_read = t
            self._servos(t, positions, commanded, tracking_expected, new)  # type: ignore[arg-type]
        return new

    def _sensors(
        self, t: float, estimator: MissionStateEstimator, legs_open: bool, new: list
    ) -> None:
        imu = estimator.imu_health(t)
        if imu != "ok":
            self._note(t, "imu", imu, new)
        # Standing, with the other sensor seeing the ground: a hanging robot's "no echo" may be
        # out of range, and a body pressed on a hummock blinds both (uneven_landing).
        health_of = {name: s.health(t) for name, s in estimator.detector.sensors.items()}
        # Legs closed on the case: the case under a sensor is closer than it can range;
        # tilted, a sensor looks past the ground (a robot tipped on an uneven landing).
        level = estimator.tilt.tilt_rad < self.p.range_max_tilt_rad
        judge = estimator.ground_contact and legs_open and level
        for name, health in health_of.items():
            others_ok = any(h == RangeHealth.OK for other, h in health_of.items() if other != name)
            bad = health in (RangeHealth.DEAD, RangeHealth.STUCK, RangeHealth.IMPLAUSIBLE)
            if not (judge and others_ok and bad):
                self._t_range_bad.pop(name, None)
                continue
            since = self._t_range_bad.setdefault(name, t)
            if t - since >= self.p.range_fault_s:
                self._note(t, f"us_{name}", str(health), new)
        force = estimator.load.health(t)
        if force not in (ForceHealth.OK, ForceHealth.UNKNOWN):
            self._note(t, "force", str(force), new)

    def _servos(
        self,
        t: float,
        positions: np.ndarray | None,
        commanded: np.ndarray | None,
        tracking_expected: bool,
        new: list,
    ) -> None:
        if self._t_bus_ok is None:
            self._t_bus_ok = t
        if positions is None:
            if t - self._t_bus_ok >= self.p.bus_silent_s:
                self._note(t, "servo_bus", "silent", new)
            return
        self._t_bus_ok = t
        answered = np.isfinite(positions)
        if self._t_joint_ok is None or self._t_tracking_ok is None:
            self._t_joint_ok = np.full(len(positions), t)
            self._t_tracking_ok = np.full(len(positions), t)
        self._t_joint_ok[answered] = t
        for j in np.flatnonzero(t - self._t_joint_ok >= self.p.servo_silent_s):
            self._note(t, f"servo:{LEG_NAMES[j // 2]}", "no_reply", new)
        if commanded is None or not tracking_expected:
            self._t_tracking_ok[:] = t
            return
        error = np.abs(np.where(answered, positions, commanded) - commanded)
        self._t_tracking_ok[error <= self.p.tracking_error_rad] = t
        for j in np.flatnonzero(t - self._t_tracking_ok >= self.p.tracking_s):
            self._note(t, f"servo:{LEG_NAMES[j // 2]}", "not_following", new)

    def supply(self, t: float, volts: float | None) -> list[FaultReport]:
        """One tick's VIN (None: no servo answered): ("battery", "sag") once it sags."""
        new: list[FaultReport] = []
        low = self._t_low_supply
        if volts is not None and volts < self.p.supply_sag_v:
            low.append(t)
        while low and low[0] < t - self.p.supply_window_s:
            low.popleft()
        if len(low) >= self.p.supply_sag_readings and t >= self.p.warmup_s:
            self._note(t, "battery", "sag", new)
        return new

    @property
    def supply_sags(self) -> bool:
        """The pack was found sagging (latched: a pack does not recover under load)."""
        return ("battery", "sag") in self._seen

    def bus_silent(self, t: float) -> bool:
        """The servo bus has not answered for bus_silent_s (now, not ever)."""
        return self._t_bus_ok is not None and t - self._t_bus_ok >= self.p.bus_silent_s

    def has(self, device: str, kind: str | None = None) -> bool:
        """A fault of this device (and kind) was detected."""
        return any(r.device == device and kind in (None, r.kind) for r in self.detected)
