"""What the tether carries, as the drone judges it from the winch's load readings.

One place for the load side of the mission: the filtered load (spibot.drone.tether_load), the
robot's hanging weight measured in flight (calibration), the levels derived from it (slack,
robot alone, robot + target) and the two weighings the mission makes: the calibration while
reeling in just off the stop, and the verification after lifting the robot clear of the
ground. The mission manager decides what to do; this class answers its questions.
"""

from __future__ import annotations

import math
import statistics
from dataclasses import dataclass

from spibot.core.constants import GRAVITY_MPS2
from spibot.core.dwell import Dwell
from spibot.core.load_state import LoadState
from spibot.drone.params import DroneMissionParams
from spibot.drone.tether_load import LoadLevels, TetherLoadFilter


@dataclass(frozen=True)
class HangingWeight:
    """The calibration's result: the robot's weight on the wire and whether it is believable."""

    load_n: float
    mass_kg: float
    plausible: bool


@dataclass(frozen=True)
class LiftVerdict:
    """The verification's result: the median load lifted clear, and whether the case is on it."""

    load_n: float
    with_target: bool


class LoadMonitor:
    """Feed it every winch reading; ask it what the wire carries."""

    def __init__(self, params: DroneMissionParams) -> None:
        self.p = params
        self._filter = TetherLoadFilter(params.load_filter_tau_s, params.load_median_window)
        self._levels: LoadLevels | None = None
        self._samples: list[float] = []  # filtered loads of the weighing under way
        self._lifted_window = Dwell(params.verify_window_s)
        self.verified_load_n: float | None = None

    # --- the filtered load and its classification -------------------------------------------

    def add_reading(self, t: float, load_n: float) -> None:
        self._filter.update(t, load_n)

    @property
    def filtered_n(self) -> float | None:
        """Filtered load (N), None before the first reading."""
        return self._filter.value

    @property
    def levels(self) -> LoadLevels | None:
        """The load levels, None until the calibration succeeded."""
        return self._levels

    @property
    def hanging_n(self) -> float | None:
        """The robot's calibrated hanging load (N), None until calibrated."""
        return self._levels.hanging_n if self._levels else None

    @property
    def state(self) -> LoadState | None:
        """Slack / robot alone / robot + target; None before calibration or any reading."""
        if self._levels is None or self._filter.value is None:
            return None
        return self._levels.classify(self._filter.value)

    @property
    def slack_detection_lag_s(self) -> float:
        """The filtered load crosses the slack level tau * ln(1 / fraction) after the real
        drop to ~0: ground contact began that much earlier."""
        return self.p.load_filter_tau_s * math.log(1.0 / self.p.slack_fraction)

    def exceeds_design_load(self) -> bool:
        load = self._filter.value
        return load is not None and load > self.p.design_load_n

    def slack_taken_up(self) -> bool:
        """The wire carries a good part of the robot's weight (climb_taut_fraction of it)."""
        assert self._levels is not None
        load = self._filter.value
        return load is not None and load >= self.p.climb_taut_fraction * self._levels.hanging_n

    def at_robot_and_target_weight(self) -> bool:
        """The load reads at least the robot + case level (the case is off the ground)."""
        assert self._levels is not None and self._filter.value is not None
        return self._filter.value >= self._levels.target_above_n

    # --- weighings --------------------------------------------------------------------------

    def restart_weighing(self) -> None:
        """Forget the samples of the previous weighing."""
        self._samples = []

    @property
    def weighing_started(self) -> bool:
        return bool(self._samples)

    def _sample(self) -> None:
        if self._filter.value is not None:
            self._samples.append(self._filter.value)

    def weigh_hanging(self, elapsed_s: float) -> HangingWeight | None:
        """One tick of the calibration, `elapsed_s` after it began; the result once done.

        Samples after the settle time, for the window; the median is the hanging load. A
        plausible robot mass sets the load levels.
        """
        if elapsed_s >= self.p.calib_settle_s:
            self._sample()
        if elapsed_s < self.p.calib_settle_s + self.p.calib_window_s:
            return None
        hanging = statistics.median(self._samples) if self._samples else 0.0
        mass = hanging / GRAVITY_MPS2
        plausible = self.p.robot_mass_min_kg <= mass <= self.p.robot_mass_max_kg
        if plausible:
            self._levels = LoadLevels.from_hanging(
                hanging,
                self.p.slack_fraction,
                self.p.target_weight_n,
                self.p.target_margin_fraction,
            )
        return HangingWeight(load_n=hanging, mass_kg=mass, plausible=plausible)

    def weigh_lifted(self, t: float) -> bool:
        """One tick of the verification (robot lifted clear): True once its window is full.

        The window runs from the weighing's first tick, whatever the line does after.
        """
        if not self._samples:
            self._lifted_window.reset()
        window_full = self._lifted_window.update(t, True)
        self._sample()
        return window_full

    def judge_lift(self) -> LiftVerdict:
        """The verification's median against the robot + target level (kept if verified)."""
        assert self._levels is not None
        load = statistics.median(self._samples)
        with_target = load > self._levels.target_above_n
        if with_target:
            self.verified_load_n = load
        return LiftVerdict(load_n=load, with_target=with_target)
