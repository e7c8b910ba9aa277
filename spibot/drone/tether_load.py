"""The drone's own estimate of the tether load, from the winch's current-derived reading.

WinchReading.load_n comes from the MX-64AR's Present Current (3.36 mA/unit), so it carries
current-sense noise, gear friction and spikes when the line jerks. A short median rejects the
spikes, then a first-order low-pass (time constant tau, computed from the readings' own
timestamps so an irregular rate is handled) removes the noise. The filtered load is classified
against the robot's hanging load, which is measured in flight (calibration), not assumed.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from spibot.core.load_state import LoadState


class TetherLoadFilter:
    """Median-of-N then first-order low-pass on the load readings."""

    def __init__(self, tau_s: float, median_window: int) -> None:
        self.tau_s = tau_s
        self._window: deque[float] = deque(maxlen=median_window)
        self._value: float | None = None
        self._t: float | None = None

    @property
    def value(self) -> float | None:
        """Filtered load (N), None before the first reading."""
        return self._value

    def update(self, t: float, load_n: float) -> float:
        self._window.append(load_n)
        median = sorted(self._window)[len(self._window) // 2]
        if self._value is None or self._t is None:
            self._value = median
        else:
            dt = max(0.0, t - self._t)
            alpha = 1.0 - math.exp(-dt / self.tau_s)
            self._value += alpha * (median - self._value)
        self._t = t
        return self._value


@dataclass(frozen=True)
class LoadLevels:
    """Thresholds derived from the calibrated hanging load."""

    hanging_n: float
    slack_below_n: float
    target_above_n: float

    @classmethod
    def from_hanging(
        cls, hanging_n: float, slack_fraction: float, target_weight_n: float, margin: float
    ) -> LoadLevels:
        return cls(
            hanging_n=hanging_n,
            slack_below_n=slack_fraction * hanging_n,
            target_above_n=hanging_n + margin * target_weight_n,
        )

    def classify(self, load_n: float) -> LoadState:
        if load_n < self.slack_below_n:
            return LoadState.SLACK
        if load_n > self.target_above_n:
            return LoadState.HANGING_WITH_TARGET
        return LoadState.HANGING
