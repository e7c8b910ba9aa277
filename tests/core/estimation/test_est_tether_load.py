"""Tether load from the FSR: online calibration, hysteresis/dwell, health, and the fallback."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from spibot.core.estimation.tether_load import (
    ForceHealth,
    GroundContactFallback,
    LoadState,
    TetherLoadClassifier,
    TetherLoadParams,
)
from spibot.devices import ForceReading, ImuReading

HANG, SLACK = 20000, 30


def feed(clf, level, t0, t1, rng, noise=60.0, swing=0.0):
    """50 Hz readings; level(t) -> counts; a pendulum swing modulates the load at 0.35 Hz."""
    states = []
    for k in range(int(round((t1 - t0) * 50))):
        t = t0 + k / 50
        c = level(t)
        if c > 1000:
            c += swing * np.sin(2 * np.pi * 0.35 * t)
        c = int(round(c + rng.normal(0, noise if c > 1000 else 4)))
        states.append((t, clf.on_force(ForceReading(t, c))))
    return states


def mission(with_target_counts):
    def level(t):
        if t < 3.0:
            return HANG
        if t < 10.0:
            return SLACK
        return with_target_counts

    return level


def state_at(states, t):
    return next(s for (ts, s) in states if ts >= t)


@pytest.mark.parametrize("swing", [0.0, 300.0])
def test_hanging_slack_with_target_from_calibrated_levels(swing):
    clf = TetherLoadClassifier()
    rng = np.random.default_rng(1)
    states = feed(clf, mission(HANG + 1500), 0.0, 14.0, rng, swing=swing)
    assert abs(clf.hanging_level - HANG) < 200
    assert state_at(states, 1.0) == LoadState.HANGING
    assert state_at(states, 3.0) == LoadState.HANGING  # dwell: not instantly slack
    assert state_at(states, 3.6) == LoadState.SLACK
    assert state_at(states, 11.5) == LoadState.HANGING_WITH_TARGET
    assert all(s != LoadState.HANGING_WITH_TARGET for ts, s in states if ts < 10.0)


def test_lifted_without_target_stays_hanging():
    clf = TetherLoadClassifier()
    states = feed(clf, mission(HANG), 0.0, 14.0, np.random.default_rng(2))
    assert state_at(states, 11.0) == LoadState.HANGING
    assert all(s != LoadState.HANGING_WITH_TARGET for _, s in states)


def test_saturated_fsr_small_gap_still_separates():
    # 5 V / 10 kOhm divider near saturation: 20 N -> ~25400, 30 N -> ~25800 counts (HW)
    clf = TetherLoadClassifier()
    lv = lambda t: 25400 if t < 3 else (SLACK if t < 10 else 25800)  # noqa: E731
    states = feed(clf, lv, 0.0, 14.0, np.random.default_rng(3), noise=25.0)
    assert state_at(states, 12.0) == LoadState.HANGING_WITH_TARGET
    clf2 = TetherLoadClassifier()
    lv2 = lambda t: 25400 if t < 3 else (SLACK if t < 10 else 25400)  # noqa: E731
    states2 = feed(clf2, lv2, 0.0, 14.0, np.random.default_rng(3), noise=25.0)
    assert all(s != LoadState.HANGING_WITH_TARGET for _, s in states2)


def test_nominal_counts_from_config():
    p = TetherLoadParams(
        nominal_slack_counts=30, nominal_hanging_counts=12000, nominal_with_target_counts=16000
    )
    clf = TetherLoadClassifier(p)
    lv = lambda t: SLACK if t < 2 else 16000  # noqa: E731  booted on the ground
    states = feed(clf, lv, 0.0, 4.0, np.random.default_rng(4))
    assert state_at(states, 1.0) == LoadState.SLACK
    assert state_at(states, 3.5) == LoadState.HANGING_WITH_TARGET


def test_no_load_while_known_hanging_is_implausible():
    clf = TetherLoadClassifier()
    feed(clf, lambda t: SLACK, 0.0, 2.0, np.random.default_rng(5))
    assert clf.health(2.0) == ForceHealth.IMPLAUSIBLE
    assert clf.state == LoadState.UNKNOWN


def test_dead_stuck_out_of_range():
    clf = TetherLoadClassifier()
    feed(clf, mission(HANG), 0.0, 1.0, np.random.default_rng(6))
    assert clf.health(1.0) == ForceHealth.OK
    assert clf.health(1.6) == ForceHealth.DEAD  # silent for 0.6 s
    for k in range(100):  # same loaded code for 2 s
        clf.on_force(ForceReading(2.0 + k / 50, 20011))
    assert clf.health(4.0) == ForceHealth.STUCK
    for k in range(30):
        clf.on_force(ForceReading(4.0 + k / 50, 32767))  # ADC rail
    assert clf.health(4.6) == ForceHealth.OUT_OF_RANGE


def test_unloaded_fsr_at_one_code_is_not_stuck():
    clf = TetherLoadClassifier(TetherLoadParams(nominal_hanging_counts=HANG))
    for k in range(200):
        clf.on_force(ForceReading(k / 50, 12))
    assert clf.health(4.0) == ForceHealth.OK
    assert clf.state == LoadState.SLACK


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 2**31), hang=st.integers(5000, 26000), noise=st.floats(5, 80))
def test_never_with_target_when_no_target(seed, hang, noise):
    clf = TetherLoadClassifier()
    lv = lambda t: hang if t < 2 or t > 5 else SLACK  # noqa: E731
    states = feed(clf, lv, 0.0, 8.0, np.random.default_rng(seed), noise=noise)
    assert all(s != LoadState.HANGING_WITH_TARGET for _, s in states)
    assert states[-1][1] == LoadState.HANGING


def test_fallback_landed_from_short_stable_range_and_grip():
    fb = GroundContactFallback()
    rng = np.random.default_rng(7)
    t = 0.0
    while t < 6.0:
        h = max(2.3 - 0.2 * t, 0.15)  # lowered at 0.2 m/s, touches down at ~10.8 s... capped
        if t > 3.0:
            h = 0.15
        fb.on_imu(ImuReading(t, (0.0, 0.0, 9.81 + rng.normal(0, 0.05)), (0.0, 0.0, 0.0)))
        if round(t * 100) % 12 == 0:
            fb.on_range("front", t, h + rng.normal(0, 0.003))
        fb.update(t, ["front"])
        if t < 3.0:
            assert not fb.landed
        t = round(t + 0.01, 6)
    assert fb.landed and fb.reason == "range_short_stable"
    assert fb.load_state(6.0, ["front"], lifted=False) == LoadState.SLACK
    # the case held under the body, legs stalled on it, reeled in
    fb.legs_stalled = True
    for k in range(10):
        fb.on_range("front", 6.0 + 0.125 * k, 0.052 + rng.normal(0, 0.002))
    assert fb.grip_secure(7.2, ["front"])
    assert fb.load_state(7.2, ["front"], lifted=True) == LoadState.HANGING_WITH_TARGET
