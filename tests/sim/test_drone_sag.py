"""The drone's vertical give under wire tension (DroneSag): a spring with a trim integrator."""

from __future__ import annotations

import pytest

from spibot.sim.drone import DroneSag
from spibot.sim.params import WorldParams

DT = 0.002


def _run(sag: DroneSag, tension_n: float, seconds: float) -> list[float]:
    return [sag.step(tension_n, DT) for _ in range(round(seconds / DT))]


def test_a_new_load_pulls_the_drone_down_then_the_trim_takes_it():
    sag = DroneSag(WorldParams())
    _run(sag, 0.0, 1.0)
    path = _run(sag, 30.0, 20.0)  # robot + case come on the wire
    assert min(path) < -0.02  # it gives a few cm
    assert abs(path[-1]) < 0.005  # and the thrust trim carries the load in the end
    assert sag.trim_n == pytest.approx(30.0, rel=0.02)


def test_sag_is_bounded_by_the_altitude_guard():
    params = WorldParams(drone_max_sag_m=0.1)
    sag = DroneSag(params)
    path = _run(sag, 2000.0, 1.0)  # a stuck wire
    assert min(path) >= -0.1
