"""StationHold: settled over a point within what the wind lets the drone hold."""

from __future__ import annotations

import math

import numpy as np
import pytest

from spibot.drone.station_hold import StationHold


def _feed(hold: StationHold, distances, dt: float = 0.05) -> float | None:
    for k, d in enumerate(distances):
        if hold.update(k * dt, d):
            return k * dt
    return None


def test_calm_hover_settles_after_the_dwell():
    hold = StationHold(0.2, 0.6, 1.5, 3.0)
    assert _feed(hold, [0.05] * 100) == pytest.approx(3.0)


def test_transit_does_not_count_and_does_not_widen_the_tolerance():
    hold = StationHold(0.2, 0.6, 1.5, 3.0)
    transit = list(np.linspace(2.0, 0.21, 60))  # flying in from 2 m away
    assert _feed(hold, transit) is None
    assert hold.tolerance_m == 0.2


def test_gusty_hover_widens_the_tolerance_up_to_the_cap():
    # A slow 0.15-0.45 m wander (RMS ~0.32 m) that a fixed 0.2 m circle never keeps for 3 s.
    t = np.arange(600) * 0.05
    dist = 0.3 + 0.15 * np.sin(2 * math.pi * t / 7.0)
    dist[0] = 0.1  # the autopilot reached the point once
    fixed = StationHold(0.2, 0.2, 1.5, 3.0)
    adaptive = StationHold(0.2, 0.6, 1.5, 3.0)
    assert _feed(fixed, dist) is None
    assert _feed(adaptive, dist) is not None
    assert 0.2 < adaptive.tolerance_m <= 0.6


def test_a_drone_stuck_far_away_never_settles():
    hold = StationHold(0.2, 0.6, 1.5, 3.0)
    assert _feed(hold, [0.1] + [1.0] * 400) is None
    assert hold.tolerance_m == 0.6


def test_reset_forgets_the_previous_hold():
    hold = StationHold(0.2, 0.6, 1.5, 3.0)
    _feed(hold, [0.1] + [0.5] * 100)
    hold.reset()
    assert hold.tolerance_m == 0.2


def test_bad_tolerances_are_refused():
    with pytest.raises(ValueError):
        StationHold(0.5, 0.2, 1.5, 3.0)
