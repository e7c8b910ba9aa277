"""LoadMonitor: the calibration and verification weighings and the questions the manager asks."""

from __future__ import annotations

import math

import pytest

from spibot.core.constants import GRAVITY_MPS2
from spibot.core.load_state import LoadState
from spibot.drone.load_monitor import LoadMonitor
from spibot.drone.params import DroneMissionParams

DT = 0.05


def _calibrated(hanging_n: float = 2.0 * GRAVITY_MPS2) -> tuple[LoadMonitor, float]:
    """A monitor calibrated on a constant hanging load; returns it and the time reached."""
    load = LoadMonitor(DroneMissionParams())
    t = 0.0
    load.restart_weighing()
    while True:
        load.add_reading(t, hanging_n)
        weight = load.weigh_hanging(t)
        if weight is not None:
            return load, t
        t = round(t + DT, 10)


def test_nothing_known_before_readings_and_calibration():
    load = LoadMonitor(DroneMissionParams())
    assert load.filtered_n is None and load.state is None and load.hanging_n is None
    load.add_reading(0.0, 20.0)
    assert load.filtered_n == 20.0 and load.state is None  # not calibrated yet


def test_calibration_takes_the_median_after_the_settle_time():
    p = DroneMissionParams()
    load = LoadMonitor(p)
    load.restart_weighing()
    weight, t = None, 0.0
    while weight is None:
        # a reversal jerk during the settle time must not count
        load.add_reading(t, 60.0 if t < 0.3 else 20.0)
        weight = load.weigh_hanging(t)
        t = round(t + DT, 10)
    assert t - DT == pytest.approx(p.calib_settle_s + p.calib_window_s, abs=DT)
    assert weight.load_n == pytest.approx(20.0, abs=1.5) and weight.plausible  # filter lag
    assert weight.load_n < 22.0  # the jerk itself (60 N) was not sampled
    assert weight.mass_kg == weight.load_n / GRAVITY_MPS2
    assert load.hanging_n == weight.load_n
    assert load.levels is not None and load.state is LoadState.HANGING


def test_implausible_mass_sets_no_levels():
    load = LoadMonitor(DroneMissionParams())
    load.restart_weighing()
    weight = None
    for k in range(60):
        load.add_reading(k * DT, 4.0 * GRAVITY_MPS2)  # 4 kg: above robot_mass_max_kg
        weight = load.weigh_hanging(k * DT) or weight
    assert weight is not None and not weight.plausible
    assert load.levels is None and load.hanging_n is None and load.state is None


def test_slack_detection_lag_is_the_filter_crossing_time():
    p = DroneMissionParams()
    lag = LoadMonitor(p).slack_detection_lag_s
    assert lag == pytest.approx(p.load_filter_tau_s * math.log(1.0 / p.slack_fraction))


def test_verification_window_runs_from_the_first_sample_and_judges_the_median():
    p = DroneMissionParams()
    load, t0 = _calibrated()
    with_target = 2.0 * GRAVITY_MPS2 + p.target_weight_n
    load.restart_weighing()
    assert not load.weighing_started
    ticks = 0
    t = t0
    while True:
        t = round(t + DT, 10)
        load.add_reading(t, with_target)
        ticks += 1
        if load.weigh_lifted(t):
            break
        assert load.weighing_started
    assert (ticks - 1) * DT == pytest.approx(p.verify_window_s, abs=1e-9)
    verdict = load.judge_lift()
    assert verdict.with_target and load.verified_load_n == verdict.load_n
    assert load.at_robot_and_target_weight() and load.state is LoadState.HANGING_WITH_TARGET


def test_robot_alone_is_not_verified():
    load, t = _calibrated()
    load.restart_weighing()
    while not load.weigh_lifted(t):
        load.add_reading(t, 2.0 * GRAVITY_MPS2)
        t = round(t + DT, 10)
    verdict = load.judge_lift()
    assert not verdict.with_target and load.verified_load_n is None


def test_questions_about_the_wire():
    p = DroneMissionParams()
    load, t = _calibrated()
    assert load.slack_taken_up() and not load.exceeds_design_load()
    for k in range(40):
        load.add_reading(t + k * DT, 0.5)
    assert not load.slack_taken_up() and load.state is LoadState.SLACK
    for k in range(40, 80):
        load.add_reading(t + k * DT, p.design_load_n + 5.0)
    assert load.exceeds_design_load()
