"""Is the case still under the body? The two downward HC-SR04s while the robot is reeled up.

Held, the case's lid is 3-7 cm under the sensors, or inside the 2 cm blind zone (no echo);
in an off-centre grip it is under one of them only (seen in simulation: the rear read 4.5 -> 7
cm as the case crept in the legs on the way up). Gone, both see the surface 1-3 m below. Only
far echoes from both sensors say "gone": no echo could be the lid in the blind zone. The drone's tether load cannot tell
in the last few centimetres of line: there the wire also squeezes the robot against the
stowage cradle, where both false claims of a 40-mission probe lost the case
(benchmarks/docking_probe.py). So the robot watches and tells the drone (RetryRequest
target_dropped) before the drone claims the retrieval.

Pure: range readings in, a verdict out. It never opens the legs: a false verdict costs a new
landing with the case still held, not a dropped case.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from pydantic import Field

from spibot.config import ParamsModel
from spibot.devices import RangeReading


class CaseWatchParams(ParamsModel):
    """When the ultrasonics say the held case is gone (est.; HC-SR04 facts, simulation)."""

    far_m: float = Field(
        0.5,
        gt=0,
        description="An echo farther than this: nothing held under that sensor (the lid is "
        "3-7 cm away, the surface under a lifted robot beyond 0.5 m once the drone verifies). "
        "No echo is not evidence: the lid inside the 2 cm blind zone gives none either.",
    )
    lost_s: float = Field(
        0.6,
        gt=0,
        description="Both sensors far this long = the case is gone (~5 readings each at 8 Hz: "
        "one stray echo is not a loss; shorter leaves the drone's stow_confirm_s more room).",
    )
    min_readings: int = Field(
        4,
        ge=1,
        description="... with at least this many far echoes from each (a dead sensor, or one "
        "that hears nothing, never says 'gone').",
    )


@dataclass
class _SensorSeen:
    t_not_far: float  # last reading that was not a far echo (or the start)
    far_since: int = 0  # far echoes since then


@dataclass
class CaseWatch:
    """Feed `on_range` while the case should be held; `lost(t)` once it is gone."""

    p: CaseWatchParams = field(default_factory=CaseWatchParams)
    _t_start: float | None = None
    _seen: dict[str, _SensorSeen] = field(default_factory=dict)

    def start(self, t: float) -> None:
        """The grasp was confirmed at t: watch from now."""
        self._t_start = t
        self._seen = {sensor: _SensorSeen(t) for sensor in ("front", "rear")}

    def stop(self) -> None:
        self._t_start = None

    def on_range(self, reading: RangeReading) -> None:
        seen = self._seen.get(reading.sensor) if self._t_start is not None else None
        if seen is None:
            return
        if reading.distance_m is not None and reading.distance_m > self.p.far_m:
            seen.far_since += 1
        else:
            seen.t_not_far, seen.far_since = reading.t, 0

    def lost(self, t: float) -> bool:
        if self._t_start is None:
            return False
        return all(
            t - seen.t_not_far >= self.p.lost_s and seen.far_since >= self.p.min_readings
            for seen in self._seen.values()
        )
