"""LiftOff: over the case first, slow take-up near the touchdown length, climb once it hangs."""

from __future__ import annotations

from spibot.core.constants import GRAVITY_MPS2
from spibot.drone.lift_off import LiftOff
from spibot.drone.load_monitor import LoadMonitor
from spibot.drone.params import DroneMissionParams

DT = 0.05
ROBOT_N = 2.0 * GRAVITY_MPS2


class FakeFlight:
    def __init__(self) -> None:
        self.pos = (0.0, 0.0, 2.5)
        self.goals: list[tuple[float, float, float]] = []

    def goto(self, x_m: float, y_m: float, altitude_m: float) -> None:
        self.goals.append((x_m, y_m, altitude_m))

    def position(self) -> tuple[float, float, float]:
        return self.pos


def _setup() -> tuple[DroneMissionParams, FakeFlight, LoadMonitor, LiftOff]:
    p = DroneMissionParams()
    flight = FakeFlight()
    load = LoadMonitor(p)
    load.restart_weighing()
    t = 0.0
    while load.weigh_hanging(t) is None:
        load.add_reading(t, ROBOT_N)
        t = round(t + DT, 10)
    return p, flight, load, LiftOff(flight, p, load)


def test_waits_over_the_case_then_lifts_anyway_after_the_timeout():
    p, flight, _, lift = _setup()
    lift.fly_over(10.0, (1.0, 0.0))
    assert flight.goals[-1] == (1.0, 0.0, p.hover_altitude_m)
    assert not lift.over_the_grasp(10.0 + p.lift_over_timeout_s)
    assert lift.over_the_grasp(10.0 + p.lift_over_timeout_s + DT)
    assert lift.over_the_grasp(1e6)  # stays done


def test_over_the_case_once_near():
    p, flight, _, lift = _setup()
    lift.fly_over(0.0, (1.0, 0.0))
    flight.pos = (1.0 - 0.5 * p.lift_over_tolerance_m, 0.0, 2.5)
    assert lift.over_the_grasp(0.1)


def test_slow_take_up_near_the_touchdown_length_while_slack():
    p, _, load, lift = _setup()
    touchdown = 2.0
    assert lift.reel_in_speed(touchdown + 0.5, touchdown) == p.lift_speed_mps  # robot hangs
    for k in range(40):
        load.add_reading(100.0 + k * DT, 0.3)  # slack: the robot on the ground
    assert lift.reel_in_speed(touchdown + 0.5, touchdown) == p.lift_speed_mps
    assert lift.reel_in_speed(touchdown + 0.1, touchdown) == p.takeup_speed_mps


def test_climbs_only_after_reeling_with_the_case_hanging_long_enough():
    p, flight, load, lift = _setup()
    lift.fly_over(0.0, (1.0, 0.0))
    flight.pos = (1.0, 0.0, 2.5)
    assert lift.over_the_grasp(0.0)
    t, paid = 0.0, 2.0
    heavy = ROBOT_N + p.target_weight_n
    for _ in range(200):
        t = round(t + DT, 10)
        paid -= 0.09 * DT
        load.add_reading(t, heavy)
        lift.climb_once_case_hangs(t, paid)
        if len(flight.goals) > 1:
            break
    assert flight.goals[-1] == (1.0, 0.0, p.hover_altitude_m + p.lift_climb_m)
    assert 2.0 - paid >= p.climb_after_reel_m and t >= p.climb_confirm_s
