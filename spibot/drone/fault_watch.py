"""The drone's own fault detection: winch, wire, perception, station keeping, radio.

Fed every tick by the mission manager with what it already has (the winch reading and the
speed it commanded, the filtered load and the robot's hanging weight, the newest detection,
its position and goto target, the link watch); each new (device, kind) is returned once and
kept in `detected` (report.json `faults_detected`). Pure: no devices, no clock.

- winch `stalled`: line commanded to move but neither speed nor length change;
- wire `snapped`: the load falls from the robot's weight to nothing within a moment while
  the line is not paying out (a landing unloads it over the descent, not at once);
- wire `overload`: the load is near the winch's stall tension (hard overload);
- perception `no_detections` / `late`: no target pose while the robot walks to it, or poses
  older than a healthy pipeline delivers;
- drone_position `off_station`: settled over a point, the autopilot reports itself far off it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from pydantic import Field

from spibot.config import ParamsModel
from spibot.core.dwell import Dwell
from spibot.core.fault_report import FaultReport


class DroneFaultParams(ParamsModel):
    """Thresholds of the drone's fault detection (est.; measured in simulation)."""

    stall_min_cmd_mps: float = Field(0.02, gt=0, description="Commanded speed that must move.")
    stall_max_speed_mps: float = Field(0.004, gt=0, description="Measured speed = not moving.")
    stall_s: float = Field(1.0, gt=0, description="... for this long = winch stalled.")
    snap_from_fraction: float = Field(
        0.7, gt=0, description="Load at least this x hanging weight shortly before a snap."
    )
    snap_to_fraction: float = Field(0.15, ge=0, description="... and at most this x after.")
    snap_window_s: float = Field(
        0.4, gt=0, description="The fall must happen within this (a landing takes seconds)."
    )
    snap_confirm_s: float = Field(
        1.0,
        gt=0,
        description="... and the load stay that low this long (a deck heaving up under the "
        "robot unloads the wire for a moment; a broken wire for good).",
    )
    hard_overload_fraction: float = Field(
        0.75,
        gt=0,
        le=1,
        description="Load above this x the winch's stall tension = hard overload: stop now "
        "(the 1.5 s overload dwell is for snatch loads near the design load).",
    )
    hard_overload_s: float = Field(0.2, gt=0, description="... confirmed over this long.")
    no_detection_s: float = Field(
        10.0,
        gt=0,
        description="No pose this long while the robot walks = perception lost. Healthy "
        "missions had gaps of 5+ s (grass 11, bt: reported at 3 s and at 5 s); the robot's own "
        "lost_s (5 s) asks for a new landing before this.",
    )
    late_detection_s: float = Field(
        0.7, gt=0, description="Pose older than this on arrival (healthy: <= 0.45 s) = late."
    )
    off_station_m: float = Field(
        1.0, gt=0, description="Reported position this far from the goto target = off station."
    )
    off_station_s: float = Field(1.0, gt=0, description="... for this long.")


@dataclass
class DroneFaultWatch:
    """The checks of the module docstring; `note` records a fault found elsewhere."""

    p: DroneFaultParams = field(default_factory=DroneFaultParams)
    detected: list[FaultReport] = field(default_factory=list)
    _seen: set[tuple[str, str]] = field(default_factory=set)
    _loads: list[tuple[float, float]] = field(default_factory=list)
    _t_detection: float | None = None
    _new: list[FaultReport] = field(default_factory=list)

    def __post_init__(self) -> None:
        self._stalled = Dwell(self.p.stall_s)
        self._hard = Dwell(self.p.hard_overload_s)
        self._off = Dwell(self.p.off_station_s)
        self._last_paid: float | None = None
        self._t_drop: float | None = None  # when the load fell from the robot's weight

    def note(self, t: float, device: str, kind: str) -> bool:
        """Record a fault; True if it is new (then it is also in `drain()`)."""
        if (device, kind) in self._seen:
            return False
        self._seen.add((device, kind))
        report = FaultReport(t, device, kind)
        self.detected.append(report)
        self._new.append(report)
        return True

    def drain(self) -> list[FaultReport]:
        """Faults found since the last call (to send as STATUSTEXT)."""
        new, self._new = self._new, []
        return new

    def winch(self, t: float, commanded_mps: float, speed_mps: float, paid_m: float) -> bool:
        """One winch reading; True while the winch is stalled."""
        moved = self._last_paid is None or abs(paid_m - self._last_paid) > 1e-4
        self._last_paid = paid_m
        stuck = (
            abs(commanded_mps) >= self.p.stall_min_cmd_mps
            and abs(speed_mps) <= self.p.stall_max_speed_mps
            and not moved
        )
        if self._stalled.update(t, stuck):
            self.note(t, "winch", "stalled")
            return True
        return False

    def wire(
        self, t: float, load_n: float, hanging_n: float | None, stall_n: float, paying_out: bool
    ) -> str | None:
        """The filtered load this tick: 'snapped', 'overload' or None."""
        if self._hard.update(t, load_n > self.p.hard_overload_fraction * stall_n):
            self.note(t, "wire", "overload")
            return "overload"
        self._loads.append((t, load_n))
        while self._loads and self._loads[0][0] < t - self.p.snap_window_s:
            self._loads.pop(0)
        if hanging_n is None or hanging_n <= 0 or paying_out:
            self._t_drop = None
            return None
        low = load_n <= self.p.snap_to_fraction * hanging_n
        if not low:
            self._t_drop = None
        elif self._t_drop is None:
            was_loaded = any(v >= self.p.snap_from_fraction * hanging_n for _, v in self._loads)
            self._t_drop = t if was_loaded else None
        if self._t_drop is not None and t - self._t_drop >= self.p.snap_confirm_s:
            self.note(t, "wire", "snapped")
            return "snapped"
        return None

    def detection(self, t: float, t_capture: float | None, walking: bool) -> None:
        """Each tick in the ground phase: the newest pose's capture time (None: no new one)."""
        if t_capture is not None:
            self._t_detection = t
            if t - t_capture > self.p.late_detection_s:
                self.note(t, "perception", "late")
            return
        if self._t_detection is None:
            self._t_detection = t
        if walking and t - self._t_detection > self.p.no_detection_s:
            self.note(t, "perception", "no_detections")

    def reset_detection(self) -> None:
        """A new ground phase: the silence counts from now."""
        self._t_detection = None

    def station(self, t: float, position: tuple[float, float], goal: tuple[float, float]) -> None:
        """Settled over a point: where the autopilot says it is vs where it was sent."""
        error = math.hypot(position[0] - goal[0], position[1] - goal[1])
        if self._off.update(t, error > self.p.off_station_m):
            self.note(t, "drone_position", "off_station")
