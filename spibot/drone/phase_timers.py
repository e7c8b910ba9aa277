"""The mission manager's timers that belong to one phase: restarted on every phase change.

Each is a `Dwell` named for what it waits for; a phase only uses its own, so restarting them
all on every change is the same as each phase starting its timers afresh.
"""

from __future__ import annotations

from spibot.core.dwell import Dwell
from spibot.drone.params import DroneMissionParams


class PhaseTimers:
    """Restart with `restart(t)` on entering a phase; read `time_in_phase(t)`."""

    def __init__(self, p: DroneMissionParams) -> None:
        self._in_phase = Dwell(0.0)  # a stopwatch: its condition is "still in this phase"
        # LOWER: the wire slack this long = the robot stands on the ground.
        self.slack_for_touchdown = Dwell(p.touchdown_dwell_s)
        # GROUND: the wire taut this long = pay out until it is slack again.
        self.taut_on_ground = Dwell(p.touchdown_dwell_s)
        # STOW: the load back at robot-alone this long = the case dropped.
        self.robot_alone_while_stowing = Dwell(p.drop_dwell_s)
        # STOW: at the stop this long without a drop reported = stowed with the case.
        self.at_stop = Dwell(p.stow_confirm_s)
        # RETRACT: at the retract length, the robot hangs alone / with the case this long.
        self.robot_alone_after_retract = Dwell(p.touchdown_dwell_s)
        self.target_aboard_after_retract = Dwell(p.touchdown_dwell_s)
        # RETRACT: since the retract length was first reached (a 'hanging' load is due).
        self.at_retract_length = Dwell(p.retract_check_s)

    def restart(self, t: float) -> None:
        for timer in (
            self._in_phase,
            self.slack_for_touchdown,
            self.taut_on_ground,
            self.robot_alone_while_stowing,
            self.at_stop,
            self.robot_alone_after_retract,
            self.target_aboard_after_retract,
            self.at_retract_length,
        ):
            timer.reset()
        self._in_phase.update(t, True)

    def time_in_phase(self, t: float) -> float:
        return self._in_phase.held_for(t)
