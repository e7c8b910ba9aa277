"""Faults of the drone's perception, as a wrapper around any `TargetDetector`.

- `dead`: no detections while active (a lens fogged, the tags washed out by glare, the
  detector process hung): the inner detector is still read, its output dropped;
- `bias`: every detection is off by `severity` m along the robot's y (a camera bumped in
  its mount, a wrong extrinsic calibration): consistent, so no filter can see it alone;
- `delayed`: every detection is delivered `severity` s after the inner detector produced it,
  with its true capture time (a pipeline falling behind: late frames).
Pure: time comes from the clock the caller passes; nothing is random.
"""

from __future__ import annotations

import dataclasses
from collections import deque
from collections.abc import Callable

from spibot.devices import TargetDetector, TargetObservation
from spibot.world.fault_plan import ArmedFault


class FaultyDetector:
    """A TargetDetector whose output the perception faults change (`read()` as the inner)."""

    def __init__(
        self, inner: TargetDetector, faults: list[ArmedFault], clock: Callable[[], float]
    ) -> None:
        self.inner = inner
        self.faults = [f for f in faults if f.event.device == "perception"]
        self.clock = clock
        self._late: deque[tuple[float, TargetObservation]] = deque()
        self.dropped = 0

    def _active(self, kind: str, t: float) -> ArmedFault | None:
        for fault in self.faults:
            if fault.event.kind == kind and fault.active(t):
                return fault
        return None

    def read(self) -> TargetObservation | None:
        t = self.clock()
        obs = self.inner.read()
        if obs is not None and self._active("dead", t) is not None:
            self.dropped += 1
            obs = None
        bias = self._active("bias", t)
        if obs is not None and bias is not None:
            obs = dataclasses.replace(obs, y_m=obs.y_m + bias.event.level)
        late = self._active("delayed", t)
        if late is None and not self._late:
            return obs
        if obs is not None:
            delay = late.event.level if late is not None else 0.0
            self._late.append((t + delay, obs))
        if self._late and self._late[0][0] <= t:
            # The newest of the due ones: a read returns the newest since the previous call.
            due = None
            while self._late and self._late[0][0] <= t:
                due = self._late.popleft()[1]
            return due
        return None

    def __getattr__(self, name: str) -> object:
        # counts, needed, ... of the inner detector (the report's perception block)
        return getattr(self.inner, name)
