"""Has the drone settled over a point? A tolerance that widens to what the wind allows.

In gusts a heavy multirotor cannot hold a fixed 0.2 m circle: its position loop leaves a
gust-driven error of 0.2-0.4 m (median) in 6-10 m/s wind with 25-40 % turbulence (the station-
keeping model of spibot.world.wind), slow enough that waiting does not help. A mission that
insists on 0.2 m never starts (the `hard` suite's `flight_timeout`). What the drop needs is
"the autopilot got there and is now holding as well as it can": once the drone has been within
the nominal tolerance, it counts as settled when it stays within
max(nominal, factor x RMS distance since then) for the dwell time, capped so that the robot is
never dropped far from the planned point (the robot walks the rest; the drone sends the target's
pose relative to it).
"""

from __future__ import annotations

import math

from spibot.core.dwell import Dwell


class StationHold:
    """Feed the drone's distance from the goal every tick; True once settled over it."""

    def __init__(self, nominal_m: float, max_m: float, rms_factor: float, dwell_s: float) -> None:
        if not 0.0 < nominal_m <= max_m:
            raise ValueError("StationHold needs 0 < nominal_m <= max_m")
        self.nominal_m = nominal_m
        self.max_m = max_m
        self.rms_factor = rms_factor
        self._dwell = Dwell(dwell_s)
        self.reset()

    def reset(self) -> None:
        """A new goal: forget the previous hold."""
        self._reached = False
        self._sum_sq = 0.0
        self._n = 0
        self._dwell.reset()

    @property
    def tolerance_m(self) -> float:
        """The radius that counts as 'over the point' now."""
        if self._n == 0:
            return self.nominal_m
        rms = math.sqrt(self._sum_sq / self._n)
        return min(self.max_m, max(self.nominal_m, self.rms_factor * rms))

    def update(self, t: float, distance_m: float) -> bool:
        if not self._reached:
            # Still in transit (or not yet close once): the hold statistics start on arrival.
            self._reached = distance_m <= self.nominal_m
            if not self._reached:
                return False
        self._sum_sq += distance_m * distance_m
        self._n += 1
        return self._dwell.update(t, distance_m <= self.tolerance_m)
