"""PhaseTimers: a phase change restarts every phase timer and the phase stopwatch."""

from __future__ import annotations

from spibot.drone.params import DroneMissionParams
from spibot.drone.phase_timers import PhaseTimers


def test_restart_clears_the_timers_and_starts_the_phase_clock():
    p = DroneMissionParams()
    timers = PhaseTimers(p)
    timers.restart(10.0)
    assert timers.time_in_phase(12.5) == 2.5
    timers.slack_for_touchdown.update(11.0, True)
    assert timers.slack_for_touchdown.update(11.0 + p.touchdown_dwell_s, True)
    timers.restart(20.0)
    assert timers.slack_for_touchdown.since is None and timers.time_in_phase(20.0) == 0.0
