"""Is the case still under the body? The two downward HC-SR04s while the robot is reeled up.

Held, the case's lid is 3-7 cm under the sensors, or inside the 2 cm blind zone (no echo);
in an off-centre grip it is under one of them only (seen in simulation: the rear read 4.5 -> 7
cm as the case crept in the legs on the way up). Gone, both see the surface 1-3 m below. Only
far echoes from both sensors say "gone": no echo could be the lid in the blind zone. The drone's tether load cannot tell
in the last few centimetres of line: there the wire also squeezes the robot against the
stowage cradle, where both false claims of a 40-mission probe lost the case
(benchmarks/docking_probe.py). So the robot watches and tells the drone (RetryRequest
target_dropped) before the drone claims the retrieval.

A sensor may say "gone" only if it has seen the case at or after the grasp: a near echo (the
lid), or no echo several times running (the lid in its blind zone; a single missing echo is
the sensor's ordinary dropout, and counts neither way: after a drop, far echoes from the deck
3 m down alternate with none, SS4 seed 191029). One that read the ground beside the case then (an
off-centre grip with the lid under neither cone; pontoon seed 1000 read 0.15 m from both)
sees the ground fall away as the robot is lifted, which is no evidence of a loss.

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
    near_m: float = Field(
        0.1,
        gt=0,
        description="An echo nearer than this is the lid (3-7 cm under the sensors; the ground "
        "beside the case is 0.13-0.4 m away while the robot still stands).",
    )
    blind_readings: int = Field(
        3,
        ge=1,
        description="No echo this many times running = the lid in the blind zone (the case "
        "seen); the HC-SR04 misses single echoes now and then.",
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
    saw_case: bool = False  # the lid seen since the grasp (or just before it)


@dataclass
class CaseWatch:
    """Feed `on_range` while the case should be held; `lost(t)` once it is gone."""

    p: CaseWatchParams = field(default_factory=CaseWatchParams)
    _t_start: float | None = None
    _seen: dict[str, _SensorSeen] = field(default_factory=dict)
    _last_saw_case: dict[str, bool] = field(default_factory=dict)  # each sensor's last reading
    _silent_run: dict[str, int] = field(default_factory=dict)  # no-echo readings running

    def start(self, t: float) -> None:
        """The grasp was confirmed at t: watch from now."""
        self._t_start = t
        self._seen = {
            sensor: _SensorSeen(t, saw_case=self._last_saw_case.get(sensor, False))
            for sensor in ("front", "rear")
        }

    def stop(self) -> None:
        self._t_start = None

    def on_range(self, reading: RangeReading) -> None:
        d = reading.distance_m
        silent = self._silent_run.get(reading.sensor, 0) + 1 if d is None else 0
        self._silent_run[reading.sensor] = silent
        saw_case = silent >= self.p.blind_readings or (d is not None and d < self.p.near_m)
        self._last_saw_case[reading.sensor] = saw_case
        seen = self._seen.get(reading.sensor) if self._t_start is not None else None
        if seen is None:
            return
        seen.saw_case = seen.saw_case or saw_case
        if d is None and silent < self.p.blind_readings:
            return  # a dropout: neither near nor far (a falling case's far echoes come and go)
        if d is not None and d > self.p.far_m:
            seen.far_since += 1
        else:
            seen.t_not_far, seen.far_since = reading.t, 0

    def lost(self, t: float) -> bool:
        if self._t_start is None:
            return False
        watching = [seen for seen in self._seen.values() if seen.saw_case]
        return bool(watching) and all(
            t - seen.t_not_far >= self.p.lost_s and seen.far_since >= self.p.min_readings
            for seen in watching
        )
