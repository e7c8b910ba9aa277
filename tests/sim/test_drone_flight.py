"""The simulated autopilot's set-point (SimDroneFlight): speed and acceleration limited."""

from __future__ import annotations

import numpy as np
import pytest

from spibot.sim.drone import SimDroneFlight
from spibot.sim.params import WorldParams

DT = 0.02


def _fly(goal_xy: tuple[float, float], seconds: float) -> np.ndarray:
    flight = SimDroneFlight(WorldParams(), 0.0, 0.0, 2.5, lambda: np.zeros(3), 0.0)
    flight.goto(goal_xy[0], goal_xy[1], 2.5)
    track = []
    for _ in range(round(seconds / DT)):
        flight.advance(DT)
        track.append(flight.setpoint[:2].copy())
    return np.array(track)


def test_a_goto_starts_and_stops_gently_and_ends_on_the_goal():
    p = WorldParams()
    track = _fly((1.0, 0.5), 10.0)
    speed = np.linalg.norm(np.diff(track, axis=0), axis=1) / DT
    accel = np.abs(np.diff(speed)) / DT
    # Before, the set-point jumped to the transit speed in one tick (25 m/s^2): the stowed
    # robot swung into the cradle and stuck there.
    assert accel.max() <= p.drone_horizontal_accel_mps2 + 1e-6
    assert speed.max() <= p.drone_transit_speed_mps + 1e-9
    assert speed.max() == pytest.approx(p.drone_transit_speed_mps)
    np.testing.assert_allclose(track[-1], [1.0, 0.5], atol=1e-3)
    overshoot = track @ np.array([1.0, 0.5]) / np.hypot(1.0, 0.5) - np.hypot(1.0, 0.5)
    assert overshoot.max() < 0.01
