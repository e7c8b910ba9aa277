"""Getting robot and case off the ground without jerking the case out of the robot's legs.

Three precautions, each learned in simulation: fly over the grasped case first (a wire at an
angle swings both off on lift-off), take up the last slack slowly (a stiff wire snatched taut
at lift speed gave ~80 N spikes), and climb only once the case hangs (a heaving deck pushing
the case into a taut wire looks like lift-off for a moment).
"""

from __future__ import annotations

import math

from spibot.core.dwell import Dwell
from spibot.devices import DroneFlight
from spibot.drone.load_monitor import LoadMonitor
from spibot.drone.params import DroneMissionParams


class LiftOff:
    """The flight and line-speed side of the LIFT phase; the manager drives it every tick."""

    def __init__(self, flight: DroneFlight, params: DroneMissionParams, load: LoadMonitor) -> None:
        self.p = params
        self._flight = flight
        self._load = load
        self._over_xy: tuple[float, float] | None = None  # fly here before reeling in
        self._climb_xy: tuple[float, float] | None = None  # climb here once the case hangs
        self._taut_paid_m: float | None = None  # paid-out length when the lift wire came taut
        self._flying_over = Dwell(params.lift_over_timeout_s)  # since the flight over began
        self._case_hanging = Dwell(params.climb_confirm_s)  # load reads robot + case since

    def fly_over(self, t: float, xy: tuple[float, float]) -> None:
        """The robot walked ~1 m from the drop point to the case: get over it before lifting."""
        self._over_xy = xy
        self._flying_over.reset()
        self._flying_over.update(t, True)
        self._flight.goto(*xy, self.p.hover_altitude_m)

    def over_the_grasp(self, t: float) -> bool:
        """True once over the grasped case (or after the flight's timeout: lift anyway)."""
        if self._over_xy is None:
            return True
        x, y, _ = self._flight.position()
        distance = math.hypot(x - self._over_xy[0], y - self._over_xy[1])
        near = distance <= self.p.lift_over_tolerance_m
        if near or self._flying_over.held_for(t) > self.p.lift_over_timeout_s:
            self._climb_xy = self._over_xy
            self._over_xy = None
            self._taut_paid_m = None
            self._case_hanging.reset()
            return True
        return False

    def reel_in_speed(self, paid_m: float, touchdown_m: float) -> float:
        """Reel in fast while the wire is surely slack, slowly where it will come taut.

        A stiff steel wire snatched taut at the lift speed jerks robot and case apart
        (seen in simulation: ~80 N spikes on lift-off, the case tipped out of the legs).
        """
        near_taut = paid_m < touchdown_m + self.p.takeup_zone_m
        if near_taut and not self._load.slack_taken_up():
            return self.p.takeup_speed_mps
        return self.p.lift_speed_mps

    def climb_once_case_hangs(self, t: float, paid_m: float) -> None:
        """Climb while reeling in, once the winch has taken up the slack.

        The winch alone (~0.1 m/s) is slower than a heaving deck (SS3: ~0.4 m/s peak), which
        lets the wire go slack and snatch the load; climbing before the wire is taut would
        snatch it at the climb rate instead.
        """
        if self._climb_xy is None or self._load.levels is None or self._load.filtered_n is None:
            return
        # Climb only once the case is off the ground too (robot + case weight on the wire,
        # steadily, and some line reeled since the wire came taut): climbing on a wire that
        # has just come taut, or on a load spike from a heaving deck, snatched the case out.
        if self._taut_paid_m is None and self._load.slack_taken_up():
            self._taut_paid_m = paid_m
        case_hanging = self._case_hanging.update(t, self._load.at_robot_and_target_weight())
        reeled = self._taut_paid_m is not None and (
            self._taut_paid_m - paid_m >= self.p.climb_after_reel_m
        )
        if case_hanging and reeled:
            self._flight.goto(*self._climb_xy, self.p.hover_altitude_m + self.p.lift_climb_m)
            self._climb_xy = None
